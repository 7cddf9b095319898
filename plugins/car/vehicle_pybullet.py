"""A full-size car in pybullet, built from a URDF generated from a car preset.

Description
    Each car is a multibody: a chassis (the sprung mass, with the preset's
    mass and inertias, no collision shape) and per corner a PRISMATIC
    suspension joint, for the front wheels a REVOLUTE steering joint, and a
    continuous wheel joint whose link has a sphere collision shape (spheres
    stay smooth at speed; cylinders get bumpy). Forces in physical units are
    applied from Python every physics step:

    * suspension: the prismatic joints are freed once, then driven with
      TORQUE_CONTROL forces F = -(preload + k q + c q') -+ k_arb (q_L - q_R)
      (spring, damper, anti-roll bar; the preload carries the sprung weight
      so that q = 0 at rest);
    * engine: the driven wheels get VELOCITY_CONTROL with a target a little
      above their rolling speed and a torque limit
      throttle * min(F_max, P / v) * r (power-limited drive, no wheel spin);
    * brakes: VELOCITY_CONTROL to 0 with torque |throttle| * F_brake * share * r;
    * traction control and ABS: drive and brake torques are capped at
      TRACTION_LIMIT and BRAKE_LIMIT times mu N r, N the wheel's load
      measured from its suspension force (same limits as the numpy model);
    * steering: POSITION_CONTROL of the steering joints toward steer *
      max_angle, moved at most steer_rate per step (the numpy model's actuator);
    * aerodynamic drag -1/2 rho CdA |v| v and rolling resistance
      -Crr m g v/|v|, applied to the chassis with applyExternalForce
      (pybullet's default linear/angular damping is switched off: it acts as
      ~12 m/s^2 of fake drag at 60 km/h).

    Tyre grip is pybullet's Coulomb friction with mu = tyres.friction (set in
    its own changeDynamics call: set together with other keys it was silently
    left at 0.5). The preset's cornering stiffness and load sensitivity have no
    pybullet counterpart: bullet's contacts do not slip below the friction
    limit.

State and actions
    The interface of :class:`~hrlkit.plugins.car.vehicle_numpy.NumpyVehicle`:
    ``reset(headings, positions)``, ``step(steer, throttle, dt, active=None)``
    and read-only arrays ``x, y, yaw, vx, vy, yaw_rate, steer_angle, speed`` of
    shape (B,); ``reset(..., motion)`` starts the cars moving (a restored state).

Determinism
    Every car has its own ``BulletClient`` in ``p.DIRECT`` mode, so the B cars
    never interact and a car's motion does not depend on B or on which process
    runs it. ``reset`` rebuilds each world from scratch, so an episode is a
    deterministic function of its start and its actions (there is no
    randomness; ``seed`` is kept for the interface).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
from typing import Any

import numpy as np

from .presets import CarPreset, load_preset
from .vehicle_numpy import BRAKE_LIMIT, RHO_AIR, TRACTION_LIMIT

G = 9.81
#: Physics step and solver iterations (measured in docs/vehicles.md): 1/120 s
#: drives like 1/240 s at half the cost; 10 solver iterations instead of the
#: default 50 save another ~20 % and drive the same (0-60 km/h, braking, steady
#: turn within 1 %), while at 5 the race car drifted 3 m sideways in 20 s of
#: straight-line driving.
TIME_STEP = 1.0 / 120.0
SOLVER_ITERATIONS = 10
#: Drive target: the driven wheels may turn this much faster than they roll (rad/s).
DRIVE_SLIP = 2.0
SETTLE_STEPS = 30
CORNERS = ("fl", "fr", "rl", "rr")


def car_urdf(p: CarPreset) -> str:
    """The URDF of a car preset (chassis, suspension, steering and wheel joints)."""
    wm = p.wheel_mass
    # Unsprung mass per corner split into the suspension upright, the steering knuckle
    # (front only) and the wheel.
    m_upright = {"f": 0.2 * wm, "r": 0.3 * wm}
    m_knuckle = 0.1 * wm
    m_wheel = 0.7 * wm
    m_chassis = p.mass - 4 * wm
    a, b, half = p.cg_to_front, p.cg_to_rear, p.track / 2
    z_hub = p.wheel_radius - p.cg_height
    unsprung_yaw = sum(wm * (x * x + half * half) for x in (a, a, b, b))
    izz = max(p.yaw_inertia - unsprung_yaw, 0.3 * p.yaw_inertia)
    r = p.wheel_radius

    def inertial(mass: float, ixx: float, iyy: float, izz_: float) -> str:
        return (
            f'<inertial><origin xyz="0 0 0"/><mass value="{mass:.6g}"/>'
            f'<inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz_:.6g}"/></inertial>'
        )

    small = inertial  # uprights and knuckles: small, well-conditioned inertias
    parts = [
        f'<?xml version="1.0"?>\n<robot name="{p.name}">',
        f'<link name="chassis">{inertial(m_chassis, p.roll_inertia, p.pitch_inertia, izz)}'
        f'<visual><origin xyz="{(a - b) / 2:.4f} 0 {p.height / 2 - p.cg_height + 0.15:.4f}"/>'
        f'<geometry><box size="{p.length} {p.width} {p.height}"/></geometry></visual></link>',
    ]
    for corner in CORNERS:
        axle = corner[0]
        x = a if axle == "f" else -b
        y = half if corner[1] == "l" else -half
        mu = m_upright[axle]
        parts.append(f'<link name="upright_{corner}">{small(mu, 0.05, 0.05, 0.05)}</link>')
        parts.append(
            f'<joint name="susp_{corner}" type="prismatic"><parent link="chassis"/>'
            f'<child link="upright_{corner}"/><origin xyz="{x:.4f} {y:.4f} {z_hub:.4f}"/>'
            f'<axis xyz="0 0 1"/><limit lower="{-p.suspension_travel}" upper="{p.suspension_travel}" '
            f'effort="1e6" velocity="100"/><dynamics damping="0" friction="0"/></joint>'
        )
        hub = f"upright_{corner}"
        if axle == "f":
            parts.append(f'<link name="knuckle_{corner}">{small(m_knuckle, 0.02, 0.02, 0.02)}</link>')
            lim = p.max_steer + 0.05
            parts.append(
                f'<joint name="steer_{corner}" type="revolute"><parent link="{hub}"/>'
                f'<child link="knuckle_{corner}"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>'
                f'<limit lower="{-lim:.4f}" upper="{lim:.4f}" effort="1e5" velocity="20"/>'
                f'<dynamics damping="0" friction="0"/></joint>'
            )
            hub = f"knuckle_{corner}"
        i_spin, i_other = m_wheel * r * r / 2, m_wheel * r * r / 4
        parts.append(
            f'<link name="wheel_{corner}">{inertial(m_wheel, i_other, i_spin, i_other)}'
            f'<collision><geometry><sphere radius="{r}"/></geometry></collision>'
            f'<visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="{r}" length="0.25"/>'
            f"</geometry></visual></link>"
        )
        parts.append(
            f'<joint name="wheel_{corner}" type="continuous"><parent link="{hub}"/>'
            f'<child link="wheel_{corner}"/><origin xyz="0 0 0"/><axis xyz="0 1 0"/>'
            f'<dynamics damping="0" friction="0"/></joint>'
        )
    parts.append("</robot>\n")
    return "\n".join(parts)


@contextlib.contextmanager
def quiet_stdout():
    """File descriptor 1 to /dev/null while the block runs (C code writes there past sys.stdout)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


class _Bound:
    """A BulletClient whose functions are bound once: BulletClient binds its client id to a function on every
    attribute access, a tenth of a physics step's time."""

    def __init__(self, client: Any):
        self._client = client

    def __getattr__(self, name: str) -> Any:
        bound = getattr(self._client, name)
        setattr(self, name, bound)
        return bound


def _connect() -> _Bound:
    import pybullet
    from pybullet_utils import bullet_client

    with quiet_stdout():  # pybullet's C code prints "argv[0]=" on connecting: not on hrlkit's stdout (--json)
        return _Bound(bullet_client.BulletClient(connection_mode=pybullet.DIRECT))


def _new_world(c: Any, time_step: float, solver_iterations: int) -> None:
    """Empty ``c``'s world: gravity, the physics parameters and the ground plane (mu 1: a contact's mu is the
    tyre's). Its collision group is 1 and it meets everything; a car's links are group 2 and meet group 1
    alone, so the cars of one world pass through each other."""
    import pybullet as pb

    c.resetSimulation()
    c.setGravity(0, 0, -G)
    c.setPhysicsEngineParameter(
        fixedTimeStep=time_step, numSolverIterations=solver_iterations, numSubSteps=0, deterministicOverlappingPairs=1
    )
    plane = c.createMultiBody(0, c.createCollisionShape(pb.GEOM_PLANE))
    c.changeDynamics(plane, -1, lateralFriction=1.0)
    c.setCollisionFilterGroupMask(plane, -1, 1, 3)  # (left at its default, a filtered car's wheels sank in it)


class _Car:
    """One car: a body in a physics client, its own (``client`` None) or one shared with other cars."""

    def __init__(self, preset: CarPreset, urdf_path: str, time_step: float, solver_iterations: int, client: Any = None):
        import pybullet

        self.p = preset
        self.pb = pybullet
        self.own_world = client is None
        self.client = _connect() if client is None else client
        self.urdf_path, self.time_step, self.solver_iterations = urdf_path, time_step, solver_iterations
        self.m_chassis = preset.mass - 4 * preset.wheel_mass
        a, b, L = preset.cg_to_front, preset.cg_to_rear, preset.wheelbase
        # Preload: the sprung weight each spring carries at rest (q = 0).
        front, rear = self.m_chassis * G * b / L / 2, self.m_chassis * G * a / L / 2
        self.preload = [front, front, rear, rear]
        self.unsprung_weight = preset.wheel_mass * G
        ds = preset.drive_front_share
        self.drive_share = [ds / 2, ds / 2, (1 - ds) / 2, (1 - ds) / 2]
        bs = preset.brake_front_share
        self.brake_share = [bs / 2, bs / 2, (1 - bs) / 2, (1 - bs) / 2]
        self.drag_k = 0.5 * RHO_AIR * preset.drag_area
        self.f_roll = preset.rolling_resistance * preset.mass * G

    def build(self, x: float, y: float, yaw: float, motion: tuple[float, float, float, float] | None = None) -> None:
        """A new world with the car at (x, y) facing yaw, its suspension settled at rest; with ``motion``
        = (vx, vy, yaw rate, road-wheel angle) it then moves so (the wheels rolling at vx)."""
        _new_world(self.client, self.time_step, self.solver_iterations)
        self.place(x, y, yaw)
        for _ in range(SETTLE_STEPS):  # let the suspension find its static position, brakes on
            self._physics_step(0.0, -1.0)
        self.set_motion(motion)

    def place(self, x: float, y: float, yaw: float) -> None:
        """Load the car into its (new) world at rest at (x, y) facing yaw, its joints freed."""
        c, pb, p = self.client, self.pb, self.p
        quat = c.getQuaternionFromEuler([0, 0, yaw])
        self.body = body = c.loadURDF(
            self.urdf_path, [x, y, p.cg_height], quat, useFixedBase=False, flags=pb.URDF_USE_INERTIA_FROM_FILE
        )
        names = {c.getJointInfo(body, j)[1].decode(): j for j in range(c.getNumJoints(body))}
        self.susp = [names[f"susp_{k}"] for k in CORNERS]
        self.steer = [names["steer_fl"], names["steer_fr"]]
        self.wheels = [names[f"wheel_{k}"] for k in CORNERS]
        if not self.own_world:  # cars of one world do not meet
            for link in range(-1, c.getNumJoints(body)):
                c.setCollisionFilterGroupMask(body, link, 2, 1)
        # The multibody's default damping is fake drag: off; aero drag is applied by hand.
        c.changeDynamics(body, -1, linearDamping=0.0, angularDamping=0.0)
        for j in self.wheels:
            # Friction in its own call: combined with other keys it was left at 0.5.
            c.changeDynamics(body, j, lateralFriction=p.friction)
            c.changeDynamics(body, j, maxJointVelocity=300.0)
        # Free the suspension and wheel joints of pybullet's default velocity motors.
        c.setJointMotorControlArray(body, self.susp + self.wheels, pb.VELOCITY_CONTROL, forces=[0.0] * 8)
        self.delta = 0.0
        self._command_steer(0.0)

    def set_motion(self, motion: tuple[float, float, float, float] | None) -> None:
        """Set the settled car moving with ``motion`` (see build), then read its state."""
        c, p, body = self.client, self.p, self.body
        if motion is not None:
            vx, vy, yaw_rate, delta = motion
            _, orn = c.getBasePositionAndOrientation(body)
            heading = _yaw(orn)
            cy, sy = math.cos(heading), math.sin(heading)
            c.resetBaseVelocity(body, [vx * cy - vy * sy, vx * sy + vy * cy, 0.0], [0.0, 0.0, yaw_rate])
            for j in self.wheels:
                c.resetJointState(body, j, c.getJointState(body, j)[0], vx / p.wheel_radius)
            for j in self.steer:
                c.resetJointState(body, j, delta, 0.0)
            self.delta = delta
            self._command_steer(delta)
        self.read_state()

    def friction(self) -> float:
        return self.client.getDynamicsInfo(self.body, self.wheels[0])[1]

    def _command_steer(self, delta: float) -> None:
        self.client.setJointMotorControlArray(
            self.body,
            self.steer,
            self.pb.POSITION_CONTROL,
            targetPositions=[delta, delta],
            forces=[5e4, 5e4],
            positionGains=[0.5, 0.5],
        )

    def forces(self, delta_cmd: float, throttle: float) -> None:
        """This physics step's commands and forces on the car (the world is stepped by the caller).

        Plain floats, not numpy: on four numbers numpy's call overhead costs more than the maths."""
        c, pb, p, body = self.client, self.pb, self.p, self.body
        # Steering actuator, rate-limited like the numpy model's.
        lim = p.steer_rate * self.time_step
        new = self.delta + min(max(delta_cmd - self.delta, -lim), lim)
        if new != self.delta:
            self.delta = new
            self._command_steer(new)
        (q0, v0, _, _), (q1, v1, _, _), (q2, v2, _, _), (q3, v3, _, _) = c.getJointStates(body, self.susp)
        k, d = p.spring_stiffness, p.spring_damping
        pre = self.preload
        arb_f = p.anti_roll_front * (q0 - q1)
        arb_r = p.anti_roll_rear * (q2 - q3)
        force = [
            -(pre[0] + k * q0 + d * v0) - arb_f,
            -(pre[1] + k * q1 + d * v1) + arb_f,
            -(pre[2] + k * q2 + d * v2) - arb_r,
            -(pre[3] + k * q3 + d * v3) + arb_r,
        ]
        c.setJointMotorControlArray(body, self.susp, pb.TORQUE_CONTROL, forces=force)
        vel, _ = c.getBaseVelocity(body)
        pos, orn = c.getBasePositionAndOrientation(body)
        yaw = _yaw(orn)
        v_fwd = vel[0] * math.cos(yaw) + vel[1] * math.sin(yaw)
        r = p.wheel_radius
        if throttle != 0.0:
            # Wheel loads from the suspension: what the tyres can take (traction control, ABS).
            grip = [p.friction * max(self.unsprung_weight - f, 0.0) * r for f in force]
            if throttle > 0:
                drive = throttle * min(p.max_drive_force, p.power / max(v_fwd, 1.0)) * r
                torque = [min(s * drive, TRACTION_LIMIT * g) for s, g in zip(self.drive_share, grip)]
                spin = max(v_fwd, 0.0) / r + DRIVE_SLIP
                target = [spin if s > 0 else 0.0 for s in self.drive_share]
            else:
                brake = -throttle * p.brake_force * r
                torque = [min(s * brake, BRAKE_LIMIT * g) for s, g in zip(self.brake_share, grip)]
                target = [0.0] * 4
        else:
            torque, target = [0.0] * 4, [0.0] * 4
        c.setJointMotorControlArray(body, self.wheels, pb.VELOCITY_CONTROL, targetVelocities=target, forces=torque)
        # Aerodynamic drag and rolling resistance on the chassis (world frame, at the CG).
        speed = math.hypot(vel[0], vel[1])
        if speed > 1e-6:
            f = (self.drag_k * speed * speed + self.f_roll * min(1.0, speed / 0.5)) / speed
            c.applyExternalForce(body, -1, [-f * vel[0], -f * vel[1], 0.0], pos, pb.WORLD_FRAME)

    def _physics_step(self, delta_cmd: float, throttle: float) -> None:
        self.forces(delta_cmd, throttle)
        self.client.stepSimulation()

    def advance(self, steer: float, throttle: float, dt: float) -> None:
        n = max(1, int(round(dt / self.time_step)))
        delta_cmd = steer * self.p.max_steer
        for _ in range(n):
            self._physics_step(delta_cmd, throttle)
        self.read_state()

    def snapshot(self) -> tuple:
        """What restore() puts back: the base's pose and velocities, every joint's state, the steering."""
        c, body = self.client, self.body
        joints = [c.getJointState(body, j)[:2] for j in range(c.getNumJoints(body))]
        return c.getBasePositionAndOrientation(body), c.getBaseVelocity(body), joints, self.delta

    def restore(self, saved: tuple) -> None:
        c, body = self.client, self.body
        (pos, orn), (lin, ang), joints, self.delta = saved
        c.resetBasePositionAndOrientation(body, pos, orn)
        c.resetBaseVelocity(body, lin, ang)
        for j, (q, qd) in enumerate(joints):
            c.resetJointState(body, j, q, qd)
        self._command_steer(self.delta)

    def read_state(self) -> None:
        c = self.client
        pos, orn = c.getBasePositionAndOrientation(self.body)
        vel, ang = c.getBaseVelocity(self.body)
        yaw = _yaw(orn)
        cy, sy = math.cos(yaw), math.sin(yaw)
        self.state = (pos[0], pos[1], yaw, vel[0] * cy + vel[1] * sy, -vel[0] * sy + vel[1] * cy, ang[2], pos[2])

    def close(self) -> None:
        if not self.own_world:
            return  # the world's owner disconnects it
        try:
            self.client.disconnect()
        except Exception:  # already gone
            pass


def _yaw(q) -> float:
    x, y, z, w = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class PybulletVehicle:
    """B pybullet cars of one preset, one physics client each; see the module docstring."""

    def __init__(
        self,
        car: CarPreset | str,
        batch: int = 10,
        time_step: float = TIME_STEP,
        solver_iterations: int = SOLVER_ITERATIONS,
        seed: int = 0,
        world: str = "own",
    ):
        """``world``: ``own``, a physics client per car (a car's motion does not depend on the batch), or
        ``shared``, every car a body of one client, stepped by one ``stepSimulation`` (the cars pass through
        each other; the solver's order couples their last digits)."""
        if world not in ("own", "shared"):
            raise ValueError(f"world must be own or shared, got {world!r}")
        self.car = load_preset(car)
        self.time_step, self.solver_iterations, self.seed = time_step, solver_iterations, seed
        self.world = world
        self._client = _connect() if world == "shared" else None
        self._dir = tempfile.TemporaryDirectory(prefix="hrlkit-car-")
        self.urdf_path = os.path.join(self._dir.name, f"{self.car.name}.urdf")
        with open(self.urdf_path, "w", encoding="utf-8") as f:
            f.write(car_urdf(self.car))
        self.cars: list[_Car] = []
        self._spare: list[_Car] = []
        self.sim_time = 0.0
        self.reset(np.zeros(batch), np.zeros((batch, 2)))

    def reset(self, headings: np.ndarray, positions: np.ndarray, motion: np.ndarray | None = None) -> None:
        """Rebuild every car's world and put the car at ``positions`` facing ``headings``: at rest, or with
        ``motion`` (B, 4) = (vx, vy, yaw rate, road-wheel angle) per car, moving so from a settled suspension.

        That is how a pybullet car's state is restored: what ``motion`` does not give (the suspension's
        travel and speed, the wheels' slip) starts from rest, so a restored car is near, not at, the car it
        was (CityDrive's atlas of the pybullet car says how near: its ``snaps``)."""
        headings = np.asarray(headings, dtype=float).reshape(-1)
        positions = np.asarray(positions, dtype=float).reshape(-1, 2)
        if headings.shape[0] != positions.shape[0]:
            raise ValueError(f"{headings.shape[0]} headings but {positions.shape[0]} positions")
        B = headings.shape[0]
        while len(self.cars) < B:  # a client kept from a larger batch before a new one (connecting costs ~60 ms)
            self.cars.append(self._spare.pop() if self._spare else self._new_car())
        while len(self.cars) > B:
            self._spare.append(self.cars.pop())
        moves = [None] * B if motion is None else [tuple(float(v) for v in row) for row in np.reshape(motion, (B, 4))]
        if self._client is None:
            for car, yaw, (x, y), move in zip(self.cars, headings, positions, moves):
                car.build(float(x), float(y), float(yaw), move)
        else:  # one world: every car loaded, settled together, then set moving
            _new_world(self._client, self.time_step, self.solver_iterations)
            for car, yaw, (x, y) in zip(self.cars, headings, positions):
                car.place(float(x), float(y), float(yaw))
            for _ in range(SETTLE_STEPS):
                self._world_step([(car, 0.0, -1.0) for car in self.cars])
            for car, move in zip(self.cars, moves):
                car.set_motion(move)
        self.sim_time = 0.0
        self._collect()

    def _world_step(self, commands: list) -> None:
        """One physics step of the shared world: each (car, road-wheel command, throttle)'s forces, one step."""
        for car, delta_cmd, throttle in commands:
            car.forces(delta_cmd, throttle)
        assert self._client is not None
        self._client.stepSimulation()

    def step(self, steer: np.ndarray, throttle: np.ndarray, dt: float, active: np.ndarray | None = None) -> None:
        """Advance every car (or only those where ``active`` is true) by ``dt`` seconds."""
        steer = np.clip(np.broadcast_to(np.asarray(steer, dtype=float), (len(self.cars),)), -1, 1)
        throttle = np.clip(np.broadcast_to(np.asarray(throttle, dtype=float), (len(self.cars),)), -1, 1)
        if self._client is None:
            for i, car in enumerate(self.cars):
                if active is None or active[i]:
                    car.advance(float(steer[i]), float(throttle[i]), dt)
        else:
            go = [i for i in range(len(self.cars)) if active is None or active[i]]
            frozen = [(car, car.snapshot()) for i, car in enumerate(self.cars) if i not in set(go)]
            commands = [(self.cars[i], float(steer[i]) * self.car.max_steer, float(throttle[i])) for i in go]
            for _ in range(max(1, int(round(dt / self.time_step)))):
                self._world_step(commands)
            for car, saved in frozen:  # the world moved every body: the inactive ones go back
                car.restore(saved)
            for i in go:
                self.cars[i].read_state()
        self.sim_time += dt
        self._collect()

    def _collect(self) -> None:
        s = np.array([car.state for car in self.cars], dtype=float).reshape(-1, 7)
        self.x, self.y, self.yaw, self.vx, self.vy, self.yaw_rate, self.z = (s[:, i].copy() for i in range(7))
        self.steer_angle = np.array([car.delta for car in self.cars], dtype=float)

    @property
    def speed(self) -> np.ndarray:
        return np.hypot(self.vx, self.vy)

    def friction(self) -> list[float]:
        """The wheels' friction as pybullet holds it (a check that it was set)."""
        return [car.friction() for car in self.cars]

    def _new_car(self) -> _Car:
        return _Car(self.car, self.urdf_path, self.time_step, self.solver_iterations, client=self._client)

    def close(self) -> None:
        for car in self.cars + self._spare:
            car.close()
        self.cars, self._spare = [], []
        if self._client is not None:
            try:
                self._client.disconnect()
            except Exception:  # already gone
                pass
            self._client = None
        self._dir.cleanup()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass
