"""The interface every simulator plugin implements.

A simulator is an episodic world. Its state is a tuple of values, one per
declared :class:`Variable`, in declaration order; the hierarchy refers to
variables by name and the executor turns names into tuple indices once, at
build time. Primitive tasks map to declared :class:`Action` s. Continuous
actions (``Drive(steer, throttle)``) carry their arguments as a sequence of
floats.

Subclasses set ``variables`` and ``actions`` in ``__init__`` and implement
``reset`` and ``step``. Optional methods let the toolkit do more: list the
start states for an exact evaluation, compute the optimal return, draw
itself.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np


@dataclass(frozen=True)
class Variable:
    """One state variable: its name, kind (int, bool or float) and range."""

    name: str
    kind: str = "int"
    low: float | None = None
    high: float | None = None
    doc: str = ""

    @property
    def discrete(self) -> bool:
        return self.kind in ("int", "bool")

    def size(self) -> int | None:
        """Number of values of a discrete variable with a known range."""
        if self.kind == "bool":
            return 2
        if self.kind == "int" and self.low is not None and self.high is not None:
            return int(self.high) - int(self.low) + 1
        return None


@dataclass(frozen=True)
class Action:
    """One primitive action; ``args`` names its continuous arguments."""

    name: str
    args: tuple[str, ...] = ()
    doc: str = ""


class Simulator:
    """Base class of simulators. See the module docstring for the contract."""

    variables: Sequence[Variable] = ()
    actions: Sequence[Action] = ()
    #: Primitive steps after which an episode is cut (truncated).
    max_steps: int = 1000
    #: True if the simulator never ends an episode by itself (only the step limit cuts it): evaluations
    #: then measure the greedy policy's reward per second over long rollouts instead of a return.
    continuing: bool = False
    #: True if reset(start) and step() involve no randomness: greedy evaluations
    #: may then stop a run that loops and account for its remaining steps exactly.
    deterministic: bool = False

    # -- the contract -----------------------------------------------------------
    def reset(self, rng: np.random.Generator, start: tuple | None = None) -> tuple:
        """Start an episode (from ``start`` if given) and return its state.

        The simulator keeps ``rng`` for any randomness inside the episode, so
        an episode is a deterministic function of the generator's state.
        """
        raise NotImplementedError

    def step(self, action: int, args: Sequence[float] | None = None) -> tuple[tuple, float, bool, float]:
        """Apply primitive ``action``; return (state, reward, terminated, seconds).

        ``seconds`` is the simulated time the step took (for sim_seconds).
        """
        raise NotImplementedError

    # -- optional ---------------------------------------------------------------
    def start_states(self) -> list[tuple] | None:
        """All start states, equally likely, if they can be listed (exact eval)."""
        return None

    def optimal_return(self, gamma: float = 1.0) -> float | None:
        """The optimal expected return over the start distribution, if known."""
        return None

    def optimal_gain(self) -> float | None:
        """A continuing simulator's optimal long-run reward per second, if known."""
        return None

    def functions(self) -> dict[str, Any]:
        """Functions hierarchy expressions may call, e.g. {"stand_node": f}."""
        return {}

    def describe(self) -> dict[str, Any]:
        """A few facts for `hrlkit show` and summaries."""
        return {"variables": [v.name for v in self.variables], "actions": [a.name for a in self.actions]}

    def close(self) -> None:
        """Release external resources (physics clients, processes)."""

    # -- helpers for subclasses and users ---------------------------------------
    def variable_index(self, name: str) -> int:
        for i, v in enumerate(self.variables):
            if v.name == name:
                return i
        raise KeyError(name)

    def action_index(self, name: str) -> int:
        for i, a in enumerate(self.actions):
            if a.name == name:
                return i
        raise KeyError(name)

    def state_dict(self, state: tuple) -> dict[str, Any]:
        """The state as a {variable name: value} dict (for people, not hot paths)."""
        return {v.name: x for v, x in zip(self.variables, state)}
