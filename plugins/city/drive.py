"""The continuous Vancouver taxi: a car that drives on the city map (thesis §2.2–2.3, Fig. 2.3 right).

Constants of the domain (constructor options, declared in :class:`CityDriveSettings`):
target speed 60 km/h, control step 0.3 s, reward −0.75 per Drive step (§2.3,
§4.2), Pickup 0 / Dropoff +1500 when valid, −2500 when invalid.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

import hrlkit
from hrlkit.behaviour import Behaviour
from hrlkit.errors import ConfigError
from hrlkit.plugins.car import (
    PRESET_DIR,
    SCALAR,
    FollowPolicy,
    NumpyVehicle,
    PybulletVehicle,
    line_errors,
    load_preset,
    load_weights,
    reached,
    wrap_angle,
)
from hrlkit.simulator import Action, Variable

from .citymap import MAPS_DIR, CityMap
from .taxi_on_map import (  # noqa: F401  (re-exported: public names here too)
    DEFAULT_MAP,
    DEST,
    DROPOFF,
    LEGAL,
    PASS,
    PASSENGER_ACTIONS,
    PICKUP,
    STOPPED,
    TAXI,
    TaxiOnMap,
    max_plus_bellman,
    require_positive,
)

WEIGHTS_DIR = MAPS_DIR.parent / "weights"
DEFAULT_WEIGHTS = WEIGHTS_DIR / "follow_race.json"

# Action indices, in the order of CityDrive.actions (PICKUP = 1, DROPOFF = 2 from taxi_on_map).
DRIVE = 0
# State tuple indices, in the order of CityDrive.variables: TAXI, PASS, DEST, LEGAL, STOPPED from
# taxi_on_map, then the car.
LAST, X, Y, YAW, VX, VY = range(5, 11)
#: The car's full physical state (what a snapshot restores), in NumpyVehicle's names.
PHYS = NumpyVehicle.STATE  # a row of physical state, as the vehicles order it
#: What restores a pybullet car's motion (PybulletVehicle.reset's ``motion``), from a row of PHYS.
RESTORED = ("vx", "vy", "yaw_rate", "steer_angle")
#: The pybullet atlas drives this many cars at a time (each has a physics client of its own).
PYBULLET_BATCH = 32
#: A car slower than this (m/s) is stopped.
STOP_SPEED = 1e-3
#: The radius around a node (arriving, parked at) is at most this share of the map's shortest street.
NODE_RADIUS_SHARE = 0.45
#: Two actions this close are the same action (a replay matches the recorded one).
ACTION_TOLERANCE = 1e-9


@dataclass(frozen=True)
class CityDriveSettings:
    """The options of the driving taxi: declared once here, read by the constructor, the validator and the docs.

    ``map_file`` may also be a :class:`CityMap` already loaded.
    """

    map_file: str | os.PathLike | CityMap = hrlkit.setting(
        str(DEFAULT_MAP), "the map (YAML), relative to the hierarchy file", type="path"
    )
    car: str = hrlkit.setting(
        "race", "car preset: a name (hierarchies/cars/NAME.yaml) or a path", type="path", search=PRESET_DIR
    )
    vehicle: str = hrlkit.setting(
        "numpy", "vehicle simulator: numpy (fast) or pybullet (live physics only)", choices=("numpy", "pybullet")
    )
    follow_weights: str | os.PathLike = hrlkit.setting(
        str(DEFAULT_WEIGHTS), "trained Follow weights (JSON) the recorded legs are driven with", type="path"
    )
    speed_kmh: float = hrlkit.setting(60.0, "target speed", low=1.0)
    step_seconds: float = hrlkit.setting(0.3, "control step (s)", low=0.01)
    step_reward: float = hrlkit.setting(-0.75, "reward per Drive step")
    pickup_reward: float = hrlkit.setting(0.0, "reward of a valid pickup")
    dropoff_reward: float = hrlkit.setting(1500.0, "reward of a valid drop-off")
    invalid_reward: float = hrlkit.setting(-2500.0, "reward of an invalid pickup or drop-off")
    arrive_radius: float = hrlkit.setting(
        5.0,
        "a node is reached within this distance of the street's line and end (m; at most 45 % of the "
        "map's shortest street)",
        low=0.1,
    )
    node_radius: float = hrlkit.setting(
        25.0,
        "a car stopped this close to the node it reached is parked there (m; at most 45 % of the map's "
        "shortest street)",
        low=0.1,
    )
    leg_timeout: float = hrlkit.setting(90.0, "a recorded street must be driven within this time (s)", low=1.0)
    substep: float = hrlkit.setting(0.025, "integration substep of the numpy car (s)", low=0.001)
    driving: str = hrlkit.setting(
        "live",
        "live: every Drive step integrates the car's physics from its exact state; atlas: every street is "
        "driven once at start-up, intersection states are snapped to canonical ones and recorded legs replayed "
        "(fast, with an exact optimum; the pybullet car is restored near, not at, the canonical states)",
        choices=("live", "atlas"),
    )
    steer_noise: float = hrlkit.setting(
        0.0, "std of Gaussian noise added to every Drive step's steer command (command units; live driving)", low=0.0
    )
    throttle_noise: float = hrlkit.setting(
        0.0, "std of Gaussian noise added to every Drive step's throttle command (live driving)", low=0.0
    )
    grip_noise: float = hrlkit.setting(
        0.0, "relative std of the tyres' friction, drawn per episode (numpy car, live driving)", low=0.0, high=0.3
    )
    mass_noise: float = hrlkit.setting(
        0.0,
        "relative std of the car's mass (and its inertias), drawn per episode (numpy car, live driving)",
        low=0.0,
        high=0.3,
    )
    continuing: bool = hrlkit.setting(False, "a delivery brings a new passenger instead of ending the episode")
    max_steps: int = hrlkit.setting(6000, "primitive steps after which an episode is cut", low=1)


@dataclass
class Leg:
    """One recorded drive from a node state: the actions taken and what each step led to.

    ``obs[i]`` = (TaxiLoc, Stopped, LastLoc, X, Y, Yaw, Vx, Vy) after step i;
    ``phys[i]`` the full physical state after step i; ``end`` the node state
    reached after the last step (the snapped, canonical one).
    """

    actions: list  # [(steer, throttle)] per step
    obs: list  # per step, see above
    phys: np.ndarray  # (n, 11)
    end: int  # node-state index after the last step
    waypoint: int  # the node driven to, 0 for a park leg

    @property
    def steps(self) -> int:
        return len(self.actions)


class CityDrive(TaxiOnMap):
    """The hierarchical taxi of the thesis with continuous vehicle dynamics on a city map.

    Description
        A car (numpy dynamic bicycle model by default, the pybullet car with
        ``vehicle: pybullet``) drives on the road network of a city map: the
        streets are the straight lines between intersections. A passenger
        waits at one stand and wants to go to another; the taxi drives there,
        parks, picks up, drives to the destination, parks and drops off. The
        Follow task of the hierarchy drives one street with the trained
        15-weight tracking controller (thesis Fig. 3.1); the Drive primitive
        is one control step of the physics.

    State (Table 2.2), a tuple in this order
        TaxiLoc   node id where the taxi is, 0 while between intersections
        PassLoc   stand 1..S where the passenger waits, 0 = in the taxi
        PassDest  stand 1..S the passenger wants to go to
        LegalLoad empty and at the passenger's stand node, or loaded and at
                  the destination's node
        Stopped   the car is at a complete stop
        LastLoc   the intersection the car last left or reached (the start of
                  the street it is on; Follow's trajectory is LastLoc -> WP)
        X, Y, Yaw, Vx, Vy   the car's pose (m, rad) and body-frame speeds (m/s)
        Follow's errors Y_err, Omega_err, V_err, V_y are functions of these
        and of the waypoint (:func:`tracking_errors`).

    Actions
        Drive(steer, throttle)  one control step (0.3 s) of the physics.
                  The taxi reaches node w of a street LastLoc -> w when it is
                  within 5 m of the line and at most 5 m short of w (as in
                  the parking lot); then TaxiLoc = w. A car that stops within
                  ``node_radius`` of the node it reached is parked there
                  (TaxiLoc = that node).
        Pickup    valid iff Stopped, LegalLoad and the passenger waits.
        Dropoff   valid iff Stopped, LegalLoad and the passenger is aboard.

    Rewards and time
        Drive −0.75 and 0.3 s per step; Pickup 0 valid, −2500 invalid;
        Dropoff +1500 valid, −2500 invalid; each one control step of time.

    Termination
        A valid Dropoff ends the episode (``continuing=True``: a new
        passenger appears instead). Truncation is the executor's job.

    Start distribution
        TaxiLoc uniform over the nodes, the car at rest there facing along
        the street to its lowest-numbered neighbour; PassLoc uniform over
        stands, PassDest uniform over the others.

    Driving: live (the default) or atlas
        ``driving: live`` integrates the car's physics at every Drive step
        from its exact state (one numpy car in Python floats,
        ``NumpyVehicle.step_one``; or pybullet): nothing is snapped, any
        controller may drive, and there is no exact optimum.

        ``driving: atlas`` makes the state of the car at an
        intersection canonical: arriving at node v by street u -> v, the
        car's physical state is set to the one it has when it drives that
        street from an ideal start (at u, on the line, at 60 km/h); a car
        that parks after arriving by u -> v stops in the state braking from
        that canonical one gives. So the car's state at every intersection
        is a function of (street it came by, moving or parked), or of the
        start node. Every drive from such a state with the simulator's
        Follow weights, and every park, is simulated once at start-up for
        all streets in one vectorised batch, and a Drive step whose (steer,
        throttle) equals the recorded one (to 1e-9) replays the recorded
        step instead of integrating the physics again (the physics is
        deterministic, so this is the same result). Any other action runs
        the physics live from the exact state. The approximation is the
        snap at intersections: the car's position there moves by at most one
        control step's travel along the street (~5 m), its speed and heading
        by what the tracking controller has not yet settled. The learners
        then see a graph of node states with physics-measured costs, whose
        optimum is exact.

        The pybullet car's full state cannot be set, so its atlas restores
        each canonical state by pose, velocities and road-wheel angle, the
        suspension settled from rest (``PybulletVehicle.reset``), before it
        drives a street from there, and does the same when a Drive step
        leaves the recorded legs. Its legs, and so its optimum, are pybullet's
        from those restored states: exact for the graph it drives, the
        restore aside. A live pybullet run reports that atlas's optimum as
        its yardstick, as a live numpy run reports the numpy atlas's.

    Reference
        Thesis §2.2–2.3 (tasks, Table 2.2), §3.2.1 (Follow), §4.2 (0.3 s steps,
        ~60 km/h).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        """Takes the fields of :class:`CityDriveSettings`, positionally in their order or by name."""
        s = self.settings = CityDriveSettings(*args, **kwargs)
        require_positive(
            speed_kmh=s.speed_kmh,
            step_seconds=s.step_seconds,
            max_steps=s.max_steps,
            arrive_radius=s.arrive_radius,
            node_radius=s.node_radius,
            substep=s.substep,
        )
        if s.vehicle not in ("numpy", "pybullet"):
            raise ConfigError(f"vehicle must be numpy or pybullet, got '{s.vehicle}'")
        super().__init__(s.map_file)
        try:
            fw = load_weights(s.follow_weights)
        except Exception as exc:  # a CheckpointError names the file and the problem ("FILE: error: ...")
            raise ConfigError(str(exc).replace(": error: ", ": ", 1)) from None
        self.follow_weights = str(s.follow_weights)
        self.weights = fw.weights
        self.car_name, self.vehicle_kind = s.car, s.vehicle
        self.target_speed = s.speed_kmh / 3.6
        self.step_seconds, self.step_reward = float(s.step_seconds), float(s.step_reward)
        self.pickup_reward, self.dropoff_reward = float(s.pickup_reward), float(s.dropoff_reward)
        self.invalid_reward = float(s.invalid_reward)
        # The radii are the car's scale, not the map's; on a map of very short streets they shrink so that the
        # circles around an edge's two ends never overlap (45 % of the shortest street at most).
        cap = NODE_RADIUS_SHARE * min(e.length for e in self.map.edges.values())
        self.arrive_radius, self.node_radius = min(float(s.arrive_radius), cap), min(float(s.node_radius), cap)
        self.leg_steps = int(math.ceil(s.leg_timeout / s.step_seconds))
        self.substep = float(s.substep)
        self.atlas = s.driving == "atlas"
        self.actuation_noise = (float(s.steer_noise), float(s.throttle_noise))
        self.dynamics_noise = (float(s.grip_noise), float(s.mass_noise))
        noisy = [k for k in ("steer_noise", "throttle_noise", "grip_noise", "mass_noise") if getattr(s, k) > 0.0]
        if noisy and self.atlas:
            raise ConfigError(f"{noisy[0]} needs driving: live (the atlas replays noise-free legs)")
        if any(self.dynamics_noise) and s.vehicle != "numpy":
            raise ConfigError(f"{noisy[-1]} needs the numpy car (a {s.vehicle} car's mass and grip are fixed)")
        self.deterministic = not noisy  # the noise is drawn from the episode's generator: seeded, reproducible
        self.repeats_states = self.atlas  # live, the car's floats never repeat: loops are found by the rest
        self.continuing, self.max_steps = bool(s.continuing), int(s.max_steps)

        self.xy = np.vstack([[0.0, 0.0], self.map.coords])  # row = node id
        self.edge_list = sorted(self.map.edges)
        self.edge_index = {e: i for i, e in enumerate(self.edge_list)}
        N, E = self.n_nodes, len(self.edge_list)
        # Node states: 0..N-1 start(u), N..N+E-1 arrived(e), N+E..N+2E-1 parked(e).
        self.n_node_states = N + 2 * E
        self.variables = self._taxi_variables("node id where the taxi is, 0 between intersections") + (
            Variable("LastLoc", "int", 1, N, "the intersection the taxi last left or reached"),
            Variable("X", "float", doc="car position x (m)"),
            Variable("Y", "float", doc="car position y (m)"),
            Variable("Yaw", "float", doc="car heading (rad, anticlockwise from +x)"),
            Variable("Vx", "float", doc="forward speed (m/s)"),
            Variable("Vy", "float", doc="lateral speed, + left (m/s)"),
        )
        self.actions = (
            Action("Drive", ("steer", "throttle"), "one control step of the physics", ((-1, 1), (-1, 1))),
        ) + PASSENGER_ACTIONS
        self._live = self._make_vehicle(1)
        self._solutions: dict = {}
        self.legs: list[list[Leg]] = [[] for _ in range(self.n_node_states)]
        self.node_state_phys = np.zeros((self.n_node_states, len(PHYS)))
        self.sim_steps_precomputed = 0
        self.snaps: list[tuple[float, float, float]] = []  # (position m, speed m/s, heading rad) per leg
        self._prepared = False  # the atlas is driven on first use (prepare): validating a file stays cheap
        self._state: tuple | None = None

    def prepare(self) -> None:
        """Drive the atlas (every street from every node state) once, the first time it is needed."""
        if not self._prepared:
            self._prepared = True
            try:
                self._build_atlas()
            finally:
                if self._pybullet_pool is not None:
                    self._pybullet_pool.close()
                    self._pybullet_pool = None

    # -- vehicles ------------------------------------------------------------------------
    def _make_vehicle(self, batch: int):
        if self.vehicle_kind == "pybullet":
            return PybulletVehicle(self.car_name, batch=batch)
        return NumpyVehicle(self.car_name, batch=batch, substep=self.substep)

    def _batch(self, phys: np.ndarray):
        """Cars at the physical states ``phys`` (rows): the numpy car exactly; the pybullet car restored by
        pose, velocities and road-wheel angle, its suspension settled (``PybulletVehicle.reset``)."""
        if self.vehicle_kind == "pybullet":  # one set of clients for every batch of the atlas
            if self._pybullet_pool is None:
                self._pybullet_pool = PybulletVehicle(self.car_name, batch=len(phys))
            v = self._pybullet_pool
            v.reset(phys[:, 2], phys[:, :2], motion=phys[:, [PHYS.index(k) for k in RESTORED]])
            return v
        v = NumpyVehicle(self.car_name, batch=len(phys), substep=self.substep)
        v.put(phys)
        return v

    @staticmethod
    def _read(v) -> np.ndarray:
        """The physical state of every car as rows (a car model without a quantity gives 0)."""
        zero = np.zeros_like(np.asarray(v.x, dtype=float))
        return np.stack([np.asarray(getattr(v, name, zero), dtype=float) for name in PHYS], axis=1)

    def _policy(self):
        return FollowPolicy(self.weights)

    # -- geometry ------------------------------------------------------------------------
    def tracking_errors(self, s: Sequence, wp: int) -> tuple[float, float, float, float, float, float]:
        """(along, Y_err, Omega_err, V_err, V_y, length) of state s on the street LastLoc -> wp."""
        return self.street_errors(int(s[LAST]), int(wp), s[X], s[Y], s[YAW], s[VX], s[VY])

    def street_errors(
        self, u: int, w: int, x: float, y: float, yaw: float, vx: float, vy: float
    ) -> tuple[float, float, float, float, float, float]:
        """The tracking errors of one car on the street u -> w (one car, in floats)."""
        (ax, ay), (bx, by) = self.xy[u], self.xy[w]
        return line_errors(ax, ay, bx, by, x, y, yaw, vx, vy, self.target_speed, SCALAR)

    # -- the atlas: canonical node states and every recorded leg ---------------------------
    def _start_phys(self, u: int) -> np.ndarray:
        succ = self._succ[u]
        d = self.xy[succ[0]] - self.xy[u] if succ else np.array([1.0, 0.0])
        out = np.zeros(len(PHYS))
        out[0:2], out[2] = self.xy[u], math.atan2(d[1], d[0])
        return out

    def _build_atlas(self) -> None:
        """Canonical arrivals, park legs and every drive leg, each batch in one vectorised run."""
        N, E = self.n_nodes, len(self.edge_list)
        for u in range(1, N + 1):
            self.node_state_phys[u - 1] = self._start_phys(u)
        if not self.atlas:
            return
        # 1. Canonical arrival at v by u -> v: drive the street from an ideal start at u.
        ideal = np.zeros((E, len(PHYS)))
        for i, (u, v) in enumerate(self.edge_list):
            d = self.xy[v] - self.xy[u]
            ideal[i, 0:2], ideal[i, 2], ideal[i, 3] = self.xy[u], math.atan2(d[1], d[0]), self.target_speed
        arrive, _ = self._drive_batch(
            ideal, [u for u, _ in self.edge_list], [v for _, v in self.edge_list], record=False
        )
        self.node_state_phys[N : N + E] = arrive
        # 2. Parking from each canonical arrival: brake (steer 0, throttle -1) to a stop.
        self._park_batch()
        # 3. Every street out of every node state.
        starts, froms, tos = [], [], []
        for k in range(self.n_node_states):
            u = self._node_of(k)
            for w in self._succ[u]:
                starts.append(k)
                froms.append(u)
                tos.append(w)
        self._drive_batch(self.node_state_phys[starts], froms, tos, record=True, sources=starts)

    def _node_of(self, k: int) -> int:
        N = self.n_nodes
        if k < N:
            return k + 1
        return self.edge_list[(k - N) % len(self.edge_list)][1]

    def _drive_batch(self, phys: np.ndarray, froms: list, tos: list, record: bool, sources: list | None = None):
        """Drive each row's street from[i] -> to[i] with the Follow policy until it reaches to[i]."""
        B = len(phys)
        if self.vehicle_kind == "pybullet" and B > PYBULLET_BATCH:  # a client per car: a few at a time
            arrive, steps = [], []
            for lo in range(0, B, PYBULLET_BATCH):
                part = slice(lo, lo + PYBULLET_BATCH)
                got = self._drive_batch(phys[part], froms[part], tos[part], record, sources and sources[part])
                arrive.append(got[0])
                steps += got[1] or []
            return np.concatenate(arrive), (steps if record else None)
        v = self._batch(phys)
        pol = self._policy()
        a, b = self.xy[np.array(froms)], self.xy[np.array(tos)]
        ax, ay, bx, by = a[:, 0], a[:, 1], b[:, 0], b[:, 1]
        active = np.ones(B, dtype=bool)
        arrive = np.zeros((B, len(PHYS)))
        steps = [[] for _ in range(B)] if record else None
        for _t in range(self.leg_steps):
            s, y_err, omega, v_err, v_y, length = line_errors(
                ax, ay, bx, by, v.x, v.y, v.yaw, v.vx, v.vy, self.target_speed
            )
            steer, throttle = pol.act(y_err, omega, v_y, v_err)
            v.step(steer, throttle, self.step_seconds, active=active)
            self.sim_steps_precomputed += int(active.sum())
            s, y_err, *_ = line_errors(ax, ay, bx, by, v.x, v.y, v.yaw, v.vx, v.vy, self.target_speed)
            done = active & reached(s, y_err, length, self.arrive_radius)
            now = self._read(v) if record or done.any() else None
            if record:
                for i in np.flatnonzero(active):
                    steps[i].append((float(steer[i]), float(throttle[i]), now[i]))
            if done.any():
                arrive[done] = now[done]
            active &= ~done
            if not active.any():
                break
        if active.any():
            i = int(np.flatnonzero(active)[0])
            raise ConfigError(
                f"the Follow weights {self.follow_weights} do not drive the street {froms[i]} -> "
                f"{tos[i]} of {self.map.file} within {self.leg_steps} control steps"
            )
        if record:
            for i in range(B):
                self._store_leg(sources[i], froms[i], tos[i], steps[i])
        return arrive, steps

    def _store_leg(self, k: int, u: int, w: int, steps: list) -> None:
        end = self.n_nodes + self.edge_index[(u, w)]
        phys = np.array([p for _, _, p in steps])
        # How far the snap to the canonical arrival moves the car (docs/vnav.md reports these).
        canon = self.node_state_phys[end]
        self.snaps.append(
            (
                math.hypot(*(phys[-1, :2] - canon[:2])),
                abs(phys[-1, 3] - canon[3]),
                abs(wrap_angle(phys[-1, 2] - canon[2])),
            )
        )
        phys[-1] = self.node_state_phys[end]  # snap to the canonical arrival
        obs = [(0, False, u) + tuple(float(x) for x in p[:5]) for p in phys]
        last = phys[-1]
        obs[-1] = (w, False, w) + tuple(float(x) for x in last[:5])
        self.legs[k].append(Leg([(st, th) for st, th, _ in steps], obs, phys, end, w))

    def _park_batch(self) -> None:
        N, E = self.n_nodes, len(self.edge_list)
        rec: list[list] = [[] for _ in range(E)]
        size = PYBULLET_BATCH if self.vehicle_kind == "pybullet" else E
        for lo in range(0, E, size):
            phys = self.node_state_phys[N + lo : N + min(E, lo + size)]
            B = len(phys)
            v = self._batch(phys)
            active = np.ones(B, dtype=bool)
            for _t in range(self.leg_steps):
                v.step(np.zeros(B), -np.ones(B), self.step_seconds, active=active)
                self.sim_steps_precomputed += int(active.sum())
                now = self._read(v)
                for i in np.flatnonzero(active):
                    rec[lo + i].append(now[i])
                active &= np.hypot(now[:, 3], now[:, 4]) >= STOP_SPEED
                if not active.any():
                    break
        for i, (_u, w) in enumerate(self.edge_list):
            phys_i = np.array(rec[i])
            k_arr, k_park = N + i, N + E + i
            self.node_state_phys[k_park] = phys_i[-1]
            near = math.hypot(*(phys_i[-1, :2] - self.xy[w])) <= self.node_radius
            obs = [(0, False, w) + tuple(float(x) for x in p[:5]) for p in phys_i]
            obs[-1] = ((w if near else 0), True, w) + obs[-1][3:]
            self.legs[k_arr].append(Leg([(0.0, -1.0)] * len(phys_i), obs, phys_i, k_park, 0))

    # -- the contract --------------------------------------------------------------------
    def reset(self, rng: np.random.Generator, start: tuple | None = None) -> tuple:
        self.prepare()
        self._rng = rng
        if start is not None:
            taxi, passenger, dest = int(start[TAXI]), int(start[PASS]), int(start[DEST])
            if not 1 <= taxi <= self.n_nodes:
                raise ValueError(f"a start must have the taxi at a node 1..{self.n_nodes}, got {taxi}")
            if not (0 <= passenger <= self.n_stands and 1 <= dest <= self.n_stands):
                raise ValueError(f"PassLoc must be 0..{self.n_stands} and PassDest 1..{self.n_stands}")
        else:
            taxi, passenger, dest = self._random_start(rng)
        self._passenger, self._dest = passenger, dest
        if any(self.dynamics_noise):
            self._live = self._episode_car(rng)
        self._enter_node_state(taxi - 1)
        return self._state

    def _episode_car(self, rng: np.random.Generator) -> NumpyVehicle:
        """This episode's car: friction and mass (with the inertias, the geometry kept) scaled by factors
        drawn around 1 (``grip_noise``, ``mass_noise``: their standard deviations), within [0.5, 1.5]."""
        grip, mass = (min(1.5, max(0.5, 1.0 + sd * float(rng.standard_normal()))) for sd in self.dynamics_noise)
        base = load_preset(self.car_name)
        car = replace(
            base,
            friction=base.friction * grip,
            mass=base.mass * mass,
            yaw_inertia=base.yaw_inertia * mass,
            roll_inertia=base.roll_inertia * mass,
            pitch_inertia=base.pitch_inertia * mass,
        )
        return NumpyVehicle(car, batch=1, substep=self.substep)

    def _enter_node_state(self, k: int) -> None:
        """Put the car in node state k (exact physical state) and start matching its legs."""
        self._k = k
        self._phys = self.node_state_phys[k].copy()
        self._restored = False  # the pybullet car is put at _phys when it next drives live
        self._candidates = self.legs[k] if self.atlas else []
        self._leg_step = 0
        u = self._node_of(k)
        N, E = self.n_nodes, len(self.edge_list)
        stopped = k < N or k >= N + E
        self._at = u
        self._arrival_edge = None if k < N else (k - N) % E
        self._set_state(u, stopped, u, self._phys)

    def _set_state(self, taxi: int, stopped: bool, last: int, phys) -> None:
        p, d = self._passenger, self._dest
        self._state = (
            taxi,
            p,
            d,
            self.legal_load(taxi, p, d),
            stopped,
            last,
            float(phys[0]),
            float(phys[1]),
            float(phys[2]),
            float(phys[3]),
            float(phys[4]),
        )

    def _move(self, action: int, args: Sequence[float] | None) -> tuple[tuple, float, bool, float]:
        if action == DRIVE:
            return self._drive(args)
        raise self._unknown_action(action)

    def drive_command(self, args: Sequence[float] | None) -> tuple[float, float]:
        """What the car does for Drive(``args``): (steer, throttle) with the actuation noise drawn.

        With :meth:`moved`, a Drive step whose physics someone else integrates (a fleet steps all its cars
        in one batch): ``drive_command``, then the car's new physical state to ``moved``.
        """
        if args is None or len(args) != 2:
            raise ValueError(f"Drive takes (steer, throttle), got {args!r}")
        steer, throttle = float(args[0]), float(args[1])
        sd_steer, sd_throttle = self.actuation_noise
        # What the car does, not what was commanded (the car clips to [-1, 1]); no draw for a noise of 0.
        if sd_steer:
            steer += sd_steer * float(self._rng.standard_normal())
        if sd_throttle:
            throttle += sd_throttle * float(self._rng.standard_normal())
        return steer, throttle

    def moved(self, phys: Sequence[float]) -> tuple[tuple, float, bool, float]:
        """The result of a Drive step that ended with the car at ``phys`` (live driving; see drive_command)."""
        if self.atlas:
            raise RuntimeError("moved() is for live driving: the atlas replays its own legs")
        self._after_move(np.asarray(phys, dtype=float))
        return self._state, self.step_reward, False, self.step_seconds

    def place(self, phys: Sequence[float]) -> tuple:
        """Put the car, standing at the node it is at, at the physical state ``phys`` instead (its heading
        and exact position; live driving): the state after reset of a car that stood there already."""
        if self.atlas:
            raise RuntimeError("place() is for live driving: the atlas's node states are canonical")
        self._phys, self._restored = np.asarray(phys, dtype=float).copy(), False
        taxi = self._state[TAXI]
        self._set_state(taxi, True, taxi, self._phys)
        return self._state

    def _drive(self, args) -> tuple[tuple, float, bool, float]:
        steer, throttle = self.drive_command(args)
        i = self._leg_step
        if self._candidates:
            matching = [
                leg
                for leg in self._candidates
                if i < leg.steps
                and abs(leg.actions[i][0] - steer) <= ACTION_TOLERANCE
                and abs(leg.actions[i][1] - throttle) <= ACTION_TOLERANCE
            ]
            if matching:
                leg = matching[0]
                self._restored = False  # the recorded state moves on; the pybullet car is not there
                if i + 1 == leg.steps:
                    self._enter_node_state(leg.end)
                    # The arrival step: moving at the node just reached, or parked there.
                    taxi, stopped, last = leg.obs[i][0], leg.obs[i][1], leg.obs[i][2]
                    self._set_state(taxi, stopped, last, self._phys)
                    if taxi == 0:  # stopped away from the node: no replay from here
                        self._candidates = []
                else:
                    self._candidates, self._leg_step = matching, i + 1
                    self._phys = leg.phys[i]
                    taxi, stopped, last = leg.obs[i][0], leg.obs[i][1], leg.obs[i][2]
                    self._set_state(taxi, stopped, last, self._phys)
                return self._state, self.step_reward, False, self.step_seconds
        self._candidates = []
        self._live_step(steer, throttle)
        return self._state, self.step_reward, False, self.step_seconds

    def _live_step(self, steer: float, throttle: float) -> None:
        """Integrate the physics from the exact current state; detect arrivals and parking."""
        v = self._live
        if self.vehicle_kind == "numpy":  # one car: the float path (PHYS is the vehicle's state order)
            phys = np.array(v.step_one(self._phys.tolist(), steer, throttle, self.step_seconds))
        else:
            if not self._restored:  # a new episode, or off the recorded legs: the car where they left it
                v.reset(self._phys[None, 2], self._phys[None, :2], self._phys[None, [PHYS.index(k) for k in RESTORED]])
                self._restored = True
            v.step(np.array([steer]), np.array([throttle]), self.step_seconds)
            phys = self._read(v)[0]
        self._after_move(phys)

    def _after_move(self, phys: np.ndarray) -> None:
        """The car is at ``phys`` after a Drive step: arrivals at an intersection, parking, leaving a node."""
        self._phys = phys
        last = self._state[LAST]
        speed = math.hypot(phys[3], phys[4])
        for w in self._succ[last]:
            s, y_err, *_, length = self.street_errors(last, w, phys[0], phys[1], phys[2], phys[3], phys[4])
            if reached(s, y_err, length, self.arrive_radius):
                if self.atlas:
                    self._enter_node_state(self.n_nodes + self.edge_index[(last, w)])
                    self._set_state(w, False, w, self._phys)
                else:
                    self._at, self._arrival_edge = w, None
                    self._set_state(w, speed < STOP_SPEED, w, phys)
                return
        at = self._at
        near = bool(at) and math.hypot(phys[0] - self.xy[at][0], phys[1] - self.xy[at][1]) <= self.node_radius
        if speed < STOP_SPEED and near:
            if self.atlas and self._arrival_edge is not None:
                self._enter_node_state(self.n_nodes + len(self.edge_list) + self._arrival_edge)
            self._set_state(at, True, at, self._phys)
            return
        if not near:
            self._at = 0  # left the node it reached: no parking there any more
        self._set_state(0, speed < STOP_SPEED, last, phys)

    def _board(self, passenger: int, dest: int) -> None:
        self._passenger, self._dest = passenger, dest  # what _set_state writes while the car drives
        super()._board(passenger, dest)

    def _start_state(self, taxi: int, passenger: int, dest: int) -> tuple:
        self.prepare()
        phys = self.node_state_phys[taxi - 1]
        return (taxi, passenger, dest, self.legal_load(taxi, passenger, dest), True, taxi) + tuple(
            float(x) for x in phys[:5]
        )

    # -- the optimum: shortest driving times over node states ------------------------------
    def _leg_return(self, n: int, gamma: float) -> tuple[float, float]:
        """(reward, discount) of a leg of ``n`` Drive steps."""
        return self.step_reward * (n if gamma == 1.0 else (1 - gamma**n) / (1 - gamma)), gamma**n

    def _leg_arrays(self, gamma: float):
        src, dst, r, g = [], [], [], []
        for k, legs in enumerate(self.legs):
            for leg in legs:
                if leg.waypoint == 0:
                    continue
                rk, gk = self._leg_return(leg.steps, gamma)
                src.append(k)
                dst.append(leg.end)
                r.append(rk)
                g.append(gk)
        return np.array(src), np.array(dst), np.array(r), np.array(g)

    def _park_value(self, gamma: float):
        """For each node state: (reward, discount, parked node state) of parking there (None: stopped)."""
        N, E = self.n_nodes, len(self.edge_list)
        out = {}
        for i in range(E):
            leg = next(leg for leg in self.legs[N + i] if leg.waypoint == 0)
            out[N + i] = self._leg_return(leg.steps, gamma) + (leg.end,)
        return out

    def _bellman(self, terminal: np.ndarray, src, dst, r, g) -> np.ndarray:
        return max_plus_bellman(terminal.copy(), src, dst, r, g, self.n_node_states + 1)

    def _solve(self, gamma: float):
        self.prepare()
        if not self.atlas:
            raise ValueError("the optimal return needs the recorded legs (driving: atlas, numpy car)")
        key = float(gamma)
        if key in self._solutions:
            return self._solutions[key]
        src, dst, r, g = self._leg_arrays(gamma)
        park = self._park_value(gamma)
        K, S = self.n_node_states, self.n_stands
        nodes = np.array([self._node_of(k) for k in range(K)])
        stopped = np.array([k < self.n_nodes or k >= self.n_nodes + len(self.edge_list) for k in range(K)])
        # Phase 2: passenger aboard, destination stand d.
        term2 = np.full((S, K), -np.inf)
        for d in range(S):
            dn = self.stand_nodes[d]
            for k in np.flatnonzero(nodes == dn):
                if stopped[k]:
                    term2[d, k] = self.dropoff_reward
                else:
                    rp, gp, kp = park[k]
                    term2[d, k] = rp + gp * self.dropoff_reward
        v2 = self._bellman(term2, src, dst, r, g)
        # Phase 1: fetch the passenger at stand p, then deliver to d.
        pairs = [(p, d) for p in range(S) for d in range(S) if d != p]
        term1 = np.full((len(pairs), K), -np.inf)
        for i, (p, d) in enumerate(pairs):
            pn = self.stand_nodes[p]
            for k in np.flatnonzero(nodes == pn):
                if stopped[k]:
                    term1[i, k] = self.pickup_reward + gamma * v2[d, k]
                else:
                    rp, gp, kp = park[k]
                    term1[i, k] = rp + gp * (self.pickup_reward + gamma * v2[d, kp])
        v1 = self._bellman(term1, src, dst, r, g)
        self._solutions[key] = (v1, v2, {pd: i for i, pd in enumerate(pairs)})
        return self._solutions[key]

    def _yardstick(self) -> CityDrive | None:
        """The simulator whose optimum this one reports: itself with the atlas; live, the same car, map and
        weights driven as an atlas (built on first use), whose optimum differs from the live one only by
        the snap at intersections (docs/vnav.md); with noise none (its optimum is an expectation not
        computed here)."""
        if self.atlas:
            return self
        if not self.deterministic:
            return None
        if self._atlas_twin is None:
            self._atlas_twin = CityDrive(**{**vars(self.settings), "map_file": self.map, "driving": "atlas"})
        return self._atlas_twin

    _atlas_twin: CityDrive | None = None
    _pybullet_pool: PybulletVehicle | None = None

    def optimal_return_from(self, state: Sequence, gamma: float = 1.0) -> float | None:
        """Optimal return of one episode from a start state (at rest at a node): exact with the atlas, the
        atlas's of the same car for live driving, None with noise."""
        twin = self._yardstick()
        if twin is None:
            return None
        if twin is not self:
            return twin.optimal_return_from(state, gamma)
        v1, v2, pairs = self._solve(gamma)
        taxi, p, d = int(state[TAXI]), int(state[PASS]), int(state[DEST])
        if p == d:
            return 0.0
        if p == 0:
            return float(v2[d - 1, taxi - 1])
        return float(v1[pairs[(p - 1, d - 1)], taxi - 1])

    def optimal_return(self, gamma: float = 1.0) -> float | None:
        """Optimal expected return over the start distribution (shortest driving times; see optimal_return_from)."""
        twin = self._yardstick()
        if twin is None:
            return None
        if twin is not self:
            return twin.optimal_return(gamma)
        v1, v2, pairs = self._solve(gamma)
        return float(np.mean(v1[:, : self.n_nodes]))

    def describe(self) -> dict[str, Any]:
        self.prepare()
        out = super().describe()
        out.update(
            {
                "map": self.map.facts(),
                "car": self.car_name,
                "vehicle": self.vehicle_kind,
                "follow_weights": self.follow_weights,
                "speed_kmh": self.target_speed * 3.6,
                "step_seconds": self.step_seconds,
                "driving": "atlas" if self.atlas else "live",
                "noise": {"steer": self.actuation_noise[0], "throttle": self.actuation_noise[1]}
                | {"grip": self.dynamics_noise[0], "mass": self.dynamics_noise[1]},
                "recorded_legs": sum(len(x) for x in self.legs),
                "precomputed_control_steps": self.sim_steps_precomputed,
            }
        )
        optimum = self.optimal_return()
        if optimum is not None:
            out["optimal_return"] = round(optimum, 3)
            out["optimum_of"] = "this atlas (exact)" if self.atlas else "the atlas of the same car (the snap aside)"
        return out


# -- the Follow task's behaviour ---------------------------------------------------------------


@dataclass(frozen=True)
class FollowEdgeSettings:
    """The options of the ``follow_edge`` task."""

    weights: str | None = hrlkit.setting(
        None, "Follow weights (JSON); default: the simulator's follow_weights", type="path"
    )
    child: int = hrlkit.setting(0, "which child is Drive", low=0)
    waypoint: str = hrlkit.setting("WP", "the task parameter holding the adjacent node to drive to")


class FollowEdge(Behaviour):
    """Follow(WP): the 15-weight tracking controller on the street LastLoc -> WP (thesis Fig. 3.1).

    Computes Y_err, Omega_err, V_err and V_y of the state against the street
    and returns (steer, throttle) for the Drive child. The weights default to
    the simulator's ``follow_weights`` (the ones its recorded legs were
    driven with); other weights still drive, through live physics.
    """

    def __init__(self, node, ctx, **settings: Any):
        """``settings`` are the fields of :class:`FollowEdgeSettings` (the loader passes every one)."""
        s = self.settings = FollowEdgeSettings(**settings)
        weights, child, waypoint = s.weights, s.child, s.waypoint
        sim = ctx.simulator
        if not isinstance(sim, CityDrive):
            raise ConfigError(f"behaviour 'follow_edge' needs the city_drive simulator, not '{type(sim).__name__}'")
        if waypoint not in node.params:
            raise ConfigError(f"task '{node.name}' has no parameter '{waypoint}' for the waypoint")
        if not 0 <= child < len(node.children):
            raise ConfigError(f"child index {child} is out of range (the task has {len(node.children)} children)")
        if weights is None:
            w = sim.weights
        else:
            path = Path(weights)
            if not path.is_absolute():
                path = ctx.base_dir / path
            try:
                w = load_weights(path).weights
            except Exception as exc:
                raise ConfigError(str(exc)) from None
        self.policy = FollowPolicy(w)
        self.sim, self.slot, self.wp = sim, child, node.params.index(waypoint)

    def act(self, s, p, rng):
        _, y_err, omega, v_err, v_y, _ = self.sim.street_errors(s[LAST], p[self.wp], s[X], s[Y], s[YAW], s[VX], s[VY])
        return self.slot, self.policy.act_one(y_err, omega, v_y, v_err)

    def export(self):
        """The street geometry and the controller's parameters (hrlkit.runtime drives with the same formulas)."""
        xy = [[float(x), float(y)] for x, y in self.sim.xy]  # row = node id
        return {
            "kind": "follow_edge",
            "slot": self.slot,
            "waypoint": self.wp,
            "state": [LAST, X, Y, YAW, VX, VY],
            "xy": xy,
            "target_speed": float(self.sim.target_speed),
            "law": list(self.policy.scalars),
        }
