"""A fleet on car physics: every taxi a live car of the ``city_drive`` map, all cars stepped in one batch.

The city's clock is the control step (0.3 s). In each step every taxi that
drives posts its Drive command, the city applies two rules of the road, then
steps every car together, one :class:`~hrlkit.plugins.car.NumpyVehicle` of
the whole fleet (the batched path: one array operation per physics substep
for all its cars), and each taxi's view reads its car's new state
(:meth:`CityDrive.moved`). A taxi that picks up, drops off or waits for a
passenger stands still, brakes on.

Rules of the road (what keeps two cars from one place)
    * Gap: a car brakes while another car in its lane is ahead of it along
      the street nearer than its braking distance at ``BRAKING`` m/s² plus a
      control step's travel plus ``GAP`` m, or a car stands in the road
      within that distance ahead (30° either side of its heading). A lane is
      a directed street, (LastLoc, the waypoint its driver follows:
      ``Driver.waypoint``): the two ways of a two-way street are two lanes.
    * Intersections: at most one car inside an intersection's circle (the
      simulator's node radius). A car outside it brakes while the circle ahead
      of it, within its braking distance, holds another car or has been
      claimed this step; a car about to enter a free circle claims it (the
      lower-numbered car first). A car inside a circle is never held by this
      rule, so it can always leave, and two cars cannot wait on each other's
      intersections (each leaves its own first).
    Each step a car was braked by a rule counts as waiting
    (``hours_waited_at_intersections`` of the report).

Yardstick
    The oracle fleet on the same stream: Follow along the shortest route by
    street length, then Park, Pickup or Dropoff, under the same rules. It is a
    documented planner, not an optimum: a learner that finds faster routes
    (the streets' driving times are not their lengths) can beat it.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

import hrlkit
from hrlkit.hierarchy import Hierarchy
from hrlkit.plugins.car import FollowPolicy, NumpyVehicle
from hrlkit.plugins.city import CityDrive

from .fleet import ARRIVAL, Driver, Taxi, Town, deliver, own_simulator

#: Free road (m) a car keeps ahead beyond its braking distance, and the deceleration it plans with (m/s²).
GAP, BRAKING = 8.0, 6.0
#: A car is "ahead" within this angle of the heading.
CONE = math.cos(math.radians(30.0))
#: A Drive command that holds a car still (a taxi standing: brakes on).
STAND = (0.0, -1.0)


class DriveOracle:
    """Follow along the shortest route by street length, then Park, Pickup or Dropoff."""

    def __init__(self, sim: CityDrive):
        self.sim = sim
        self.paths = sim.map.shortest_paths(weight=lambda e: e.length)
        self.follow = FollowPolicy(sim.weights)
        self.drive_action, self.pickup, self.dropoff = (sim.action_index(a) for a in ("Drive", "Pickup", "Dropoff"))
        names = ("TaxiLoc", "PassLoc", "PassDest", "Stopped", "LastLoc", "X", "Y", "Yaw", "Vx", "Vy")
        self.index = [sim.variable_index(n) for n in names]
        self.wp, self.parking = 0, False

    def act(self, s: Sequence) -> tuple[int, tuple | None]:
        taxi, waiting, dest, stopped, last, x, y, yaw, vx, vy = (s[i] for i in self.index)
        goal = self.sim.stand_node(int(waiting) if waiting > 0 else int(dest))
        if (taxi == goal or self.parking) and not stopped:
            self.parking = True  # Park: brakes until the car stands (it may roll past the circle's edge)
            return self.drive_action, (0.0, -1.0)
        self.parking = False
        if taxi == goal:
            self.wp = 0
            return (self.pickup if waiting > 0 else self.dropoff), None
        if taxi:  # at an intersection: the next one on the route
            self.wp = int(self.paths.next_hop[int(taxi) - 1, goal - 1])
        _, y_err, omega, v_err, v_y, _ = self.sim.street_errors(int(last), self.wp, x, y, yaw, vx, vy)
        return self.drive_action, self.follow.act_one(y_err, omega, v_y, v_err)

    def doing(self) -> str:
        return "shortest route"

    def waypoint(self) -> int | None:
        """The intersection its car is driving to along a street, or None (parking, standing)."""
        return None if self.parking or not self.wp else self.wp

    def drive(self, view: Any) -> bool:
        return deliver(self.act, view)

    def mean_trip_steps(self) -> float:
        """The single taxi's exact mean trip in control steps (its optimum over all starts, on the atlas)."""
        sim = self.sim
        optimum = sim.optimal_return()
        if optimum is None:
            raise hrlkit.RunError("a fleet on car physics needs the car's optimum (no noise)")
        return (sim.pickup_reward + sim.dropoff_reward - optimum) / -sim.step_reward


class DriveView(hrlkit.Simulator):
    """One taxi's view of a :class:`DriveCity`: the driving taxi's state and actions, its car in the batch."""

    deterministic = False  # the other cars hold it up

    def __init__(self, city: DriveCity, taxi: Taxi, sim: CityDrive):
        self.city, self.taxi, self.sim = city, taxi, sim
        self.variables, self.actions, self.max_steps = sim.variables, sim.actions, sim.max_steps
        self._drive = sim.action_index("Drive")
        self._loc, self._pas = sim.variable_index("TaxiLoc"), sim.variable_index("PassLoc")
        self._state: tuple = ()

    def reset(self, rng: np.random.Generator | None, start: tuple | None = None) -> tuple:
        p = self.taxi.passenger
        assert p is not None, "a taxi drives only once it has a passenger"
        self.sim.reset(self.city.rng, (self.taxi.node, p.stand, p.dest))
        self._state = self.sim.place(self.city.phys[self.taxi.id])  # where its car stands, as it stands
        return self._state

    def step(self, action: int, args: Sequence[float] | None = None) -> tuple[tuple, float, bool, float]:
        city, taxi = self.city, self.taxi
        if action == self._drive:
            taxi.request = self.sim.drive_command(args)
            city.wait_turn(taxi)
            s2, r, done, seconds = self.sim.moved(city.phys[taxi.id])
        else:  # a passenger's action: the car stands for the step
            s2, r, done, seconds = self.sim.step(action, args)
            taxi.request = STAND
            city.wait_turn(taxi)
        if s2[self._loc]:
            taxi.node = int(s2[self._loc])
        taxi.stepped(self._state, s2, self._pas, done, city.now)
        self._state = s2
        return s2, r, done, seconds


class DriveCity(Town):
    """One run of a fleet on car physics: the clock in control steps, the cars in one batch, the rules."""

    def __init__(
        self,
        sim: CityDrive,
        drivers: list[tuple[Driver, Hierarchy | None]],
        passengers_per_hour: float,
        seed: int,
        paths: np.ndarray,
        record: bool = False,
    ):
        """``paths``: street-length shortest paths between intersections (the dispatcher's)."""
        sim.prepare()
        self.phys = np.zeros((len(drivers), len(NumpyVehicle.STATE)))
        self.busy: list[Taxi] = []
        self.held = np.zeros(len(drivers), dtype=bool)
        self.claims: dict[int, int] = {}  # circle -> the car outside it that has claimed it
        self.xy = sim.coordinates()  # row = node id
        self.nodes = self.xy[1:]  # row k: node k + 1
        self.radius = sim.node_radius
        self._last = sim.variable_index("LastLoc")
        #: With ``record``: per step, every car's (x, y), the node whose circle it is in (0: none) and its lane.
        self.trace: list[tuple[np.ndarray, np.ndarray, list]] | None = [] if record else None
        super().__init__(sim, drivers, passengers_per_hour, seed, paths, sim.step_seconds)
        self.cars = NumpyVehicle(sim.car_name, batch=len(drivers), substep=sim.substep)
        self.cars.put(self.phys)

    def _view(self, taxi: Taxi) -> Any:
        return DriveView(self, taxi, own_simulator(self.sim))

    def _placed(self, taxi: Taxi) -> None:
        self.phys[taxi.id] = taxi.view.sim.node_state_phys[taxi.node - 1]  # at rest, facing along a street

    # -- the clock ---------------------------------------------------------------------
    def run(self, hours: float, frame_seconds: float | None = None) -> list[dict[str, Any]]:
        """Advance the city by ``hours``; with ``frame_seconds``, a picture that often (as :class:`City`)."""
        end = self.now + round(hours * 3600.0 / self.tick_seconds)
        every = None if frame_seconds is None else max(1, round(frame_seconds / self.tick_seconds))
        frames: list[dict[str, Any]] = []
        while self.now < end:
            if every is not None and self.now % every == 0:
                frames.append(self.picture(self.now))
            while self._events and self._events[0][0] <= self.now:
                _, _, kind, who = heapq.heappop(self._events)
                if kind == ARRIVAL:
                    self._arrive()
                else:  # START: the taxi sets off with its passenger
                    self._go_on(self.taxis[who])
            self._tick()
            self.now += 1
            for taxi in list(self.busy):
                self._go_on(taxi)
        return frames

    def _go_on(self, taxi: Taxi) -> None:
        """Let ``taxi`` take its last step's result and post this step's action (or end its episode)."""
        self._hand_over(taxi)
        if taxi.request is None:
            if taxi in self.busy:
                self.busy.remove(taxi)
            self._idle(taxi)
        elif taxi not in self.busy:
            self.busy.append(taxi)

    def _tick(self) -> None:
        """One control step of every car: the drivers' commands, the rules of the road, one batched step."""
        n = len(self.taxis)
        steer, throttle = np.zeros(n), np.full(n, STAND[1])
        driving = np.zeros(n, dtype=bool)
        for taxi in self.busy:
            if taxi.request is not None and taxi.request != STAND:
                steer[taxi.id], throttle[taxi.id] = taxi.request
                driving[taxi.id] = True
        lanes = [self._lane(t) for t in self.taxis]
        self.held = self._held(driving, lanes)
        throttle[self.held] = -1.0
        self.waited_steps += int(self.held.sum())
        moving = driving | (np.hypot(self.phys[:, 3], self.phys[:, 4]) > 0.0)  # a standing car stays put
        self.cars.step(steer, throttle, self.tick_seconds, active=moving)
        self.phys = np.stack([np.asarray(getattr(self.cars, k), dtype=float) for k in NumpyVehicle.STATE], axis=1)
        if self.trace is not None:
            self.trace.append((self.phys[:, :2].copy(), self._inside(), lanes))

    def _inside(self) -> np.ndarray:
        """The node (1..N) whose circle each car is in, or 0."""
        d = np.hypot(*(self.phys[:, None, :2] - self.nodes[None, :, :]).transpose(2, 0, 1))
        k = d.argmin(axis=1)
        return np.where(d[np.arange(len(d)), k] <= self.radius, k + 1, 0)

    def _lane(self, taxi: Taxi) -> tuple[int, int] | None:
        """The directed street (LastLoc, waypoint) its car follows, or None (parking or standing)."""
        wp = taxi.driver.waypoint() if taxi in self.busy and taxi.request != STAND else None
        if not wp:
            return None
        state = taxi.view._state
        return (int(state[self._last]), int(wp)) if state else None

    def _held(self, driving: np.ndarray, lanes: list[tuple[int, int] | None]) -> np.ndarray:
        """Which driving cars the rules of the road brake this step (``lanes``: each car's, ``_lane``)."""
        x, y, yaw, vx = (self.phys[:, j] for j in range(4))
        reach = np.maximum(vx, 0.0) ** 2 / (2.0 * BRAKING) + np.maximum(vx, 0.0) * self.tick_seconds
        inside = self._inside()
        held = np.zeros(len(self.taxis), dtype=bool)
        # Gap: the car ahead in the same lane (a directed street), or a car standing in the road ahead.
        xy = self.xy
        for i in np.flatnonzero(driving):
            lane = lanes[i]
            for j in range(len(self.taxis)):
                if j == i:
                    continue
                dx, dy = x[j] - x[i], y[j] - y[i]
                if lane is not None and lanes[j] == lane:
                    (ux, uy), (wx, wy) = xy[lane[0]], xy[lane[1]]
                    length = math.hypot(wx - ux, wy - uy) or 1.0
                    gap = (dx * (wx - ux) + dy * (wy - uy)) / length  # how far j is ahead of i along the street
                elif lanes[j] is None and not inside[j] and not driving[j]:  # standing in the road: any lane
                    dist = math.hypot(dx, dy)
                    gap = dist if dx * math.cos(yaw[i]) + dy * math.sin(yaw[i]) > CONE * dist else -1.0
                else:
                    continue
                if 0.0 < gap < reach[i] + GAP:
                    held[i] = True
                    break
        # Intersections: one car in a circle. A car in one holds it; a car outside that is within its braking
        # distance (and GAP) of the circle ahead of it claims that circle, or waits while another car holds
        # or has claimed it. A claim lasts until its car is in the circle, or no longer heads for it.
        hx, hy = np.cos(yaw), np.sin(yaw)
        claims = {int(k): int(i) for i, k in enumerate(inside) if k}
        wants: dict[int, int] = {}
        for i in np.flatnonzero(driving & (inside == 0)):
            to = self.nodes - self.phys[i, :2]
            d = np.hypot(to[:, 0], to[:, 1])
            near = np.flatnonzero((d - self.radius < reach[i] + GAP) & (to[:, 0] * hx[i] + to[:, 1] * hy[i] > CONE * d))
            if len(near):
                wants[int(i)] = int(near[np.argmin(d[near])]) + 1  # the nearest circle ahead
        kept = {k: i for k, i in self.claims.items() if wants.get(i) == k and k not in claims}
        for i in sorted(wants, key=lambda i: (wants[i] not in kept or kept[wants[i]] != i, i)):
            k = wants[i]
            owner = claims.get(k, kept.get(k))
            if owner is None or owner == i:
                kept[k] = i
            else:
                held[i] = True
        self.claims = kept
        return held

    def picture(self, step: int) -> dict[str, Any]:
        """The cars where they are, the passengers, the caption."""
        agents = [(float(self.phys[t.id, 0]), float(self.phys[t.id, 1]), f"taxi {t.id}") for t in self.taxis]
        return {"agents": agents, "marks": self.marks(), "caption": self.caption(step)}
