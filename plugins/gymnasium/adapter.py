"""Any Gymnasium environment as an hrlkit simulator.

The adapter makes ``gymnasium.make(env_id, **make_kwargs)`` and exposes:

* variables: one ``obs`` variable for a Discrete observation space, one
  float variable per component of a Box (``obs_0``, ``obs_1``, ...; integer
  intervals with ``bins``); or, with ``decode`` naming a
  method of the unwrapped env (Taxi's ``decode``), one variable per decoded
  component, named by ``variables``;
* actions: one per value of a Discrete action space, named by
  ``action_names`` (default a0, a1, ...);
* exact evaluation and the optimal return for toy-text style envs that
  publish ``P`` (their transition table) and ``initial_state_distrib``.

Gymnasium is an optional dependency: ``pip install hrlkit[gym]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

import hrlkit
from hrlkit import Action, Model, Simulator, Variable
from hrlkit.errors import ConfigError
from hrlkit.exact import ModelTooLarge, optimal_values, reachable, stationary_values

#: Observations of a Discrete space decoded once, up front, when there are at most this many.
DECODE_TABLE_LIMIT = 100_000


@dataclass(frozen=True)
class GymnasiumSettings:
    """The options of the adapter: declared once here, read by the constructor, the validator and the docs."""

    env_id: str = hrlkit.setting(doc="the Gymnasium id, e.g. Taxi-v4")
    make_kwargs: dict | None = hrlkit.setting(None, "keyword arguments for gymnasium.make (e.g. is_rainy: true)")
    decode: str | None = hrlkit.setting(None, "a method of the unwrapped env that decodes a Discrete observation")
    variables: list | None = hrlkit.setting(None, "names of the decoded components (with decode)")
    action_names: list | None = hrlkit.setting(None, "names of the Discrete actions, in order")
    max_steps: int | None = hrlkit.setting(None, "step limit (at most the env's own TimeLimit)", low=1)
    check_steps: int = hrlkit.setting(
        20000, "random-action steps that check the env's published P against step() before it is trusted", low=0
    )
    step_seconds: float = hrlkit.setting(
        1.0, "simulated seconds per env step: what sim_seconds, sim_hours and rates per hour count", low=0.0
    )
    bins: int | list | None = hrlkit.setting(
        None,
        "a Box observation cut into equal intervals: one count for every dimension, or a list with one per "
        "dimension (0 keeps that dimension a float); the variables become integers 0 .. count - 1",
        type="any",
    )
    bounds: list | None = hrlkit.setting(
        None,
        "with bins: [low, high] per dimension where the Box's own bounds are infinite (or to narrow them); values "
        "outside fall in the first or last interval",
    )
    time_feature: bool = hrlkit.setting(
        False,
        "add a variable steps_left (primitive steps before the env's time limit) to the state: a policy that "
        "sees it can reach the optimum within the limit",
    )


class GymnasiumSimulator(Simulator):
    """A Gymnasium env behind the Simulator interface."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        """Takes the fields of :class:`GymnasiumSettings`, positionally in their order or by name."""
        s = self.settings = GymnasiumSettings(*args, **kwargs)
        env_id, make_kwargs, decode, variables = s.env_id, s.make_kwargs, s.decode, s.variables
        action_names, max_steps = s.action_names, s.max_steps
        try:
            import gymnasium
        except ImportError:
            raise ConfigError("the gymnasium simulator needs Gymnasium: pip install 'hrlkit[gym]'") from None
        try:
            self.env = gymnasium.make(env_id, **(make_kwargs or {}))
        except gymnasium.error.Error as exc:
            raise ConfigError(f"gymnasium cannot make '{env_id}': {exc}") from None
        self.raw = self.env.unwrapped
        spaces = gymnasium.spaces
        obs_space, act_space = self.env.observation_space, self.env.action_space
        if not isinstance(act_space, spaces.Discrete):
            raise ConfigError(
                f"'{env_id}' has a {type(act_space).__name__} action space; the adapter handles Discrete action spaces"
            )
        names = list(action_names) if action_names else [f"a{i}" for i in range(act_space.n)]
        if len(names) != act_space.n:
            raise ConfigError(f"action_names lists {len(names)} names, '{env_id}' has {act_space.n} actions")
        self.actions = tuple(Action(str(n)) for n in names)
        self.decoder = None
        self._decoded: list[tuple] | None = None  # the decoded state of each observation, where they are few
        self._cuts: list[tuple[int, float, float]] | None = None
        self.step_seconds = float(s.step_seconds)
        if decode:
            if not hasattr(self.raw, decode):
                raise ConfigError(f"'{env_id}' has no method '{decode}' to decode observations")
            method = getattr(self.raw, decode)
            sample = tuple(int(v) for v in method(0))
            names = list(variables) if variables else [f"obs_{i}" for i in range(len(sample))]
            if len(names) != len(sample):
                raise ConfigError(f"variables lists {len(names)} names, '{decode}' returns {len(sample)} values")
            self.decoder = lambda obs: tuple(int(v) for v in method(int(obs)))
            if isinstance(obs_space, spaces.Discrete) and obs_space.n <= 1_000_000:
                # Each decoded value's range, over every observation the env can give.
                seen = [self.decoder(i) for i in range(int(obs_space.n))]
                lows, highs = [min(col) for col in zip(*seen)], [max(col) for col in zip(*seen)]
                if len(seen) <= DECODE_TABLE_LIMIT:  # a list index per step instead of the env's decode()
                    self._decoded = seen
                self.variables = tuple(Variable(str(n), "int", lo, hi) for n, lo, hi in zip(names, lows, highs))
            else:
                self.variables = tuple(Variable(str(n), "int") for n in names)
        elif isinstance(obs_space, spaces.Discrete):
            self.variables = (Variable("obs", "int", 0, obs_space.n - 1),)
        elif isinstance(obs_space, spaces.Box):
            self.variables = self._box_variables(obs_space, s.bins, s.bounds)
        else:
            raise ConfigError(f"'{env_id}' has a {type(obs_space).__name__} observation space; use Discrete or Box")
        limit = getattr(self.env.spec, "max_episode_steps", None) if self.env.spec else None
        self.max_steps = min(x for x in (max_steps, limit, 10**9) if x is not None)
        self.timed = bool(s.time_feature)
        if self.timed:
            if self.max_steps >= 10**9:
                raise ConfigError(f"time_feature: '{env_id}' has no time limit; set max_steps")
            self.variables = tuple(self.variables) + (
                Variable("steps_left", "int", 0, self.max_steps, "primitive steps before the time limit", clock=True),
            )
        self._left = self.max_steps
        self._encode: dict[tuple, int] = {s: i for i, s in enumerate(self._decoded or ())}
        P = getattr(self.raw, "P", None)
        # Toy-text envs publish their transition table: deterministic if every entry has one outcome (and
        # step() follows it: the model check below revokes this when it does not).
        self.deterministic = bool(P) and all(len(outs) == 1 for acts in P.values() for outs in acts.values())
        self._checked: str | None = None  # None: not checked yet; "": P is the env; else why not
        self._model: Model | None = None
        self._optimal_cache: dict = {}
        self._time_note = ""

    def _state(self, obs) -> tuple:
        if self.timed:
            return self._observe(obs) + (self._left,)
        return self._observe(obs)

    def _observe(self, obs) -> tuple:
        if self._decoded is not None:
            return self._decoded[int(obs)]
        if self.decoder is None and isinstance(obs, (int, np.integer)):
            return (int(obs),)  # a Discrete observation: the common case first
        if self.decoder is not None:
            s = self.decoder(obs)
            self._encode[s] = int(obs)
            return s
        if np.ndim(obs) == 0:
            return (int(obs),)
        if self._cuts is not None:
            return tuple(
                float(v) if n == 0 else int(min(n - 1, max(0, math.floor((float(v) - lo) / (hi - lo) * n))))
                for v, (n, lo, hi) in zip(np.ravel(obs), self._cuts)
            )
        return tuple(float(v) for v in np.ravel(obs))

    def _box_variables(self, space: Any, bins: Any, bounds: Any) -> tuple[Variable, ...]:
        """obs_0 .. obs_{n-1}: floats, or with ``bins`` the interval each value falls in."""
        dims = int(np.prod(space.shape))
        self._cuts = None
        if bins is None:
            return tuple(Variable(f"obs_{i}", "float") for i in range(dims))
        counts = [bins] * dims if isinstance(bins, int) and not isinstance(bins, bool) else bins
        if (
            not isinstance(counts, list)
            or len(counts) != dims
            or not all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in counts)
        ):
            raise ConfigError(f"bins must be a count of 0 or more, or a list of {dims} such counts (one per dimension)")
        low, high = np.ravel(space.low).astype(float), np.ravel(space.high).astype(float)
        if bounds is not None:
            if len(bounds) != dims or not all(isinstance(b, list) and len(b) == 2 for b in bounds):
                raise ConfigError(f"bounds must be a list of {dims} pairs [low, high], one per dimension")
            low, high = np.array([float(b[0]) for b in bounds]), np.array([float(b[1]) for b in bounds])
        cuts, out = [], []
        for i, n in enumerate(counts):
            lo, hi = float(low[i]), float(high[i])
            if n and not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ConfigError(
                    f"bins: dimension {i} of the Box runs from {lo} to {hi}; give it finite bounds with "
                    f"bounds: [[low, high], ...]"
                )
            cuts.append((n, lo, hi))
            out.append(Variable(f"obs_{i}", "int", 0, n - 1) if n else Variable(f"obs_{i}", "float"))
        self._cuts = cuts
        return tuple(out)

    def reset(self, rng, start=None):
        obs, _ = self.env.reset(seed=int(rng.integers(2**31 - 1)))
        self._left = self.max_steps
        if start is not None:
            # Toy-text envs keep their state in `s`; that is what start states set.
            self.raw.s = self._index_of(start)
            obs = self.raw.s
            if self.timed:
                self._left = int(start[-1])
        return self._state(obs)

    def _index_of(self, state: tuple) -> int:
        """The env's own state number of a state tuple (steps_left left out)."""
        if self.timed:
            state = tuple(state[:-1])
        if self.decoder is None:
            return int(state[0])
        if state not in self._encode:
            for i in range(self.raw.observation_space.n):
                self._encode[self.decoder(i)] = i
        return self._encode[state]

    def step(self, action, args=None):
        obs, reward, terminated, truncated, _ = self.env.step(int(action))
        self._left -= 1
        # With the steps left in the state the time limit is part of the world: 0 left is terminal.
        return self._state(obs), float(reward), bool(terminated) or (self.timed and self._left <= 0), self.step_seconds

    def prepare(self) -> None:
        self.model()  # the check decides whether the env is deterministic, as the executor will ask

    # -- the model of toy-text envs, checked ---------------------------------------------
    def model(self) -> Model | None:
        """The env's published ``P`` and start distribution as a Model, if they agree with ``step()``/``reset()``."""
        if self._checked is None:
            self._checked = self._check_model()
        return self._model if self._checked == "" else None

    def notes(self) -> list[str]:
        self.model()
        self._values(1.0)
        return [n for n in (self._checked, self._time_note) if n]

    def _check_model(self) -> str:
        """'' if P and initial_state_distrib describe the env; else why no exact optimum can be given."""
        P = getattr(self.raw, "P", None)
        dist = getattr(self.raw, "initial_state_distrib", None)
        env_id = self.settings.env_id
        if not P or dist is None:
            return f"'{env_id}' publishes no transition table P and start distribution: no exact optimum is known"
        dist = np.asarray(dist, dtype=float)
        starts = [(float(dist[i]), int(i)) for i in np.flatnonzero(dist > 0)]
        decode = self.decoder

        def observe(key: int) -> tuple:
            return decode(key) if decode is not None else (key,)

        def outcomes(key: int, a: int) -> list:
            # P may list one outcome several times (FrozenLake's slips into a wall): one entry each.
            merged: dict[tuple, float] = {}
            for p, s2, r, d in P[key][a]:
                k = (int(s2), float(r), bool(d))
                merged[k] = merged.get(k, 0.0) + float(p)
            return [(p, s2, r, d) for (s2, r, d), p in merged.items() if p > 0.0]

        plain = Model(starts, outcomes, observe, len(self.actions), step_seconds=self.step_seconds)
        problem = verify_model(self.settings, plain, self.settings.check_steps)
        if problem:
            self.deterministic = False
            return f"'{env_id}': {problem}; no exact optimum is known, and evaluations use rollouts"
        model = timed_model(plain, self.max_steps) if self.timed else plain
        try:
            reachable(model)
        except ModelTooLarge:
            return (
                f"'{env_id}': its model is too large to solve here; no exact optimum is given, evaluations use rollouts"
            )
        self._model = model
        return ""

    def _horizon(self) -> int | None:
        """The env's time limit: optima are within it, as evaluations are (None: no limit)."""
        return self.max_steps if self.max_steps < 10**9 else None

    def _values(self, gamma: float) -> dict | None:
        """The yardstick's values per model key: the optimum where a policy of the state can reach it.

        With steps_left in the state (or no time limit) that is the optimum.
        Without it, the optimum within the limit (finite horizon) may need to
        know the time; a policy of the state alone is then held to the best
        such policy found (:func:`hrlkit.exact.stationary_values`, a lower
        bound). When the two differ, :meth:`notes` says so with both numbers.
        """
        model = self.model()
        if model is None:
            return None
        cache = self._optimal_cache
        if gamma not in cache:
            horizon = None if self.timed else self._horizon()
            best = optimal_values(model, horizon, gamma)
            if horizon is not None:
                stationary = stationary_values(model, horizon, gamma)
                gap = max(abs(best[k] - stationary[k]) for _, k in model.starts)
                if gap > 1e-9:
                    self._time_note = (
                        f"within the {horizon}-step limit the optimum is {self._mean(best):.6g} for a policy that "
                        f"knows the steps left (time_feature: true), at least {self._mean(stationary):.6g} for a "
                        "policy of the state alone (the best of two found; the yardstick here)"
                    )
                    best = stationary
            cache[gamma] = best
        return cache[gamma]

    def _mean(self, V: dict) -> float:
        assert self._model is not None
        total = sum(p for p, _ in self._model.starts)
        return float(sum(p * V[k] for p, k in self._model.starts) / total)

    def start_states(self):
        dist = getattr(self.raw, "initial_state_distrib", None)
        if dist is None:
            return None
        idx = np.flatnonzero(np.asarray(dist) > 0)
        tail = (self.max_steps,) if self.timed else ()
        return [(self.decoder(i) if self.decoder else (int(i),)) + tail for i in idx]

    def optimal_return(self, gamma: float = 1.0):
        """The optimal expected return within the env's time limit, from its start distribution (None: unknown)."""
        V = self._values(gamma)
        return None if V is None else self._mean(V)

    def optimal_return_from(self, state, gamma: float = 1.0):
        V = self._values(gamma)
        if V is None:
            return None
        index = self._index_of(tuple(state))
        key = (index, int(state[-1])) if self.timed else index
        return float(V.get(key, 0.0))

    def close(self):
        self.env.close()


def timed_model(model: Model, limit: int) -> Model:
    """The model with the steps left in every key: (state, steps left), an episode ending at 0 left."""

    def outcomes(key: tuple, a: int) -> list:
        state, left = key
        return [(p, (s2, left - 1), r, d) for p, s2, r, d in model.outcomes(state, a)]

    return Model(
        [(p, (k, limit)) for p, k in model.starts],
        outcomes,
        lambda key: model.observe(key[0]) + (key[1],),
        model.n_actions,
        lambda key: key[1] <= 0,
        model.step_seconds,
    )


def verify_model(settings: GymnasiumSettings, model: Model, steps: int) -> str:
    """'' if ``steps`` random-action steps of a fresh env agree with the model; else what disagrees.

    Every reset must land on a start of positive probability and every step on
    an outcome the model gives for that state and action (the reward and the
    end flag included); where an outcome's frequency is far from its
    probability (beyond five standard errors, after 30 tries) that is named too.
    """
    import gymnasium

    env = gymnasium.make(settings.env_id, **(settings.make_kwargs or {})).unwrapped
    rng = np.random.default_rng(20261216)
    start_p = {k: p for p, k in model.starts}
    counts: dict[tuple[int, int], dict[int, int]] = {}
    done, key = True, 0
    try:
        for _ in range(steps):
            if done:
                obs, _ = env.reset(seed=int(rng.integers(2**31 - 1)))
                key, done = int(obs), False
                if start_p.get(key, 0.0) <= 0.0:
                    return f"reset() gave state {key}, which initial_state_distrib gives no probability"
            a = int(rng.integers(model.n_actions))
            obs, r, term, _, _ = env.step(a)
            outs = model.outcomes(key, a)
            match = [j for j, (p, s2, r2, d) in enumerate(outs) if s2 == int(obs) and d == bool(term) and r2 == r]
            if not match:
                return (
                    f"step() from state {key} with action {a} gave state {int(obs)}, reward {r}, end {bool(term)}, "
                    f"which P does not list (it changes the state outside its published model)"
                )
            tally = counts.setdefault((key, a), {})
            tally[match[0]] = tally.get(match[0], 0) + 1
            key, done = int(obs), bool(term)
    finally:
        env.close()
    for (k, a), tally in counts.items():
        n = sum(tally.values())
        if n < 30:
            continue
        for j, (p, *_rest) in enumerate(model.outcomes(k, a)):
            seen = tally.get(j, 0) / n
            if abs(seen - p) > 5.0 * max(np.sqrt(p * (1.0 - p) / n), 1.0 / n):
                return f"step() from state {k} with action {a} gave outcome {j} {seen:.3f} of {n} times, P says {p:.3f}"
    return ""
