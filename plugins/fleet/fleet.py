"""A city with several taxis: each runs the same hierarchy, interleaved in simulated time (thesis §5.2).

Description
    N taxis (1–16) drive on one hop-mode city map (``city_hop``). Passengers
    arrive at the stands as a seeded Poisson stream, each with a uniformly
    drawn other stand as destination, and wait in one queue. A dispatcher
    gives the passenger who has waited longest to the nearest idle taxi (in
    driving time); that taxi then runs one episode of the hierarchy, the
    taxi problem of the thesis from where it stands: fetch, pick up, deliver.
    Whoever drives (a hierarchy's learners, or the oracle: shortest paths)
    sees the world through its own view, a :class:`~hrlkit.Simulator` whose
    state is its taxi's (TaxiLoc, PassLoc, PassDest, LegalLoad, Stopped).

One car per intersection
    A taxi holds the intersection it stands at, from the moment it enters
    until it leaves. A hop whose street ends at a held intersection waits at
    the end of that street, in arrival order, until the holder leaves; the
    wait is charged as driving (the hop's reward and seconds grow by −0.75
    and 0.3 s per control step waited). Leaving is never blocked, so taxis
    cannot deadlock on each other; an idle taxi holds its intersection too.

Time
    The clock counts the map's control steps (0.3 s): every action lasts a
    whole number of them, so events are ordered exactly, by (step, order of
    posting). Each taxi's driver runs in its own thread, but only one thread
    runs at a time and the clock decides which: a run is a deterministic
    function of its seeds.

Sharing
    ``share: all`` runs every taxi on one hierarchy, so one set of learners
    (one table, model or GP per task) learns from the whole fleet; ``none``
    loads the hierarchy once per taxi. What a learner remembers of the call
    in progress (:attr:`hrlkit.Learner.call_memory`, e.g. V_Nav's visit
    marks) is kept per taxi, so interleaved calls of one task do not mix; a
    learner that does not declare it (RAR, HAR) is refused.

Yardstick
    The oracle fleet: the same dispatcher, the same passenger stream and the
    same starting intersections, every taxi driving shortest paths in
    control steps (then Park, Pickup or Dropoff) — for one taxi alone that
    is the optimal policy (``tests/test_fleet.py`` holds it to the exact
    optimum). It does not plan around other taxis, so it is a documented
    planner, not an optimum of the fleet.

Passengers per hour
    ``load`` times what the fleet could carry if every trip were a one-taxi
    trip from a uniform intersection (the exact mean of the oracle's trip
    over all starts): above 1 a passenger is nearly always waiting, and
    deliveries per hour measure how fast the fleet drives.
"""

from __future__ import annotations

import copy
import heapq
import math
import threading
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

import hrlkit
from hrlkit.errors import ConfigError, did_you_mean
from hrlkit.executor import Executor, call_name
from hrlkit.hierarchy import Hierarchy
from hrlkit.loader import load_hierarchy
from hrlkit.plugins.city import CityDrive, CityHop, FollowEdge

START, FINISH, ENTER, ARRIVAL = range(4)  # event kinds, in the order they are resolved within one step


@dataclass(frozen=True)
class FleetSettings:
    """How many taxis, what they share and how busy the city is."""

    taxis: int = hrlkit.setting(4, "taxis in the city", low=1, high=16)
    share: str = hrlkit.setting(
        "all",
        "all: one set of learners for the whole fleet; none: one per taxi; or tasks (comma-separated, e.g. "
        "Navigate): those and every task they call have one learner for the fleet, the others one per taxi",
    )
    load: float = hrlkit.setting(
        1.5, "passengers per hour, in units of what the fleet carries on one-taxi oracle trips", low=0.01
    )


class Driver(Protocol):
    """Who drives a taxi: one delivery per call of ``drive``, and what it is doing, for people."""

    def drive(self, view: Any) -> bool:
        """Run one episode through ``view`` (reset, then steps); True when the passenger was delivered."""
        ...

    def doing(self) -> str:
        """What it is doing now (a call stack, for a replay's caption)."""
        ...

    def waypoint(self) -> int | None:
        """On car physics: the intersection its car drives to along a street now, or None (not following one)."""
        ...


@dataclass
class Passenger:
    """One passenger of the stream: where and when, and what became of them (control steps)."""

    arrived: int
    stand: int
    dest: int
    picked: int | None = None
    delivered: int | None = None


@dataclass
class Taxi:
    """One taxi: where it is, who drives it, and its thread's turn."""

    id: int
    node: int
    driver: Driver
    view: Any = None
    go: threading.Semaphore = field(default_factory=lambda: threading.Semaphore(0))
    thread: threading.Thread | None = None
    passenger: Passenger | None = None
    request: Any = None  # what it does now (the city's: a hop, a Drive command...), or None: its episode ended
    due: int = 0  # the step the action in progress ends at (before any wait)
    leg: tuple[int, int, int] | None = None  # the hop in progress: (from node, set off at, to node)
    waited: int = 0
    error: BaseException | None = None
    memory: list = field(default_factory=list)  # [(learner, names, this taxi's values)]

    def stepped(self, before: tuple, after: tuple, passloc: int, done: bool, now: int) -> None:
        """Its view went from ``before`` to ``after`` (PassLoc at index ``passloc``) at step ``now``: the
        passenger's pickup and delivery times."""
        p = self.passenger
        if p is not None and after[passloc] == 0 and before[passloc] > 0:
            p.picked = now
        if done and p is not None:
            p.delivered = now


class _Stop(BaseException):
    """Unwinds a taxi's driver when its city closes (not an error)."""


class Oracle:
    """Shortest paths in control steps, then Park, Pickup or Dropoff: the optimal policy of one taxi alone."""

    def __init__(self, sim: CityHop):
        self.sim = sim
        self.paths = sim.map.shortest_paths(weight=lambda e: sim.hop_steps[(e.source, e.target)])
        self.hop, self.park = sim.action_index("Hop"), sim.action_index("Park")
        self.pickup, self.dropoff = sim.action_index("Pickup"), sim.action_index("Dropoff")
        self.loc, self.pas = sim.variable_index("TaxiLoc"), sim.variable_index("PassLoc")
        self.dest, self.stopped = sim.variable_index("PassDest"), sim.variable_index("Stopped")

    def act(self, s: Sequence) -> tuple[int, tuple | None]:
        taxi, waiting = int(s[self.loc]), int(s[self.pas])
        goal = self.sim.stand_node(waiting if waiting > 0 else int(s[self.dest]))
        if taxi != goal:
            return self.hop, (int(self.paths.next_hop[taxi - 1, goal - 1]),)
        if not s[self.stopped]:
            return self.park, None
        return (self.pickup if waiting > 0 else self.dropoff), None

    def doing(self) -> str:
        return "shortest paths"

    def waypoint(self) -> int | None:
        return None  # hops: the city knows where each one goes

    def drive(self, view: Any) -> bool:
        return deliver(self.act, view)

    def mean_trip_steps(self) -> float:
        """The exact mean length in control steps of a one-taxi trip over the start distribution.

        A taxi at rest at a uniform intersection, a passenger at a uniform stand going to a uniform other
        stand: drive, park (not if it already stands there), pick up, drive, park (likewise), drop off.
        """
        sim = self.sim
        d = self.paths.matrix
        nodes = np.array([sim.stand_node(k) for k in range(1, sim.n_stands + 1)]) - 1
        fetch = d[:, nodes] + np.where(d[:, nodes] > 0, sim.park_steps, 0)  # (intersections, stands)
        legs = d[np.ix_(nodes, nodes)]
        deliver = legs + np.where(legs > 0, sim.park_steps, 0) + 2  # with the pickup and the drop-off
        other = ~np.eye(sim.n_stands, dtype=bool)
        total = fetch[:, :, None] + deliver[None, :, :]
        return float(total[:, other].mean())


def deliver(act: Any, view: Any) -> bool:
    """One delivery through ``view``, every action ``act(state)``: True when the passenger arrived."""
    s = view.reset(None)
    for _ in range(view.max_steps):
        a, args = act(s)
        s, _, done, _ = view.step(a, args)
        if done:
            return True
    return False


class TaxiView(hrlkit.Simulator):
    """One taxi's view of a :class:`City`: the hop taxi's state and actions, its time shared with the fleet."""

    deterministic = False  # the other taxis make its waits

    def __init__(self, city: City, taxi: Taxi, sim: CityHop):
        self.city, self.taxi, self.sim = city, taxi, sim
        self.variables, self.actions, self.max_steps = sim.variables, sim.actions, sim.max_steps
        self._loc, self._pas = sim.variable_index("TaxiLoc"), sim.variable_index("PassLoc")
        self._state: tuple = ()

    def reset(self, rng: np.random.Generator | None, start: tuple | None = None) -> tuple:
        p = self.taxi.passenger
        assert p is not None, "a taxi drives only once it has a passenger"
        # The taxi has been standing: at rest at its intersection, with the passenger it was given.
        self._state = self.sim.reset(self.city.rng, (self.taxi.node, p.stand, p.dest, False, True))
        return self._state

    def step(self, action: int, args: Sequence[float] | None = None) -> tuple[tuple, float, bool, float]:
        s2, r, done, seconds = self.sim.step(action, args)
        city, taxi = self.city, self.taxi
        moved = s2[self._loc] != self._state[self._loc]
        taxi.request = (round(seconds / city.tick_seconds), int(s2[self._loc]) if moved else None)
        city.wait_turn(taxi)
        if taxi.waited:
            r += self.sim.step_reward * taxi.waited
            seconds += taxi.waited * city.tick_seconds
        taxi.stepped(self._state, s2, self._pas, done, city.now)
        self._state = s2
        return s2, r, done, seconds


class Town:
    """What every fleet's city has: the passengers and their dispatcher, the taxis' threads and turns.

    A subclass keeps the clock and the taxis' motion (:class:`City`: hops on the map; the car-physics city
    of :mod:`.driving`), making each taxi's view (``_view``) and placing it at its start (``_placed``).
    """

    def __init__(
        self,
        sim: Any,
        drivers: list[tuple[Driver, Hierarchy | None]],
        passengers_per_hour: float,
        seed: int,
        paths: np.ndarray,
        tick_seconds: float,
    ):
        """``paths``: the map's shortest driving times between intersections (any unit: the dispatcher's)."""
        n = len(drivers)
        if n > sim.n_nodes:
            raise ConfigError(f"{n} taxis do not fit on a map of {sim.n_nodes} intersections (one car each)")
        self.sim, self.tick_seconds = sim, tick_seconds
        self.rng = np.random.default_rng([seed, 0])  # the taxis' simulators
        self._arrivals = np.random.default_rng([seed, 1])  # the passenger stream alone: the same for every fleet
        self.mean_gap = 3600.0 / passengers_per_hour  # seconds between arrivals
        self.paths = paths
        self.now = 0
        self.waiting: deque[Passenger] = deque()
        self.idle: list[Taxi] = []
        self.passengers: list[Passenger] = []
        self.abandoned = 0
        self.waited_steps = 0  # control steps taxis spent held up by other taxis
        self._events: list[tuple[int, int, int, int]] = []
        self._order = 0
        self._back = threading.Semaphore(0)
        self._closing = False
        self._next_arrival = 0.0
        starts = np.random.default_rng([seed, 2]).choice(sim.n_nodes, size=n, replace=False) + 1
        self.taxis = [Taxi(i, int(node), d) for i, ((d, _), node) in enumerate(zip(drivers, starts))]
        for taxi, (_, h) in zip(self.taxis, drivers):
            taxi.view = self._view(taxi)
            taxi.memory = [(lr, names, {}) for lr, names in _call_memories(h)] if h is not None else []
            self._placed(taxi)
            self.idle.append(taxi)
            taxi.thread = threading.Thread(target=self._live, args=(taxi,), daemon=True)
            taxi.thread.start()
        self._schedule_arrival()

    def _view(self, taxi: Taxi) -> Any:
        raise NotImplementedError

    def _placed(self, taxi: Taxi) -> None:
        """``taxi`` stands at ``taxi.node``, idle, before the city starts."""

    def _push(self, step: int, kind: int, who: int = -1) -> None:
        self._order += 1
        heapq.heappush(self._events, (step, self._order, kind, who))

    # -- passengers ----------------------------------------------------------------------
    def _schedule_arrival(self) -> None:
        self._next_arrival += self._arrivals.exponential(self.mean_gap)
        self._push(math.ceil(self._next_arrival / self.tick_seconds), ARRIVAL)

    def _arrive(self) -> None:
        n = self.sim.n_stands
        stand = int(self._arrivals.integers(1, n + 1))
        dest = int(self._arrivals.integers(1, n))
        p = Passenger(self.now, stand, dest + (dest >= stand))
        self.passengers.append(p)
        self.waiting.append(p)
        self._schedule_arrival()
        self._dispatch()

    def _dispatch(self) -> None:
        """The passenger who has waited longest to the nearest idle taxi (ties: the lower number)."""
        while self.waiting and self.idle:
            p = self.waiting.popleft()
            at = self.sim.stand_node(p.stand) - 1
            taxi = min(self.idle, key=lambda t: (self.paths[t.node - 1, at], t.id))
            self.idle.remove(taxi)
            taxi.passenger = p
            self._push(self.now, START, taxi.id)

    # -- turns -----------------------------------------------------------------------------
    def _hand_over(self, taxi: Taxi) -> None:
        """Let ``taxi``'s thread run until it hands the clock back (a driver's error is raised here)."""
        taxi.go.release()
        self._back.acquire()
        if taxi.error is not None:
            error, taxi.error = taxi.error, None
            raise error

    def _idle(self, taxi: Taxi) -> None:
        """``taxi``'s episode ended: it waits for a passenger."""
        taxi.passenger = None
        self.idle.append(taxi)
        self._dispatch()

    def wait_turn(self, taxi: Taxi) -> None:
        """In ``taxi``'s thread: hand the clock back, and take it again when the city says so."""
        for learner, names, mine in taxi.memory:
            for name in names:
                mine[name] = getattr(learner, name, _UNSET)
        self._back.release()
        self._take_turn(taxi)

    def _take_turn(self, taxi: Taxi) -> None:
        """In ``taxi``'s thread: wait for its turn, then give its learners back what they remember of its calls."""
        taxi.go.acquire()
        if self._closing:
            raise _Stop()
        for learner, names, mine in taxi.memory:
            for name in names:
                value = mine.get(name, _UNSET)
                if value is not _UNSET:  # (none yet: its first call of the task will set them afresh)
                    setattr(learner, name, value)

    def _live(self, taxi: Taxi) -> None:
        """A taxi's thread: one episode per passenger, for as long as the city runs."""
        try:
            self._take_turn(taxi)  # its first passenger
            while True:
                if not taxi.driver.drive(taxi.view):
                    self.abandoned += 1  # the step limit cut the episode: the passenger is not carried
                taxi.request = None
                self.wait_turn(taxi)
        except _Stop:
            pass
        except BaseException as exc:  # a driver's (a plugin's) error, raised again in the city's thread
            taxi.error = exc
        finally:
            self._back.release()

    def close(self) -> None:
        """Stop every taxi's thread."""
        self._closing = True
        for taxi in self.taxis:
            if taxi.thread is not None and taxi.thread.is_alive():
                taxi.go.release()
                self._back.acquire()
                taxi.thread.join()

    # -- what happened -----------------------------------------------------------------------
    def caption(self, step: int) -> str:
        delivered = sum(p.delivered is not None for p in self.passengers)
        lines = [f"{step * self.tick_seconds / 3600.0:5.2f} h: {delivered} delivered, {len(self.waiting)} waiting"]
        lines += [f"taxi {t.id}: {t.driver.doing() if t.passenger is not None else 'idle'}" for t in self.taxis]
        return "\n".join(lines)

    def marks(self) -> list[tuple[float, float, str]]:
        """The waiting passengers at their stands, and where each passenger aboard is going."""
        xy = self.sim.coordinates()
        marks = [(*map(float, xy[self.sim.stand_node(p.stand)]), "passenger") for p in self.waiting]
        for taxi in self.taxis:
            p = taxi.passenger
            if p is not None and p.picked is not None:
                marks.append((*map(float, xy[self.sim.stand_node(p.dest)]), "destination"))
        return marks

    def report(self) -> dict[str, Any]:
        hours = self.now * self.tick_seconds / 3600.0
        done = [p for p in self.passengers if p.delivered is not None]
        picked = [p for p in self.passengers if p.picked is not None]
        return {
            "hours": hours,
            "passengers": len(self.passengers),
            "delivered": len(done),
            "deliveries_per_hour": len(done) / hours if hours > 0 else 0.0,
            "mean_wait_s": (
                float(np.mean([p.picked - p.arrived for p in picked])) * self.tick_seconds if picked else None
            ),
            "abandoned": self.abandoned,
            "waiting_at_end": len(self.waiting),
            "hours_waited_at_intersections": self.waited_steps * self.tick_seconds / 3600.0,
        }


class City(Town):
    """One run of a fleet on a hop-mode map: the clock, who holds each intersection, whose turn it is."""

    def __init__(
        self,
        sim: CityHop,
        drivers: list[tuple[Driver, Hierarchy | None]],
        passengers_per_hour: float,
        seed: int,
        record: bool = False,
        paths: np.ndarray | None = None,
    ):
        """``paths``: the map's shortest driving times in control steps (``Oracle.paths.matrix``), if at hand."""
        self.holder: dict[int, Taxi] = {}
        self.queue_at: dict[int, deque[Taxi]] = {}
        self.trace: list[tuple[int, int, int, int]] | None = [] if record else None  # (step, taxi, node, +1/-1)
        super().__init__(
            sim, drivers, passengers_per_hour, seed, Oracle(sim).paths.matrix if paths is None else paths,
            sim.step_seconds,
        )  # fmt: skip

    def _view(self, taxi: Taxi) -> Any:
        return TaxiView(self, taxi, own_simulator(self.sim))

    def _placed(self, taxi: Taxi) -> None:
        self._enter(taxi, taxi.node)

    # -- the clock ---------------------------------------------------------------------
    def run(self, hours: float, frame_seconds: float | None = None) -> list[dict[str, Any]]:
        """Advance the city by ``hours`` of simulated time; with ``frame_seconds``, a picture that often.

        A picture (for :func:`hrlkit.replay.animate`): the taxis (moving along their streets), the waiting
        passengers, and a caption with the clock and what each taxi is doing.
        """
        end = self.now + round(hours * 3600.0 / self.tick_seconds)
        every = None if frame_seconds is None else max(1, round(frame_seconds / self.tick_seconds))
        frames: list[dict[str, Any]] = []
        at = self.now
        while self._events and self._events[0][0] <= end:
            while every is not None and at < self._events[0][0]:
                frames.append(self.picture(at))
                at += every
            self.now, _, kind, who = heapq.heappop(self._events)
            if kind == ARRIVAL:
                self._arrive()
            elif kind == FINISH:
                self._finish(self.taxis[who])
            else:  # START, ENTER: the taxi goes on now
                self._resume(self.taxis[who])
        self.now = end
        return frames

    def picture(self, step: int) -> dict[str, Any]:
        """What the city looks like at ``step`` (between the events before it and those at it)."""
        xy = self.sim.coordinates()
        agents = []
        for taxi in self.taxis:
            if taxi.leg is None:
                x, y = xy[taxi.node]
            else:  # on the street, or waiting at its end for the intersection
                u, t0, v = taxi.leg
                f = min(0.9, (step - t0) / max(1, taxi.due - t0))
                x, y = xy[u] + f * (xy[v] - xy[u])
            agents.append((float(x), float(y), f"taxi {taxi.id}"))
        return {"agents": agents, "marks": self.marks(), "caption": self.caption(step)}

    # -- intersections ---------------------------------------------------------------------
    def _enter(self, taxi: Taxi, node: int) -> None:
        assert node not in self.holder, f"two taxis at intersection {node}"
        self.holder[node] = taxi
        taxi.node, taxi.leg = node, None
        if self.trace is not None:
            self.trace.append((self.now, taxi.id, node, 1))

    def _leave(self, taxi: Taxi) -> None:
        node = taxi.node
        del self.holder[node]
        if self.trace is not None:
            self.trace.append((self.now, taxi.id, node, -1))
        queue = self.queue_at.get(node)
        if queue:
            nxt = queue.popleft()
            self._enter(nxt, node)
            self._push(self.now, ENTER, nxt.id)

    def _finish(self, taxi: Taxi) -> None:
        """The action of ``taxi`` ends now: a hop enters its intersection, or waits for it."""
        assert taxi.request is not None
        target = taxi.request[1]
        if target is None:
            self._resume(taxi)
        elif target in self.holder:
            self.queue_at.setdefault(target, deque()).append(taxi)
        else:
            self._enter(taxi, target)
            self._resume(taxi)

    # -- turns -----------------------------------------------------------------------------
    def _resume(self, taxi: Taxi) -> None:
        """Let ``taxi`` go on until it has posted its next action (or is idle)."""
        taxi.waited = self.now - taxi.due if taxi.request is not None else 0
        self.waited_steps += taxi.waited
        self._hand_over(taxi)
        if taxi.request is None:  # its episode ended: it waits for a passenger
            self._idle(taxi)
            return
        steps, target = taxi.request
        taxi.due = self.now + steps
        if target is not None:
            taxi.leg = (taxi.node, self.now, target)
            self._leave(taxi)
        self._push(taxi.due, FINISH, taxi.id)


_UNSET = object()


def own_simulator(sim: Any) -> Any:
    """A simulator of its own for one taxi (the map and tables shared; the state its own)."""
    return copy.copy(sim)


def _shared_tasks(share: str, h: Hierarchy, file: Any) -> list[str]:
    """The tasks whose learners the fleet shares, each below every task above it (``share``: all, none, tasks)."""
    if share == "all":
        names = list(h.nodes)
    elif share == "none":
        names = []
    else:
        names = [t.strip() for t in share.split(",") if t.strip()]
        unknown = [t for t in names if t not in h.nodes]
        if unknown or not names:
            raise ConfigError(
                f"{file}: share: {', '.join(unknown) or repr(share)} names no task"
                f"{did_you_mean(unknown[0], list(h.nodes)) if unknown else ''}; share is all, none or tasks "
                f"({', '.join(h.nodes)})"
            )
        names = list(dict.fromkeys(names + [n.name for t in names for n in h.nodes[t].nodes_below()]))
    return sorted(names, key=lambda n: len(h.nodes[n].nodes_below()))


def _call_memories(h: Hierarchy) -> list[tuple[Any, tuple[str, ...]]]:
    """Each learner of ``h`` (once) with the attributes that hold its call in progress."""
    out: list[tuple[Any, tuple[str, ...]]] = []
    for node in h.nodes.values():
        lr = node.learner
        if lr is not None and lr.call_memory and all(lr is not o for o, _ in out):
            out.append((lr, lr.call_memory))
    return out


class Fleet:
    """A fleet of taxis that learn one hierarchy file together (``share: all``), each alone (``none``), or
    sharing some tasks (``share: Navigate``: one V_Nav for the fleet, a Get and a Put per taxi)."""

    def __init__(self, file: Any, overrides: Sequence[str] = (), settings: FleetSettings | None = None, seed: int = 0):
        s = self.settings = settings or FleetSettings()
        if not 1 <= s.taxis <= 16:
            raise ConfigError(f"a fleet has 1 to 16 taxis, got {s.taxis}")
        if not s.load > 0:
            raise ConfigError(f"load (passengers per hour / what the fleet carries) must be above 0, got {s.load}")
        sets = list(overrides) + [f"training.seed={seed}"]
        count = 1 if s.share == "all" else s.taxis
        first = load_hierarchy(file, sets)
        if isinstance(first.simulator, CityDrive) and first.simulator.atlas:
            # Cars that hold each other up drive live: the atlas replays streets driven with no one else there.
            sets.append("simulator.params.driving=live")
            first = load_hierarchy(file, sets)
        self.hierarchies = [first] + [load_hierarchy(file, sets) for _ in range(count - 1)]
        self.shared_tasks = _shared_tasks(s.share, self.hierarchies[0], file)
        for h in self.hierarchies[1:]:
            for name in self.shared_tasks:  # the tasks below first: each serves what its children serve
                learner = self.hierarchies[0].nodes[name].learner
                if learner is not None:
                    learner.serve_also(h)
        sim = self.hierarchies[0].simulator
        if not isinstance(sim, (CityHop, CityDrive)):
            raise ConfigError(
                f"{file}: a fleet drives taxis on a city map (simulator city_hop or city_drive); this hierarchy's "
                f"is {type(sim).__name__}"
            )
        #: True on car physics (city_drive): every car stepped in one batch under the rules of the road.
        self.physics = isinstance(sim, CityDrive)
        for node in self.hierarchies[0].nodes.values():
            if node.learner is not None and node.learner.call_memory is None:
                raise ConfigError(
                    f"{file}: task '{node.name}': its learner {type(node.learner).__name__} does not declare "
                    "call_memory, so taxis cannot run its calls interleaved; a fleet runs learners that do "
                    "(maxq_q, mb_maxq, q_learning, vnav, rmax, rmaxq)"
                )
        for h in self.hierarchies:
            h.simulator.prepare()
        self.sim, self.seed = sim, seed
        self.oracle: Any
        if self.physics:
            from .driving import DriveOracle

            self.oracle = DriveOracle(sim)
        else:
            self.oracle = Oracle(sim)
        trips_per_hour = 3600.0 / (self.oracle.mean_trip_steps() * sim.step_seconds)
        self.passengers_per_hour = s.load * s.taxis * trips_per_hour
        self.training = self._city(learn=True, seed=seed)

    def hierarchy_of(self, taxi: int) -> Hierarchy:
        return self.hierarchies[taxi % len(self.hierarchies)]

    def _city(self, learn: bool, seed: int) -> Any:
        drivers: list[tuple[Driver, Hierarchy | None]] = []
        for i in range(self.settings.taxis):
            h = self.hierarchy_of(i)
            drivers.append((_Learned(h, np.random.default_rng([self.seed, 3, i]), learn), h))
        return self._town(drivers, seed)

    def _town(self, drivers: list[tuple[Driver, Hierarchy | None]], seed: int) -> Any:
        """The city these drivers drive on: hops (:class:`City`) or car physics (``DriveCity``)."""
        if self.physics:
            from .driving import DriveCity

            return DriveCity(self.sim, drivers, self.passengers_per_hour, seed, paths=self.oracle.paths.matrix)
        return City(self.sim, drivers, self.passengers_per_hour, seed, paths=self.oracle.paths.matrix)

    def train(self, hours: float) -> None:
        """Let the learning fleet drive on for ``hours`` of city time."""
        self.training.run(hours)

    @property
    def fleet_hours(self) -> float:
        """The city time the fleet has learned for (each taxi drove that long)."""
        return self.training.now * self.sim.step_seconds / 3600.0

    def evaluate(self, hours: float, seed: int, frame_seconds: float | None = None) -> dict[str, Any]:
        """The greedy fleet on the passenger stream of ``seed``, for ``hours``: deliveries per hour, waits.

        With ``frame_seconds``, the report's "frames" hold a picture of the city that often (``animate``).
        """
        return _measure(self._city(learn=False, seed=seed), hours, frame_seconds)

    def animate(self, out: Any, hours: float, seed: int, frame_seconds: float = 5.0, fps: int = 10) -> dict[str, Any]:
        """Draw the greedy fleet of :meth:`evaluate` as a .gif or .mp4: the taxis, the passengers, the tasks."""
        from hrlkit.replay import animate

        report = self.evaluate(hours, seed, frame_seconds)
        animate(out, self.sim.draw_background, report["frames"], fps)
        return {**{k: v for k, v in report.items() if k != "frames"}, "frames": len(report["frames"])}

    def evaluate_oracle(self, hours: float, seed: int) -> dict[str, Any]:
        """The oracle fleet on the same stream, from the same intersections."""
        drivers: list[tuple[Driver, Hierarchy | None]] = [(self.oracle, None)] * self.settings.taxis
        if self.physics:  # the oracle remembers its waypoint: one per taxi
            from .driving import DriveOracle

            drivers = [(DriveOracle(self.sim), None) for _ in range(self.settings.taxis)]
        return _measure(self._town(drivers, seed), hours)

    def close(self) -> None:
        self.training.close()


class _Learned:
    """A taxi driven by a hierarchy: an executor of it on the taxi's view (made at its first episode)."""

    def __init__(self, h: Hierarchy, rng: np.random.Generator, learn: bool):
        self.h, self.rng, self.learn = h, rng, learn
        self.executor: Executor | None = None

    def drive(self, view: Any) -> bool:
        if self.executor is None:
            self.executor = Executor(self.h, simulator=view)
        return self.executor.run_episode(self.rng, learn=self.learn).terminated

    def doing(self) -> str:
        ex = self.executor
        return " > ".join(call_name(n, p) for n, p in ex.stack) if ex is not None and ex.stack else "starting"

    def waypoint(self) -> int | None:
        """The waypoint of the innermost Follow call (a task driven by ``follow_edge``) on the stack, if any."""
        ex = self.executor
        for node, params in reversed(ex.stack if ex is not None else []):
            if isinstance(node.behaviour, FollowEdge):
                return int(params[node.behaviour.wp])
        return None


def _measure(city: City, hours: float, frame_seconds: float | None = None) -> dict[str, Any]:
    try:
        frames = city.run(hours, frame_seconds)
        return {**city.report(), **({"frames": frames} if frame_seconds is not None else {})}
    finally:
        city.close()
