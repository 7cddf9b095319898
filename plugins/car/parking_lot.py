"""The empty parking lot where the Follow task learns to drive (thesis §3.2.1, §4.1).

Description
    A round trip on flat ground: the start S = (0, 0) and one waypoint
    W = (LEG_LENGTH, 0). An episode starts at rest at S, facing one of N
    evenly spaced headings (2 pi k / N, k = 0..N-1; 0 points at W). The car
    accelerates to 60 km/h and tracks the straight line S->W; when it reaches
    W the trajectory becomes the line W->S, so the car performs a U-turn and
    drives back; reaching S ends the episode. This is exactly how the Follow
    task is used in the Vancouver hierarchy: Follow(W) tracks the straight
    line from the current waypoint to W and terminates at W (§2.3), and a
    U-turn is a Follow whose next waypoint lies behind the car.

State (tracking errors, Table 2.2, in the current leg's coordinates)
    ``Y_err``: signed lateral distance (m) from the leg's line, positive when
    the car is left of it; ``Omega_err``: car yaw minus the leg's heading,
    wrapped to (-pi, pi]; ``V_err`` = forward speed - 60 km/h (m/s);
    ``V_y``: the car's lateral velocity in its own frame (m/s).

Actions
    steer, throttle in (-1, 1) every CONTROL_STEP = 0.25 s (§4.1).

Rewards (eq. 4.1)
    R = -sum_t [1 Y~^2 + 0.95 V~^2 + 1 Omega~^2 + 0.5 a~'a~] with
    a = (steer, throttle) and each error normalised to (-1, 1) by
    e~ = tanh(e / e0): Y0 = 0.5 m, V0 = 1.67 m/s (10 % of the target speed),
    Omega0 = 0.3 rad (a~ = a, already in (-1, 1)). Y0 and V0 are the
    tolerances a good controller is judged by (mean |Y_err| < 0.5 m, speed
    within 10 %), Omega0 a 17 degree heading error, so 1 means "at the
    tolerance" for each. The tanh keeps one per-step cost below 3.95, so the
    large errors of a U-turn or of a car that is lost do not drown the
    straight-line tracking errors. The value of a policy is the mean R over
    the N episodes.

Termination
    Leg i ends when the car is within ARRIVE_RADIUS (5 m) of the leg's line
    and at most ARRIVE_RADIUS short of (or past) its end point: the car has
    reached the waypoint. The episode succeeds when the second leg ends.
    It fails after MAX_TIME (60 s), or as soon as the car is more than
    LOST_DISTANCE (50 m) from the segment S-W. A failed episode is charged
    the largest per-step cost (MAX_STEP_COST = 3.95) for every control step
    it would still need to finish the round trip at the target speed (its
    remaining path length / (60 km/h x 0.25 s)); a lost car is charged that
    plus 3.95 for every step left until MAX_TIME. So a car that dawdles,
    stalls or gives up always scores below one that finishes as well, and
    the more of the trip it did, the less it loses.

Reference
    Thesis §3.2.1 (policy evaluation: 10 episodes, evenly spaced starting
    angles, accelerate from rest to 60 km/h, track to the waypoint, U-turn,
    drive back), §4.1 (0.25 s time step, eq. 4.1).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import hrlkit
from hrlkit import Action, Simulator, Variable

from .follow import FollowPolicy
from .presets import PRESET_DIR, CarPreset, load_preset
from .tracking import reached, tracking_errors, wrap_angle

TARGET_SPEED = 60 / 3.6  # m/s (§4.1)
CONTROL_STEP = 0.25  # s (§4.1)
LEG_LENGTH = 200.0  # m, start to waypoint
EPISODES = 10  # §3.2.1
ARRIVE_RADIUS = 5.0  # m
MAX_TIME = 60.0  # s (a good round trip takes 30-40 s)
LOST_DISTANCE = 50.0  # m from the segment S-W
PYBULLET_BATCH = 20  # pybullet cars (physics clients) stepped together by run_batch
#: eq. 4.1 weights, and the normalisation scales e0 of e~ = tanh(e / e0).
W_Y, W_V, W_OMEGA, W_ACTION = 1.0, 0.95, 1.0, 0.5
Y_SCALE, V_SCALE, OMEGA_SCALE = 0.5, TARGET_SPEED / 10, 0.3
MAX_STEP_COST = W_Y + W_V + W_OMEGA + 2 * W_ACTION
#: A control step counts as "on a straight" when the car is on a leg between these
#: fractions of its length (after the start / U-turn, before the waypoint).
STRAIGHT_FROM, STRAIGHT_TO = 0.4, 0.95
#: Columns of each recorded trajectory.
TRAJECTORY_COLUMNS = ("t", "x", "y", "yaw", "vx", "vy", "steer", "throttle", "leg", "y_err")


def start_headings(episodes: int = EPISODES) -> np.ndarray:
    """The evenly spaced starting headings 2 pi k / N, k = 0..N-1 (0 faces the waypoint)."""
    return 2 * math.pi * np.arange(episodes) / episodes


def step_cost(y_err, v_err, omega_err, steer, throttle) -> np.ndarray:
    """The bracket of eq. 4.1 for one control step (normalised errors, see module docstring)."""
    return (
        W_Y * np.tanh(y_err / Y_SCALE) ** 2
        + W_V * np.tanh(v_err / V_SCALE) ** 2
        + W_OMEGA * np.tanh(omega_err / OMEGA_SCALE) ** 2
        + W_ACTION * (steer * steer + throttle * throttle)
    )


@dataclass
class EvalResult:
    """One policy evaluation: the mean return and what the episodes did."""

    value: float  # mean over episodes of R (eq. 4.1)
    completed_round_trips: int  # episodes that got back to the start
    mean_abs_y_err: float  # mean |Y_err| (m) on the straights (nan if never there)
    mean_speed_on_straights: float  # mean forward speed (m/s) on the straights (nan if never there)
    sim_steps: int  # control steps simulated, all episodes together
    trajectories: list = field(default_factory=list)  # per episode, (T, len(TRAJECTORY_COLUMNS)) arrays
    episode_values: np.ndarray = field(default_factory=lambda: np.zeros(0))
    episode_completed: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))
    episode_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    speed_within_10pct: float = float("nan")  # fraction of straight samples within 10 % of the target

    @property
    def episodes(self) -> int:
        return int(self.episode_values.shape[0])

    def meets_goal(self, target_speed: float = TARGET_SPEED) -> bool:
        """All round trips done, mean |Y_err| < 0.5 m, mean straight speed within 10 %."""
        return (
            self.completed_round_trips == self.episodes
            and self.mean_abs_y_err < 0.5
            and abs(self.mean_speed_on_straights - target_speed) < 0.1 * target_speed
        )

    def summary(self) -> dict[str, Any]:
        return {
            "value": self.value,
            "completed_round_trips": self.completed_round_trips,
            "episodes": self.episodes,
            "mean_abs_y_err": self.mean_abs_y_err,
            "mean_speed_on_straights": self.mean_speed_on_straights,
            "speed_within_10pct": self.speed_within_10pct,
            "sim_steps": self.sim_steps,
        }


def make_simulator(car: CarPreset | str, sim: str, batch: int, **options):
    """A vehicle simulator by name: ``numpy`` (default) or ``pybullet``."""
    if sim == "numpy":
        from .vehicle_numpy import NumpyVehicle

        return NumpyVehicle(car, batch=batch, **options)
    if sim == "pybullet":
        from .vehicle_pybullet import PybulletVehicle

        return PybulletVehicle(car, batch=batch, **options)
    raise ValueError(f"unknown vehicle simulator '{sim}' (allowed: numpy, pybullet)")


class ParkingLot:
    """The parking-lot round trip (see the module docstring for the full description).

    ``run(policy, vehicle, headings)`` drives one episode per heading with
    all of them stepped together, and returns per-episode arrays.
    """

    def __init__(
        self,
        leg_length: float = LEG_LENGTH,
        target_speed: float = TARGET_SPEED,
        control_step: float = CONTROL_STEP,
        max_time: float = MAX_TIME,
        arrive_radius: float = ARRIVE_RADIUS,
        lost_distance: float = LOST_DISTANCE,
    ):
        self.leg_length, self.target_speed, self.control_step = leg_length, target_speed, control_step
        self.max_time, self.arrive_radius, self.lost_distance = max_time, arrive_radius, lost_distance
        self.waypoints = np.array([[0.0, 0.0], [leg_length, 0.0]])
        self.max_steps = int(round(max_time / control_step))

    def run(
        self, policy: FollowPolicy | None, vehicle, headings: np.ndarray, record: bool = True, act=None, stop=None
    ) -> dict[str, Any]:
        """Drive one episode per heading; return values, completion, steps and straight-line stats.

        Instead of a ``policy``, ``act(state)`` may give (steer, throttle) from the
        state tuple of :class:`ParkingLotSimulator` (one (B,) array per variable),
        and ``stop(state)`` a (B,) bool array of episodes that end there without
        any charge (a task's own termination): how the simulator plugin runs a
        whole batch of hierarchy episodes in lockstep.
        """
        trip = Trip(self, vehicle, headings, record)
        B = trip.B
        while True:
            if trip.t > 0:
                trip.judge()
            if trip.t >= self.max_steps:
                break
            if stop is not None:
                trip.active &= ~np.asarray(stop(trip.state()), dtype=bool)
            if not np.any(trip.active):
                break
            if act is None:
                steer, throttle = policy.act(trip.y_err, trip.omega, trip.v_y, trip.v_err)
            else:
                steer, throttle = act(trip.state())
                steer, throttle = np.broadcast_to(steer, (B,)), np.broadcast_to(throttle, (B,))
            trip.drive(steer, throttle)
        trajectories = []
        if record and trip.rows:
            stacked = np.stack(trip.rows)  # (T, B, columns)
            trajectories = [stacked[: max(trip.steps[i], 1), i].copy() for i in range(B)]
        abs_y = np.concatenate(trip.straight_abs_y) if trip.straight_abs_y else np.zeros(0)
        speed = np.concatenate(trip.straight_speed) if trip.straight_speed else np.zeros(0)
        return {
            "values": -trip.cost,
            "completed": trip.completed,
            "steps": trip.steps,
            "trajectories": trajectories,
            "straight_abs_y": abs_y,
            "straight_speed": speed,
        }

    def steps_to_go(self, s: np.ndarray, y_err: np.ndarray, leg: np.ndarray) -> np.ndarray:
        """Control steps the rest of the round trip takes at the target speed."""
        to_go = np.clip(self.leg_length - s, 0.0, None) + np.abs(y_err) + np.where(leg == 0, self.leg_length, 0.0)
        return to_go / (self.target_speed * self.control_step)

    def lost(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Cars farther than lost_distance from the segment S-W."""
        along = np.clip(x, 0.0, self.leg_length)
        return np.hypot(x - along, y) > self.lost_distance


class Trip:
    """B cars on their round trips, stepped together: the rules of the scenario, written once.

    ``drive(steer, throttle)`` charges the control step's cost (eq. 4.1) and moves
    the cars; ``judge()`` then applies the rules to the state they reached (the
    waypoint reached, home, lost, out of time) and charges a failure. The batch
    path (:meth:`ParkingLot.run`) and the one-episode simulator
    (:class:`ParkingLotSimulator`) are both this loop. The tracking errors of the
    current leg are attributes (``along``, ``y_err``, ``omega``, ``v_err``,
    ``v_y``, ``length``), one entry per car.
    """

    def __init__(self, lot: ParkingLot, vehicle, headings: np.ndarray, record: bool = False):
        headings = np.asarray(headings, dtype=float)
        self.lot, self.vehicle, self.B = lot, vehicle, headings.shape[0]
        S, W = lot.waypoints
        vehicle.reset(headings, np.tile(S, (self.B, 1)))
        self.t = 0  # control steps driven
        self.leg = np.zeros(self.B, dtype=int)  # 0: S->W, 1: W->S
        self.starts, self.ends = np.array([S, W]), np.array([W, S])
        self.cost = np.zeros(self.B)
        self.steps = np.zeros(self.B, dtype=int)
        self.active = np.ones(self.B, dtype=bool)
        self.completed = np.zeros(self.B, dtype=bool)
        self.straight_abs_y: list[np.ndarray] = []
        self.straight_speed: list[np.ndarray] = []
        self.rows: list[np.ndarray] | None = [] if record else None
        self.observe()

    def observe(self) -> None:
        """The tracking errors of every car on its current leg."""
        v, lot = self.vehicle, self.lot
        (self.along, self.y_err, self.omega, self.v_err, self.v_y, self.length) = tracking_errors(
            v.x, v.y, v.yaw, v.vx, v.vy, self.starts[self.leg], self.ends[self.leg], lot.target_speed
        )

    def state(self) -> tuple:
        """The state of every car, in the order of :attr:`ParkingLotSimulator.VARIABLES`."""
        v = self.vehicle
        return (self.y_err, self.omega, self.v_err, self.v_y, self.leg, v.x, v.y, v.yaw, v.speed)

    def drive(self, steer: np.ndarray, throttle: np.ndarray) -> np.ndarray:
        """One control step of every active car; returns each car's cost of the step."""
        lot, v = self.lot, self.vehicle
        cost = step_cost(self.y_err, self.v_err, self.omega, steer, throttle)
        self.cost += self.active * cost
        on = self.active & (self.along >= STRAIGHT_FROM * self.length) & (self.along <= STRAIGHT_TO * self.length)
        if np.any(on):
            self.straight_abs_y.append(np.abs(self.y_err[on]))
            self.straight_speed.append(v.vx[on])
        if self.rows is not None:
            self.rows.append(
                np.stack(
                    [
                        np.full(self.B, self.t * lot.control_step),
                        v.x,
                        v.y,
                        v.yaw,
                        v.vx,
                        v.vy,
                        steer,
                        throttle,
                        self.leg.astype(float),
                        self.y_err,
                    ],
                    1,
                )
            )
        self.steps += self.active
        v.step(steer, throttle, lot.control_step, active=self.active)
        self.t += 1
        self.observe()
        return cost

    def judge(self) -> np.ndarray:
        """Apply the rules to the state after ``t`` steps; returns each car's failure charge (0 for most)."""
        lot = self.lot
        charge = np.zeros(self.B)
        arrive = self.active & reached(self.along, self.y_err, self.length, lot.arrive_radius)
        if self.t < lot.max_steps:
            if np.any(arrive):
                home = arrive & (self.leg == 1)
                self.completed |= home
                self.active &= ~home
                switch = arrive & (self.leg == 0)
                if np.any(switch):
                    self.leg = np.where(switch, 1, self.leg)
                    self.observe()
            lost = self.active & lot.lost(self.vehicle.x, self.vehicle.y)
            if np.any(lost):
                # Lost: the rest of the trip at the worst cost, and every step left until the time is up.
                charge[lost] = MAX_STEP_COST * (
                    (lot.max_steps - self.t) + lot.steps_to_go(self.along, self.y_err, self.leg)[lost]
                )
                self.active &= ~lost
        else:
            # Out of time: a car that has just got home made it; the others are charged
            # what finishing would still have cost at worst.
            home = arrive & (self.leg == 1)
            self.completed |= home
            self.active &= ~home
            late = self.active
            charge[late] = MAX_STEP_COST * lot.steps_to_go(self.along, self.y_err, self.leg)[late]
            self.active = np.zeros(self.B, dtype=bool)
        self.cost += charge
        return charge


def _summarise(parts: Sequence[dict], target_speed: float) -> EvalResult:
    values = np.concatenate([p["values"] for p in parts])
    completed = np.concatenate([p["completed"] for p in parts])
    steps = np.concatenate([p["steps"] for p in parts])
    abs_y = np.concatenate([p["straight_abs_y"] for p in parts])
    speed = np.concatenate([p["straight_speed"] for p in parts])
    trajectories = [tr for p in parts for tr in p["trajectories"]]
    nan = float("nan")
    return EvalResult(
        value=float(values.mean()),
        completed_round_trips=int(completed.sum()),
        mean_abs_y_err=float(abs_y.mean()) if abs_y.size else nan,
        mean_speed_on_straights=float(speed.mean()) if speed.size else nan,
        sim_steps=int(steps.sum()),
        trajectories=trajectories,
        episode_values=values,
        episode_completed=completed,
        episode_steps=steps,
        speed_within_10pct=float(np.mean(np.abs(speed - target_speed) < 0.1 * target_speed)) if speed.size else nan,
    )


def _run_chunk(
    weights: list, car: Any, sim: str, headings: list, record: bool, scenario: dict, sim_options: dict
) -> dict:
    """Run some episodes in this process (module level: picklable for worker processes)."""
    lot = ParkingLot(**scenario)
    vehicle = make_simulator(car, sim, len(headings), **sim_options)
    try:
        return lot.run(FollowPolicy(weights), vehicle, np.asarray(headings), record=record)
    finally:
        vehicle.close()


def evaluate(
    weights: Any,
    car: CarPreset | str,
    sim: str = "numpy",
    episodes: int = EPISODES,
    workers: int = 1,
    pool: Executor | None = None,
    record: bool = True,
    scenario: dict | None = None,
    sim_options: dict | None = None,
) -> EvalResult:
    """Evaluate one weight vector on ``episodes`` evenly spaced starting headings.

    The numpy model runs all episodes vectorised in this process. With
    ``workers > 1`` the episodes are split into that many chunks, run by worker
    processes (a ``pool`` of them, e.g. :func:`make_pool`, or new ones), each
    with its own simulator (for pybullet: its own physics clients); the result
    does not depend on the split. ``scenario`` overrides ParkingLot's settings.
    """
    preset = load_preset(car)
    w = [float(x) for x in np.asarray(weights, dtype=float).reshape(-1)]
    FollowPolicy(w)  # validate before starting workers
    headings = start_headings(episodes)
    scenario, sim_options = dict(scenario or {}), dict(sim_options or {})
    lot_speed = scenario.get("target_speed", TARGET_SPEED)
    n_chunks = max(1, min(episodes, workers))
    chunks = [list(c) for c in np.array_split(headings, n_chunks)]
    jobs = [
        dict(weights=w, car=preset, sim=sim, headings=c, record=record, scenario=scenario, sim_options=sim_options)
        for c in chunks
    ]
    if pool is not None:
        parts = [f.result() for f in [pool.submit(_run_chunk, **job) for job in jobs]]
    elif len(jobs) > 1:
        with make_pool(len(jobs)) as own:
            parts = [f.result() for f in [own.submit(_run_chunk, **job) for job in jobs]]
    else:
        parts = [_run_chunk(**jobs[0])]
    return _summarise(parts, lot_speed)


def evaluate_many(
    weights: Any,
    car: CarPreset | str,
    episodes: int = EPISODES,
    record: bool = False,
    scenario: dict | None = None,
    sim_options: dict | None = None,
) -> list[EvalResult]:
    """Evaluate P weight vectors (a (P, 15) array) in one vectorised numpy run.

    Gives the same results as P calls of :func:`evaluate` with ``sim="numpy"``
    (the episodes do not interact), several times faster: for a Latin
    hypercube of initial samples or a random-search baseline.
    """
    W = np.atleast_2d(np.asarray(weights, dtype=float))
    P = W.shape[0]
    lot = ParkingLot(**(scenario or {}))
    headings = np.tile(start_headings(episodes), P)
    per_row = np.repeat(W, episodes, axis=0)
    vehicle = make_simulator(car, "numpy", P * episodes, **(sim_options or {}))
    out = lot.run(FollowPolicy(per_row), vehicle, headings, record=True)
    results = []
    for i in range(P):
        sl = slice(i * episodes, (i + 1) * episodes)
        # Straight-line statistics per policy come from its own trajectories.
        trajs = out["trajectories"][sl]
        part = {
            "values": out["values"][sl],
            "completed": out["completed"][sl],
            "steps": out["steps"][sl],
            "trajectories": trajs if record else [],
        }
        part["straight_abs_y"], part["straight_speed"] = _straight_samples(trajs, lot)
        results.append(_summarise([part], lot.target_speed))
    return results


def _straight_samples(trajectories: list, lot: ParkingLot) -> tuple[np.ndarray, np.ndarray]:
    """|Y_err| and speed of the recorded steps that were on a straight."""
    ys, vs = [], []
    col = {name: i for i, name in enumerate(TRAJECTORY_COLUMNS)}
    for tr in trajectories:
        leg = tr[:, col["leg"]]
        x = tr[:, col["x"]]
        s = np.where(leg == 0, x, lot.leg_length - x)
        on = (s >= STRAIGHT_FROM * lot.leg_length) & (s <= STRAIGHT_TO * lot.leg_length)
        ys.append(np.abs(tr[on, col["y_err"]]))
        vs.append(tr[on, col["vx"]])
    return (np.concatenate(ys) if ys else np.zeros(0)), (np.concatenate(vs) if vs else np.zeros(0))


def make_pool(workers: int) -> Executor:
    """A process pool for :func:`evaluate` that can be reused across evaluations.

    It uses the spawn start method: every worker is a fresh interpreter, so no
    physics client is ever shared across a fork.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"))


# -- the scenario as a simulator plugin ---------------------------------------------------


@dataclass(frozen=True)
class ParkingLotSettings:
    """The options of the parking-lot simulator, declared once (the defaults are the scenario's constants above)."""

    car: str = hrlkit.setting(
        "race",
        "a car preset: a name under hierarchies/cars/ (race, buggy) or a YAML path",
        type="path",
        search=PRESET_DIR,
    )
    physics: str = hrlkit.setting(
        "numpy", "the vehicle model: numpy (fast bicycle model) or pybullet", choices=("numpy", "pybullet")
    )
    episodes: int = hrlkit.setting(EPISODES, "evaluation episodes (evenly spaced starting headings)", low=1)
    leg_length: float = hrlkit.setting(LEG_LENGTH, "m from the start to the waypoint", low=20.0)
    target_speed_kmh: float = hrlkit.setting(60.0, "target speed (km/h)", low=1.0)
    control_step: float = hrlkit.setting(CONTROL_STEP, "seconds per Drive step", low=0.01, high=1.0)
    max_time: float = hrlkit.setting(MAX_TIME, "seconds before an episode fails", low=1.0)
    substep: float | None = hrlkit.setting(None, "physics substep (s); default: the model's own", low=1e-4)


class ParkingLotSimulator(Simulator):
    """The parking-lot round trip as an hrlkit simulator, for hierarchy files.

    Description:
        One car (a preset) on the parking lot described in this module; the
        physics is the numpy bicycle model (``physics: numpy``, the default)
        or the pybullet car (``physics: pybullet``): one YAML line switches.

    State:
        ``Y_err, Omega_err, V_err, V_y`` (Table 2.2, in the current leg's
        coordinates), ``leg`` (0 out, 1 back), ``x, y`` (m), ``yaw`` (rad),
        ``speed`` (m/s).

    Actions:
        ``Drive(steer, throttle)``: one control step of ``control_step`` s.

    Rewards:
        -(eq. 4.1 bracket) per step; a failed episode (lost, or out of time)
        is charged on its last step as :meth:`ParkingLot.run` charges it, so
        the return of an episode is exactly its value in :func:`evaluate`.

    Termination:
        Back at the start after the U-turn; or lost; or out of time.

    Start states:
        ``start_states()`` lists the ``episodes`` evenly spaced headings (a
        greedy evaluation of a hierarchy is then the thesis's policy
        evaluation); ``reset`` without a start draws a heading uniformly.

    ``run_batch(starts, act, stop)`` runs many episodes in lockstep (vectorised
    on the numpy model): what a black-box learner uses to evaluate a policy.
    ``begin_report()`` / ``report()`` collect what the goal is judged by.
    """

    VARIABLES = ("Y_err", "Omega_err", "V_err", "V_y", "leg", "x", "y", "yaw", "speed")
    supports_batch = True

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        """Takes the fields of :class:`ParkingLotSettings`, positionally in their order or by name."""
        s = self.settings = ParkingLotSettings(*args, **kwargs)
        physics, substep = s.physics, s.substep
        if physics not in ("numpy", "pybullet"):
            raise ValueError(f"physics '{physics}' is unknown (allowed: numpy, pybullet)")
        self.preset = load_preset(s.car)
        self.physics, self.n_episodes = physics, int(s.episodes)
        self.scenario = dict(
            leg_length=s.leg_length,
            target_speed=s.target_speed_kmh / 3.6,
            control_step=s.control_step,
            max_time=s.max_time,
        )
        self.lot = ParkingLot(**self.scenario)
        self.sim_options = (
            {} if substep is None else ({"substep": substep} if physics == "numpy" else {"time_step": substep})
        )
        self.max_steps = self.lot.max_steps
        self.deterministic = True
        #: Episodes one run_batch call should hold: a pybullet car is a physics client of its own.
        self.max_batch = None if physics == "numpy" else PYBULLET_BATCH
        self.variables = (
            Variable("Y_err", "float", doc="lateral error (m), + left of the line"),
            Variable("Omega_err", "float", -math.pi, math.pi, "heading error (rad)"),
            Variable("V_err", "float", doc="forward speed minus the target (m/s)"),
            Variable("V_y", "float", doc="lateral velocity in the car's frame (m/s)"),
            Variable("leg", "int", 0, 1, "0: to the waypoint, 1: back"),
            Variable("x", "float", doc="m"),
            Variable("y", "float", doc="m"),
            Variable("yaw", "float", doc="rad, anticlockwise from +x"),
            Variable("speed", "float", 0.0, None, "m/s"),
        )
        self.actions = (
            Action(
                "Drive", ("steer", "throttle"), "one control step with steer, throttle in (-1, 1)", ((-1, 1), (-1, 1))
            ),
        )
        self._vehicle = None
        self._reports: list[dict] | None = None

    # -- the Simulator contract (one episode at a time) ---------------------------------
    def start_states(self) -> list[tuple]:
        return [self._rest_state(h) for h in start_headings(self.n_episodes)]

    def _rest_state(self, heading: float) -> tuple:
        S, W = self.lot.waypoints
        _, y_err, omega, v_err, _, _ = tracking_errors(
            np.array([S[0]]),
            np.array([S[1]]),
            np.array([heading]),
            np.zeros(1),
            np.zeros(1),
            S[None],
            W[None],
            self.lot.target_speed,
        )
        return (
            float(y_err[0]),
            float(omega[0]),
            float(v_err[0]),
            0.0,
            0,
            float(S[0]),
            float(S[1]),
            float(wrap_angle(heading)),
            0.0,
        )

    def reset(self, rng: np.random.Generator, start: tuple | None = None) -> tuple:
        heading = float(rng.uniform(0.0, 2 * math.pi)) if start is None else float(start[7])
        if self._vehicle is None:
            self._vehicle = make_simulator(self.preset, self.physics, 1, **self.sim_options)
        self._trip = Trip(self.lot, self._vehicle, np.array([heading]))
        self._state = self._observe()
        return self._state

    def _observe(self) -> tuple:
        return tuple(float(x[0]) if i != 4 else int(x[0]) for i, x in enumerate(self._trip.state()))

    def step(self, action: int, args=None):
        trip = self._trip
        steer, throttle = (float(np.clip(a, -1.0, 1.0)) for a in args)
        cost = float(trip.drive(np.array([steer]), np.array([throttle]))[0])
        cost += float(trip.judge()[0])  # the rules of ParkingLot.run, on this one car
        self._state = self._observe()
        done = not trip.active[0]
        if done:
            self._record(bool(trip.completed[0]), trip.straight_abs_y, trip.straight_speed)
        return self._state, -cost, done, self.lot.control_step

    # -- many episodes at once ----------------------------------------------------------
    def run_batch(self, starts: list[tuple], act, stop=None) -> list[dict]:
        """Run one episode per start in lockstep; ``act(state) -> (steer, throttle)`` on (B,) arrays.

        Returns per episode {"return", "steps", "sim_seconds", "terminated"}, the
        same numbers as running each through the executor.
        """
        headings = np.array([s[7] for s in starts], dtype=float)
        lot = ParkingLot(**self.scenario)
        vehicle = make_simulator(self.preset, self.physics, len(headings), **self.sim_options)
        try:
            out = lot.run(None, vehicle, headings, record=self._reports is not None, act=act, stop=stop)
        finally:
            vehicle.close()
        res = []
        for i in range(len(headings)):
            res.append(
                {
                    "return": float(out["values"][i]),
                    "steps": int(out["steps"][i]),
                    "sim_seconds": float(out["steps"][i]) * self.lot.control_step,
                    "terminated": True,
                }
            )
        if self._reports is not None:
            for i, tr in enumerate(out["trajectories"]):
                abs_y, speed = _straight_samples([tr], self.lot)
                self._reports.append({"completed": bool(out["completed"][i]), "abs_y": abs_y, "speed": speed})
        return res

    # -- what the goal is judged by ---------------------------------------------------
    def begin_report(self) -> None:
        """Start collecting the episodes for :meth:`report`."""
        self._reports = []

    def _record(self, completed: bool, abs_y: list, speed: list) -> None:
        if self._reports is not None:
            self._reports.append(
                {
                    "completed": completed,
                    "abs_y": np.concatenate(abs_y) if abs_y else np.zeros(0),
                    "speed": np.concatenate(speed) if speed else np.zeros(0),
                }
            )

    def report(self) -> dict:
        """Round trips completed, |Y_err| and speed on the straights, and the goal, since begin_report()."""
        reps, self._reports = self._reports or [], None
        abs_y = np.concatenate([r["abs_y"] for r in reps]) if reps else np.zeros(0)
        speed = np.concatenate([r["speed"] for r in reps]) if reps else np.zeros(0)
        target = self.lot.target_speed
        out = {
            "episodes": len(reps),
            "completed_round_trips": sum(r["completed"] for r in reps),
            "mean_abs_y_err_m": float(abs_y.mean()) if abs_y.size else None,
            "mean_speed_on_straights_kmh": float(speed.mean() * 3.6) if speed.size else None,
        }
        out["goal_met"] = bool(
            reps
            and out["completed_round_trips"] == len(reps)
            and abs_y.size
            and abs_y.mean() < 0.5
            and abs(speed.mean() - target) < 0.1 * target
        )
        out["goal"] = (
            "all round trips completed, mean |Y_err| < 0.5 m and mean speed within 10 % of "
            f"{target * 3.6:.0f} km/h on the straights"
        )
        return out

    def describe(self) -> dict:
        return {**super().describe(), "car": self.preset.name, "physics": self.physics, "episodes": self.n_episodes}

    def close(self) -> None:
        if self._vehicle is not None:
            self._vehicle.close()
            self._vehicle = None
