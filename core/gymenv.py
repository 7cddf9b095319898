"""Any hrlkit simulator as a ``gymnasium.Env``: ``hrlkit.make_env(FILE_OR_RUN_DIR)``, ``hrlkit/<simulator>-v0``.

The spaces come from the simulator's declarations:

* observation — every variable discrete with a known range (bools too):
  ``MultiDiscrete`` (with its ``start``); else a float64 ``Box`` with each
  variable's bounds (±inf where it declares none);
* action — ``Discrete(n)`` when no action takes arguments, or when every
  argument is a whole number in declared bounds (``Action(integer=True)``):
  then one choice per action and argument value, in order (the hop taxi:
  Hop(1), ..., Hop(N), Pickup, Dropoff, Park; ``env.choices`` lists them).
  Else ``Dict(action=Discrete(n), args=Box(...))`` over the arguments'
  declared bounds (:class:`hrlkit.Action`'s ``bounds``), the arguments an
  action takes read from the front of ``args`` (whole-number ones rounded).
  An action whose arguments declare no bounds has no such space: refused.
  The simulator is told (:meth:`~hrlkit.Simulator.gymnasium_mode`) that any
  action of the space may come, so that one a hierarchy never offers (a Hop
  to a node that is not adjacent) is an invalid move, not an error.

``terminated`` is the simulator's end of episode, ``truncated`` its step
limit (``max_steps``); ``info["sim_seconds"]`` the simulated time of the
step. The registered ids need Gymnasium to import this module first, which
``gymnasium.make("hrlkit.gymenv:hrlkit/taxi-v0", rainy=True)`` does.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError, RunError
from .simulator import Simulator

try:
    import gymnasium
    from gymnasium import spaces
except ImportError:  # pragma: no cover - the gym extra is missing
    gymnasium = None  # type: ignore[assignment]


def _need_gymnasium() -> None:
    if gymnasium is None:
        raise RunError("hrlkit.make_env needs Gymnasium: pip install 'hrlkit[gym]'")


def observation_space(sim: Simulator) -> Any:
    variables = list(sim.variables)
    if variables and all(v.discrete and v.size() for v in variables):
        starts = [0 if v.kind == "bool" else int(v.low or 0) for v in variables]
        return spaces.MultiDiscrete([int(v.size() or 0) for v in variables], start=starts, dtype=np.int64)
    low = [0.0 if v.kind == "bool" else (-math.inf if v.low is None else float(v.low)) for v in variables]
    high = [1.0 if v.kind == "bool" else (math.inf if v.high is None else float(v.high)) for v in variables]
    return spaces.Box(np.array(low), np.array(high), dtype=np.float64)


#: The most (action, argument) choices a Discrete action space lists.
MAX_CHOICES = 100_000


def action_choices(sim: Simulator) -> list[tuple[int, tuple | None]] | None:
    """(action, args) for each choice of a Discrete action space, or None if the arguments need a Box."""
    actions = list(sim.actions)
    if any(a.args and not (a.integer and len(a.bounds) == len(a.args)) for a in actions):
        return None
    out: list[tuple[int, tuple | None]] = []
    for index, a in enumerate(actions):
        grids: list[tuple] = [()]
        for lo, hi in a.bounds if a.args else ():
            grids = [g + (float(v),) for g in grids for v in range(math.ceil(lo), math.floor(hi) + 1)]
            if len(out) + len(grids) > MAX_CHOICES:
                return None
        out.extend((index, g if a.args else None) for g in grids)
    return out


def action_space(sim: Simulator) -> Any:
    actions = list(sim.actions)
    n_args = max((len(a.args) for a in actions), default=0)
    choices = action_choices(sim)
    if choices is not None:
        return spaces.Discrete(len(choices))
    low, high = [-math.inf] * n_args, [math.inf] * n_args
    for a in actions:
        if a.args and len(a.bounds) != len(a.args):
            raise RunError(
                f"simulator '{type(sim).__name__}': action {a.name}({', '.join(a.args)}) declares no bounds for its "
                f"arguments, so no Gymnasium action space holds it (Action(..., bounds=((low, high), ...)))"
            )
        for i, (lo, hi) in enumerate(a.bounds):
            low[i], high[i] = (
                max(low[i], lo) if low[i] > -math.inf else lo,
                min(high[i], hi) if high[i] < math.inf else hi,
            )
    return spaces.Dict(
        {"action": spaces.Discrete(len(actions)), "args": spaces.Box(np.array(low), np.array(high), dtype=np.float64)}
    )


class SimulatorEnv(gymnasium.Env if gymnasium is not None else object):  # type: ignore[misc]
    """A simulator behind Gymnasium's interface; one episode at a time."""

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(self, simulator: Simulator):
        _need_gymnasium()
        self.sim = simulator
        self.sim.prepare()
        self.sim.gymnasium_mode()
        self.observation_space = observation_space(simulator)
        self.action_space = action_space(simulator)
        #: (action index, args) of each Discrete action (args None for an action without arguments).
        self.choices = action_choices(simulator)
        self._discrete = isinstance(self.observation_space, spaces.MultiDiscrete)
        self._steps = 0

    def _obs(self, state: tuple) -> np.ndarray:
        return np.array([float(v) for v in state], dtype=np.int64 if self._discrete else np.float64)

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        start = (options or {}).get("start")
        state = self.sim.reset(self.np_random, tuple(start) if start is not None else None)
        self._steps = 0
        return self._obs(state), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        if isinstance(action, Mapping):
            index = int(action["action"])
            a = self.sim.actions[index]
            args = tuple(float(x) for x in np.ravel(action["args"])[: len(a.args)]) if a.args else None
            if args is not None and a.integer:
                args = tuple(float(round(x)) for x in args)
        elif self.choices is not None:
            index, args = self.choices[int(action)]
        else:
            index, args = int(action), None
        state, reward, done, seconds = self.sim.step(index, args)
        self._steps += 1
        truncated = not done and self._steps >= self.sim.max_steps
        return self._obs(state), float(reward), bool(done), bool(truncated), {"sim_seconds": float(seconds)}

    def close(self) -> None:
        self.sim.close()


def make_env(source: str | Path | Mapping, **overrides: Any) -> SimulatorEnv:
    """The simulator of a hierarchy file (or shipped name, or dict), or of a run folder, as a ``gymnasium.Env``.

    Overrides are ``--set`` values with ``__`` for the dot (``simulator__params__rainy=True``).
    """
    _need_gymnasium()
    from .api import build, override_texts

    h, _ = build(source, override_texts(overrides), learners=False)
    return SimulatorEnv(h.simulator)


def _from_component(name: str, **params: Any) -> SimulatorEnv:
    """The entry point of ``hrlkit/<name>-v0``: the registered simulator with these parameters."""
    from .components import resolve_params
    from .errors import Diagnostic
    from .registry import get_registry

    comp = get_registry().find("simulator", name)
    if comp is None:
        raise RunError(f"no simulator '{name}'")
    diagnostics: list[Diagnostic] = []
    resolved = resolve_params(comp, params, diagnostics)
    if diagnostics:
        raise ConfigError(diagnostics)
    return SimulatorEnv(comp.factory(**resolved))


def register_envs() -> list[str]:
    """Register ``hrlkit/<simulator>-v0`` for every simulator whose spaces exist; returns the ids."""
    _need_gymnasium()
    from .registry import get_registry

    ids = []
    for comp in get_registry().components("simulator"):
        env_id = f"hrlkit/{comp.name}-v0"
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point=_from_component, kwargs={"name": comp.name})  # type: ignore[arg-type]
        ids.append(env_id)
    return ids


if gymnasium is not None:
    register_envs()
