"""Any Gymnasium environment as an hrlkit simulator.

The adapter makes ``gymnasium.make(env_id, **make_kwargs)`` and exposes:

* variables: one ``obs`` variable for a Discrete observation space, one
  float variable per component of a Box; or, with ``decode`` naming a
  method of the unwrapped env (Taxi's ``decode``), one variable per decoded
  component, named by ``variables``;
* actions: one per value of a Discrete action space, named by
  ``action_names`` (default a0, a1, ...);
* exact evaluation and the optimal return for toy-text style envs that
  publish ``P`` (their transition table) and ``initial_state_distrib``.

Gymnasium is an optional dependency: ``pip install hrlkit[gym]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import hrlkit
from hrlkit import Action, Simulator, Variable
from hrlkit.errors import ConfigError


@dataclass(frozen=True)
class GymnasiumSettings:
    """The options of the adapter: declared once here, read by the constructor, the validator and the docs."""

    env_id: str = hrlkit.setting(doc="the Gymnasium id, e.g. Taxi-v4")
    make_kwargs: dict | None = hrlkit.setting(None, "keyword arguments for gymnasium.make (e.g. is_rainy: true)")
    decode: str | None = hrlkit.setting(None, "a method of the unwrapped env that decodes a Discrete observation")
    variables: list | None = hrlkit.setting(None, "names of the decoded components (with decode)")
    action_names: list | None = hrlkit.setting(None, "names of the Discrete actions, in order")
    max_steps: int | None = hrlkit.setting(None, "step limit (at most the env's own TimeLimit)", low=1)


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
        if decode:
            if not hasattr(self.raw, decode):
                raise ConfigError(f"'{env_id}' has no method '{decode}' to decode observations")
            method = getattr(self.raw, decode)
            sample = tuple(int(v) for v in method(0))
            names = list(variables) if variables else [f"obs_{i}" for i in range(len(sample))]
            if len(names) != len(sample):
                raise ConfigError(f"variables lists {len(names)} names, '{decode}' returns {len(sample)} values")
            self.variables = tuple(Variable(str(n), "int") for n in names)
            self.decoder = lambda obs: tuple(int(v) for v in method(int(obs)))
        elif isinstance(obs_space, spaces.Discrete):
            self.variables = (Variable("obs", "int", 0, obs_space.n - 1),)
        elif isinstance(obs_space, spaces.Box):
            self.variables = tuple(Variable(f"obs_{i}", "float") for i in range(int(np.prod(obs_space.shape))))
        else:
            raise ConfigError(f"'{env_id}' has a {type(obs_space).__name__} observation space; use Discrete or Box")
        limit = getattr(self.env.spec, "max_episode_steps", None) if self.env.spec else None
        self.max_steps = min(x for x in (max_steps, limit, 10**9) if x is not None)
        self._encode: dict[tuple, int] = {}
        P = getattr(self.raw, "P", None)
        # Toy-text envs publish their transition table: deterministic if every entry has one outcome.
        self.deterministic = bool(P) and all(len(outs) == 1 for acts in P.values() for outs in acts.values())

    def _state(self, obs) -> tuple:
        if self.decoder is not None:
            s = self.decoder(obs)
            self._encode[s] = int(obs)
            return s
        if np.ndim(obs) == 0:
            return (int(obs),)
        return tuple(float(v) for v in np.ravel(obs))

    def reset(self, rng, start=None):
        obs, _ = self.env.reset(seed=int(rng.integers(2**31 - 1)))
        if start is not None:
            # Toy-text envs keep their state in `s`; that is what start states set.
            self.raw.s = self._index_of(start)
            obs = self.raw.s
        return self._state(obs)

    def _index_of(self, state: tuple) -> int:
        if self.decoder is None:
            return int(state[0])
        if state not in self._encode:
            for i in range(self.raw.observation_space.n):
                self._encode[self.decoder(i)] = i
        return self._encode[state]

    def step(self, action, args=None):
        obs, reward, terminated, truncated, _ = self.env.step(int(action))
        return self._state(obs), float(reward), bool(terminated), 1.0

    # -- exact evaluation for toy-text envs -------------------------------------------
    def start_states(self):
        dist = getattr(self.raw, "initial_state_distrib", None)
        if dist is None:
            return None
        idx = np.flatnonzero(np.asarray(dist) > 0)
        return [self.decoder(i) if self.decoder else (int(i),) for i in idx]

    def optimal_return(self, gamma: float = 1.0):
        P = getattr(self.raw, "P", None)
        dist = getattr(self.raw, "initial_state_distrib", None)
        if P is None or dist is None:
            return None
        n = len(P)
        V = np.zeros(n)
        for _ in range(10_000):
            delta = 0.0
            for s in range(n):
                best = max(sum(p * (r + (0.0 if done else gamma * V[s2])) for p, s2, r, done in P[s][a]) for a in P[s])
                delta = max(delta, abs(best - V[s]))
                V[s] = best
            if delta < 1e-10:
                break
        dist = np.asarray(dist, dtype=float)
        return float(np.dot(dist, V) / dist.sum())

    def close(self):
        self.env.close()
