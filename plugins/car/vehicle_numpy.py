"""A fast dynamic bicycle model of a car, vectorised over B episodes.

Description
    A planar car on flat ground, one row per episode, all rows advanced
    together with numpy. The model is the usual dynamic bicycle model with
    four wheel loads: lateral forces come from slip angles through a
    saturating tyre curve, longitudinal forces from a power-limited engine and
    brakes, every tyre's forces are bounded by a friction circle whose radius
    follows its load, and the loads move with longitudinal (pitch) and lateral
    (roll) load transfer through springs and dampers. Equations and units are
    in docs/vehicles.md.

State (read-only arrays of shape (B,))
    ``x, y`` (m), ``yaw`` (rad), ``vx`` forward and ``vy`` lateral speed in
    the body frame (m/s), ``yaw_rate`` (rad/s), ``speed`` (m/s), plus the
    road-wheel angle ``steer_angle``, roll ``roll`` and pitch ``pitch`` (rad).

Actions
    ``step(steer, throttle, dt)`` with steer, throttle in [-1, 1]: steer +1
    turns left by the preset's maximum road-wheel angle (the wheels move at
    most ``steering.rate_deg_s``); throttle > 0 is that fraction of the power
    and force limits, throttle < 0 that fraction of the full braking force.
    There is no reverse gear: brakes and resistances stop the car, they never
    push it backwards.

Integration
    Semi-implicit: each substep (25 ms by default) first solves the lateral /
    yaw velocities with a linearly-implicit Euler step (the tyre forces'
    Jacobian in (vy, yaw rate)), then the forward speed, roll and pitch
    (implicit in their springs and dampers), then the pose from the new
    velocities. Below 3 m/s the lateral state blends into the kinematic
    bicycle model, where slip angles have no meaning.

Reference
    Rajamani, *Vehicle Dynamics and Control* (2012), ch. 2-3; Milliken &
    Milliken, *Race Car Vehicle Dynamics* (1995), ch. 16-18 (load transfer).
"""

from __future__ import annotations

import math

import numpy as np

from .presets import CarPreset, load_preset

G = 9.81  # m/s^2
RHO_AIR = 1.225  # kg/m^3
#: Below V_KIN the lateral state is the kinematic model's; above V_DYN the dynamic model's.
V_KIN, V_DYN = 1.0, 3.0
#: Slip angles use max(vx, V_SLIP) so they stay finite at rest.
V_SLIP = 0.5
#: Each tyre keeps at least this fraction of its grip for cornering when braking or driving hard.
MIN_LATERAL_SHARE = 0.1
#: Traction control and ABS (both simulators): a tyre's drive force is kept under
#: TRACTION_LIMIT, its brake force under BRAKE_LIMIT, times its grip mu Fz.
TRACTION_LIMIT, BRAKE_LIMIT = 0.8, 0.9
#: The axle of each wheel (FL, FR, RL, RR): front 0, rear 1.
WHEEL_AXLE = np.array([0, 0, 1, 1])


class NumpyVehicle:
    """B cars of one preset, stepped together. See the module docstring."""

    def __init__(self, car: CarPreset | str, batch: int = 10, substep: float = 0.025):
        p = load_preset(car)
        self.car, self.batch, self.substep = p, int(batch), float(substep)
        self.m = p.mass
        self.a, self.b, self.L = p.cg_to_front, p.cg_to_rear, p.wheelbase
        self.h, self.t = p.cg_height, p.track
        self.Iz = p.yaw_inertia
        self.m_s = p.mass - 4 * p.wheel_mass  # sprung mass
        # Roll and pitch happen about axes on the ground (vertical suspension
        # travel, as in the pybullet car): parallel-axis inertias.
        self.Ix = p.roll_inertia + self.m_s * self.h**2
        self.Iy = p.pitch_inertia + self.m_s * self.h**2
        t2 = self.t**2
        k_front = p.spring_stiffness * t2 / 2 + p.anti_roll_front * t2  # roll stiffness N m/rad
        k_rear = p.spring_stiffness * t2 / 2 + p.anti_roll_rear * t2
        self.K_roll = k_front + k_rear
        self.C_roll = p.spring_damping * t2
        self.front_roll_share = k_front / self.K_roll
        self.K_pitch = p.spring_stiffness * self.L**2
        self.C_pitch = p.spring_damping * self.L**2
        # Wheel order FL, FR, RL, RR.  Static loads, and the signs with which
        # the longitudinal and lateral transfers reach each wheel.
        fz_front, fz_rear = self.m * G * self.b / self.L / 2, self.m * G * self.a / self.L / 2
        self.fz_static = np.array([fz_front, fz_front, fz_rear, fz_rear])[:, None]
        self.long_gain = np.array([1.0, 1.0, -1.0, -1.0])[:, None] / self.L / 2  # nose-down pitch loads the front
        share = self.front_roll_share
        self.lat_gain = np.array([-share, share, -(1 - share), 1 - share])[:, None] / self.t  # right side loaded
        self.mu, self.ls = p.friction, p.load_sensitivity
        self.mu_a, self.mu_b = self.mu * (1 + self.ls), self.mu * self.ls / self.fz_static
        self.mu_floor = 0.2 * self.mu
        self.c_per_mu = p.cornering_stiffness / self.mu  # C_alpha = cornering_stiffness * (mu / mu0) * Fz
        self.min_lat2 = MIN_LATERAL_SHARE**2
        self.half_track = self.t / 2
        self.drive_share = np.array([p.drive_front_share / 2] * 2 + [(1 - p.drive_front_share) / 2] * 2)[:, None]
        self.brake_share = np.array([p.brake_front_share / 2] * 2 + [(1 - p.brake_front_share) / 2] * 2)[:, None]
        self.drag_k = 0.5 * RHO_AIR * p.drag_area
        self.f_roll = p.rolling_resistance * self.m * G
        self.max_steer, self.steer_rate = p.max_steer, p.steer_rate
        # The batch's stacked form (_substep): roll and pitch as the rows of one (2, B) array, each axle's
        # lateral speed as a row of another.
        self.tilt_stiffness = np.array([[self.K_roll], [self.K_pitch]])
        self.tilt_damping = np.array([[self.C_roll], [self.C_pitch]])
        self.axle_arm = np.array([[self.a], [-self.b]])  # v_front = vy + a r, v_rear = vy - b r
        self._h = None
        self.sim_time = 0.0
        self.reset(np.zeros(self.batch), np.zeros((self.batch, 2)))

    def _set_substep(self, h: float) -> None:
        """Coefficients of the implicit roll and pitch updates for substep h."""
        k_roll = self.K_roll - self.m_s * G * self.h  # gravity lowers the effective roll stiffness
        self.roll_in, self.roll_k = h / self.Ix * self.m_s * self.h, h / self.Ix * k_roll
        self.roll_den = 1.0 / (1.0 + h * self.C_roll / self.Ix + h * h * k_roll / self.Ix)
        # Pitch is nose-down under braking: its input is -ax.
        self.pitch_in, self.pitch_k = -h / self.Iy * self.m_s * self.h, h / self.Iy * self.K_pitch
        self.pitch_den = 1.0 / (1.0 + h * self.C_pitch / self.Iy + h * h * self.K_pitch / self.Iy)
        self.tilt_in = np.array([[self.roll_in], [self.pitch_in]])  # (roll; pitch) rows, inputs (ay; ax)
        self.tilt_k = np.array([[self.roll_k], [self.pitch_k]])
        self.tilt_den = np.array([[self.roll_den], [self.pitch_den]])
        self._h = h

    # -- the interface shared with PybulletVehicle -------------------------------
    def reset(self, headings: np.ndarray, positions: np.ndarray) -> None:
        """Put every car at rest at ``positions`` (B, 2) facing ``headings`` (B,)."""
        headings = np.asarray(headings, dtype=float).reshape(-1)
        positions = np.asarray(positions, dtype=float).reshape(-1, 2)
        if headings.shape[0] != positions.shape[0]:
            raise ValueError(f"{headings.shape[0]} headings but {positions.shape[0]} positions")
        B = self.batch = headings.shape[0]
        self.x, self.y = positions[:, 0].copy(), positions[:, 1].copy()
        self.yaw = headings.copy()
        z = np.zeros(B)
        self.vx, self.vy, self.yaw_rate = z.copy(), z.copy(), z.copy()
        self.steer_angle = z.copy()
        self.roll, self.roll_rate, self.pitch, self.pitch_rate = z.copy(), z.copy(), z.copy(), z.copy()
        # Per-wheel constants tiled to (4, B): numpy broadcasting costs more than the arithmetic.
        self._fz_static, self._mu_b = np.tile(self.fz_static, B), np.tile(self.mu_b, B)
        self._drive_share, self._brake_share = np.tile(self.drive_share, B), np.tile(self.brake_share, B)
        # Bounds as arrays: a ufunc given a Python float converts it on every call.
        self._zero, self._one, self._v_slip = z.copy(), np.ones(B), np.full(B, V_SLIP)
        self._zero4, self._mu_floor = np.zeros((4, B)), np.full((4, B), self.mu_floor)
        self._max_drive = np.full(B, self.car.max_drive_force)
        # The stacked rows' constants tiled too (numpy broadcasts a (2, 1) column slower than it multiplies).
        self._tilt_stiffness, self._tilt_damping = np.tile(self.tilt_stiffness, B), np.tile(self.tilt_damping, B)
        self._long_gain, self._lat_gain = np.tile(self.long_gain, B), np.tile(self.lat_gain, B)
        self._axle_arm = np.tile(self.axle_arm, B)
        self._tilt_tiles: tuple | None = None  # (h, gain_in, gain_k, den) for substep h
        self.sim_time = 0.0

    def put(self, rows: np.ndarray) -> None:
        """Make the batch the cars whose states are ``rows`` (B, len(STATE)), in ``STATE``'s order."""
        rows = np.asarray(rows, dtype=float)
        self.reset(rows[:, 2], rows[:, :2])
        for j, name in enumerate(self.STATE):
            setattr(self, name, rows[:, j].copy())

    @property
    def speed(self) -> np.ndarray:
        return np.hypot(self.vx, self.vy)

    def step(self, steer: np.ndarray, throttle: np.ndarray, dt: float, active: np.ndarray | None = None) -> None:
        """Advance every car (or only those where ``active`` is true) by ``dt`` seconds."""
        steer = np.clip(np.asarray(steer, dtype=float), -1.0, 1.0)
        throttle = np.clip(np.asarray(throttle, dtype=float), -1.0, 1.0)
        n = max(1, int(math.ceil(dt / self.substep - 1e-9)))
        h = dt / n
        if h != self._h:
            self._set_substep(h)
        keep = None
        if active is not None and not np.all(active):
            keep = self._snapshot(~np.asarray(active, dtype=bool))
        # Commands are constant over the control step.
        delta_cmd = steer * self.max_steer
        drive_frac = np.maximum(throttle, 0.0)
        brake = self._brake_share * (np.maximum(-throttle, 0.0) * self.car.brake_force)
        lim = np.full(self.batch, self.steer_rate * h)
        if self._tilt_tiles is None or self._tilt_tiles[0] != h:
            B = self.batch
            self._tilt_tiles = (h, np.tile(self.tilt_in, B), np.tile(self.tilt_k, B), np.tile(self.tilt_den, B))
        st = (
            self.x, self.y, self.yaw, self.vx, self.vy, self.yaw_rate, self.steer_angle,
            np.array((self.roll, self.pitch)), np.array((self.roll_rate, self.pitch_rate)),
        )  # fmt: skip
        drive_share = self._drive_share * drive_frac
        for _ in range(n):
            st = self._substep(st, delta_cmd, drive_share, brake, lim, h)
        # Every attribute a new array: what a caller kept from before the step still holds its old values.
        self.x, self.y, self.yaw, self.vx, self.vy, self.yaw_rate, self.steer_angle, tilt, tilt_rate = st
        self.roll, self.pitch, self.roll_rate, self.pitch_rate = tilt[0], tilt[1], tilt_rate[0], tilt_rate[1]
        if keep is not None:
            self._restore(*keep)
        self.sim_time += dt

    # -- physics -----------------------------------------------------------------
    #: The physical state of a car, the order of step_one's tuples and of the city worlds' rows.
    STATE = ("x", "y", "yaw", "vx", "vy", "yaw_rate", "steer_angle", "roll", "roll_rate", "pitch", "pitch_rate")

    def _snapshot(self, frozen: np.ndarray):
        return frozen, [getattr(self, k)[frozen].copy() for k in self.STATE]

    def _restore(self, frozen: np.ndarray, saved: list) -> None:
        for k, v in zip(self.STATE, saved):
            getattr(self, k)[frozen] = v

    def _substep(self, st: tuple, delta_cmd, drive_share, brake, lim, h: float) -> tuple:
        """One semi-implicit Euler step of length h for the batch (see docs/vehicles.md for the equations).

        ``st``: (x, y, yaw, vx, vy, yaw rate, road-wheel angle, (roll; pitch), (roll rate; pitch rate)); the
        same, after h. ``drive_share``: each wheel's share of the drive force times the throttle (4, B).
        Each line is one array operation for every car: at a batch of 64 the cost of an operation is its
        call, not its arithmetic, so quantities of the same form are stacked as rows.
        """
        x, y, yaw, vx, vy, r, delta, tilt, tilt_rate = st
        m, zero, one = self.m, self._zero, self._one
        # Steering actuator: the road wheels move toward the command at a bounded rate.
        delta = delta + np.minimum(np.maximum(delta_cmd - delta, -lim), lim)  # (lim: an array, like every bound)

        # Wheel loads (FL, FR, RL, RR): static + the roll couple over the track (shared between axles by roll
        # stiffness) + the pitch couple over the wheelbase.
        # Elementwise only, never a matrix product: BLAS sums in an order that depends on the batch's size, and
        # a car's motion must not (the lockstep batch is the executor's episodes to the last digit).
        m_roll, m_pitch = self._tilt_stiffness * tilt + self._tilt_damping * tilt_rate
        fz = np.maximum(self._fz_static + self._long_gain * m_pitch + self._lat_gain * m_roll, self._zero4)
        # Load sensitivity: mu = mu0 (1 - ls (Fz / Fz_static - 1)), floored at 0.2 mu0.
        f_max = np.maximum(self.mu_a - self._mu_b * fz, self._mu_floor) * fz

        # Longitudinal tyre forces: engine (power and force limited) or brakes, each kept
        # within its tyre's grip by traction control / ABS. (At rest the brake holds the
        # car: vx is clamped at 0 below.)
        drive = drive_share * np.minimum(self._max_drive, self.car.power / np.maximum(vx, one))
        fx = np.minimum(np.maximum(drive - brake, -BRAKE_LIMIT * f_max), TRACTION_LIMIT * f_max)
        # Friction circle: what is left of each tyre's grip for cornering.
        f_max2 = f_max * f_max
        fy_cap = np.sqrt(np.maximum(f_max2 - fx * fx, self.min_lat2 * f_max2)) + 1e-9

        # Slip angles (one per axle) and the tyre curve Fy = -cap tanh(C alpha / cap):
        # slope C (cornering stiffness, proportional to mu Fz) at small slip, limit cap.
        u = np.maximum(vx, self._v_slip)
        v_axle = vy + self._axle_arm * r  # (front; rear) lateral speeds
        alpha = np.arctan2(v_axle, u)
        alpha[0] -= delta
        c = self.c_per_mu * f_max
        th = np.tanh(c * alpha.take(WHEEL_AXLE, axis=0) / fy_cap)
        dfy = c * (th * th - 1.0)  # dFy/d(alpha)
        dfa = u / (u * u + v_axle * v_axle)  # d(alpha)/d(vy) per axle; d/d(r) is a (or -b) times this

        cd, sd = np.cos(delta), np.sin(delta)
        # In the kinematic regime (below V_DYN) a steered wheel rolls where it points:
        # its slip-angle force must not brake the car, so it fades out with lam.
        lam0 = np.minimum(np.maximum((vx - V_KIN) * (1.0 / (V_DYN - V_KIN)), zero), one)
        fx_axle, dfy_axle = fx[0::2] + fx[1::2], dfy[0::2] + dfy[1::2]  # (front; rear): FL + FR, RL + RR
        fy = -fy_cap * th
        fy_axle = fy[0::2] + fy[1::2]
        fx_turn = fx[1] + fx[3] - fx[0] - fx[2]  # the right wheels' drive less the left's
        sums = (fx_axle[0], fx_axle[1], fy_axle[0], fy_axle[1], dfy_axle[0], dfy_axle[1], fx_turn)
        fx_body, vy_dyn, r_dyn = self._body_and_lateral(h, vx, vy, r, sums, cd, sd, dfa[0], dfa[1], lam0)

        # Forward speed: drag, rolling resistance and brakes stop the car, never reverse it.
        resist = self.drag_k * vx * vx + self.f_roll
        vx_new = np.maximum(vx + h * ((fx_body - resist) / m + vy * r), zero)

        # Below V_DYN blend into the kinematic bicycle model (no slip; the rear axle rolls straight).
        lam = np.minimum(np.maximum((vx_new - V_KIN) * (1.0 / (V_DYN - V_KIN)), zero), one)
        r_kin = vx_new * (sd / cd) / self.L  # tan(delta)
        r_new = r_kin + lam * (r_dyn - r_kin)
        b_r_kin = self.b * r_kin
        vy_new = b_r_kin + lam * (vy_dyn - b_r_kin)
        accel = np.array((vx_new * r_new + (vy_new - vy) / h, (vx_new - vx) / h - vy * r))  # (ay; ax)
        tilt_rate, tilt = self._tilt(h, accel, tilt_rate, tilt, *self._tilt_tiles[1:])

        # Pose from the new velocities.
        yaw = yaw + h * r_new
        cy, sy = np.cos(yaw), np.sin(yaw)
        x = x + h * (vx_new * cy - vy_new * sy)
        y = y + h * (vx_new * sy + vy_new * cy)
        return x, y, yaw, vx_new, vy_new, r_new, delta, tilt, tilt_rate

    # -- the arithmetic both paths share (numpy arrays of a batch, or one car's floats) --
    def _body_and_lateral(self, h, vx, vy, r, sums, cd, sd, dfa_f, dfa_r, lam0):
        """Body forces from the tyres' sums over wheels, then the lateral and yaw velocities by a linearly
        implicit Euler step, (I − h J) dv = h f: (fx_body, vy_dyn, r_dyn).

        ``sums``: the front and rear axles' fx, fy and dFy/dα, and the right wheels' fx less the left's.
        """
        m, a, b, Iz = self.m, self.a, self.b, self.Iz
        fxf, fxr, fyf, fyr, dfyf, dfyr, fx_turn = sums
        front_lat = fxf * sd + fyf * cd
        fx_body = fxf * cd - lam0 * fyf * sd + fxr
        fy_body = front_lat + fyr
        mz = a * front_lat - b * fyr + self.half_track * fx_turn
        # The Jacobian J of (vy', r') in (vy, r), times h: hj11 = h (kf + kr) / m, hj12 = h ((a kf - b kr) / m
        # - vx), hj21 = h (a kf - b kr) / Iz, hj22 = h (a² kf + b² kr) / Iz.
        kf = dfyf * cd * dfa_f
        kr = dfyr * dfa_r
        akf_bkr = a * kf - b * kr
        h_m, h_iz = h / m, h / Iz
        hj12, hj21 = h_m * akf_bkr - h * vx, h_iz * akf_bkr
        d11, d22 = 1.0 - h_m * (kf + kr), 1.0 - h_iz * (a * a * kf + b * b * kr)
        f1, f2 = fy_body / m - vx * r, mz / Iz
        h_det = h / (d11 * d22 - hj12 * hj21)
        return fx_body, vy + h_det * (f1 * d22 + hj12 * f2), r + h_det * (f2 * d11 + hj21 * f1)

    @staticmethod
    def _tilt(h, accel, rate, angle, gain_in, gain_k, den):
        """Roll (right side down in a left turn, from ay) or nose-down pitch (from ax): implicit Euler on
        I θ'' = M − K θ − C θ' (gravity makes the roll stiffness K_roll − m_s g h): the new (rate, angle).
        Elementwise: both at once as rows, or one car's roll and then its pitch."""
        rate = (rate + gain_in * accel - gain_k * angle) * den
        return rate, angle + h * rate

    # -- one car in floats ----------------------------------------------------------
    def step_one(self, state: tuple, steer: float, throttle: float, dt: float) -> tuple:
        """One car's ``STATE`` after ``dt`` seconds: :meth:`step` for a single car, in Python floats.

        The same equations in the same order as ``_substep`` (tests/test_vehicle_scalar.py holds the two
        to 1e-9 over long random drives); numpy's per-call cost on one-element arrays is what this
        avoids (a live Drive step of one car). The batch's state is not touched.
        """
        if self._h_one is None or self._h_one[0] != dt:
            self._h_one = (dt, *self._one_car_constants(dt))
        _, n, h, wheels = self._h_one
        steer = min(max(float(steer), -1.0), 1.0)
        throttle = min(max(float(throttle), -1.0), 1.0)
        delta_cmd = steer * self.max_steer
        drive_frac = max(throttle, 0.0)
        brake_force = max(-throttle, 0.0) * self.car.brake_force
        brake = [share * brake_force for share in wheels[5]]
        fz_static, long_gain, lat_gain, mu_b, drive_share, _ = wheels
        m, a, b, L = self.m, self.a, self.b, self.L
        lim = self.steer_rate * h
        K_pitch, C_pitch, K_roll, C_roll = self.K_pitch, self.C_pitch, self.K_roll, self.C_roll
        mu_a, mu_floor, c_per_mu, min_lat2 = self.mu_a, self.mu_floor, self.c_per_mu, self.min_lat2
        max_drive, power, drag_k, f_roll = self.car.max_drive_force, self.car.power, self.drag_k, self.f_roll
        atan2, tanh, sqrt, cos, sin, tan = math.atan2, math.tanh, math.sqrt, math.cos, math.sin, math.tan
        kin = 1.0 / (V_DYN - V_KIN)
        fx, fy, dfy = [0.0] * 4, [0.0] * 4, [0.0] * 4
        x, y, yaw, vx, vy, r, delta, roll, roll_rate, pitch, pitch_rate = state
        # min/max written as comparisons: a call per clamp is a fifth of the time in CPython.
        for _ in range(n):  # _substep, one car
            turn = delta_cmd - delta
            delta = delta + (-lim if turn < -lim else lim if turn > lim else turn)
            m_pitch = K_pitch * pitch + C_pitch * pitch_rate
            m_roll = K_roll * roll + C_roll * roll_rate
            pull = power / (vx if vx > 1.0 else 1.0)
            drive = drive_frac * (max_drive if max_drive < pull else pull)
            u = vx if vx > V_SLIP else V_SLIP
            vf, vr = vy + a * r, vy - b * r
            alpha_f = atan2(vf, u) - delta
            alpha_r = atan2(vr, u)
            for w in range(4):  # FL, FR, RL, RR
                fz = fz_static[w] + long_gain[w] * m_pitch + lat_gain[w] * m_roll
                fz = fz if fz > 0.0 else 0.0
                mu = mu_a - mu_b[w] * fz
                mu = mu if mu > mu_floor else mu_floor
                f_max = mu * fz
                fxw, lo, hi = drive_share[w] * drive - brake[w], -BRAKE_LIMIT * f_max, TRACTION_LIMIT * f_max
                fxw = lo if fxw < lo else hi if fxw > hi else fxw
                f_max2 = f_max * f_max
                left, least = f_max2 - fxw * fxw, min_lat2 * f_max2
                fy_cap = sqrt(left if left > least else least) + 1e-9
                c = c_per_mu * f_max
                th = tanh(c * (alpha_f if w < 2 else alpha_r) / fy_cap)
                fx[w], fy[w], dfy[w] = fxw, -fy_cap * th, c * (th * th - 1.0)
            u2 = u * u
            dfa_f = u / (u2 + vf * vf)
            dfa_r = u / (u2 + vr * vr)

            cd, sd = cos(delta), sin(delta)
            lam0 = (vx - V_KIN) * kin
            lam0 = 0.0 if lam0 < 0.0 else 1.0 if lam0 > 1.0 else lam0
            sums = (fx[0] + fx[1], fx[2] + fx[3], fy[0] + fy[1], fy[2] + fy[3], dfy[0] + dfy[1], dfy[2] + dfy[3],
                    fx[1] + fx[3] - fx[0] - fx[2])  # fmt: skip
            fx_body, vy_dyn, r_dyn = self._body_and_lateral(h, vx, vy, r, sums, cd, sd, dfa_f, dfa_r, lam0)

            resist = drag_k * vx * vx + f_roll
            vx_new = vx + h * ((fx_body - resist) / m + vy * r)
            vx_new = vx_new if vx_new > 0.0 else 0.0

            lam = (vx_new - V_KIN) * kin
            lam = 0.0 if lam < 0.0 else 1.0 if lam > 1.0 else lam
            r_kin = vx_new * tan(delta) / L
            r_new = r_kin + lam * (r_dyn - r_kin)
            vy_new = b * r_kin + lam * (vy_dyn - b * r_kin)
            ax = (vx_new - vx) / h - vy * r
            ay = vx_new * r_new + (vy_new - vy) / h

            roll_rate, roll = self._tilt(h, ay, roll_rate, roll, self.roll_in, self.roll_k, self.roll_den)
            pitch_rate, pitch = self._tilt(h, ax, pitch_rate, pitch, self.pitch_in, self.pitch_k, self.pitch_den)

            yaw = yaw + h * r_new
            cy, sy = cos(yaw), sin(yaw)
            x = x + h * (vx_new * cy - vy_new * sy)
            y = y + h * (vx_new * sy + vy_new * cy)
            vx, vy, r = vx_new, vy_new, r_new
        return (x, y, yaw, vx, vy, r, delta, roll, roll_rate, pitch, pitch_rate)

    _h_one: tuple | None = None

    def _one_car_constants(self, dt: float) -> tuple:
        n = max(1, int(math.ceil(dt / self.substep - 1e-9)))
        h = dt / n
        if h != self._h:
            self._set_substep(h)
        col = [self.fz_static, self.long_gain, self.lat_gain, self.mu_b, self.drive_share, self.brake_share]
        return n, h, [[float(v) for v in c[:, 0]] for c in col]

    def close(self) -> None:
        """Nothing to release (the interface matches PybulletVehicle)."""
