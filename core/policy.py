"""The exported policy runtime: what a game loop calls each frame.

A trained run folder holds the hierarchy it was trained on (``run.json``
names the file and its ``--set`` options) and the learned values
(``policy.pkl``). :func:`load_policy` rebuilds the hierarchy, loads the
values, and returns a :class:`HierarchicalPolicy`::

    import hrlkit.policy
    policy = hrlkit.policy.load_policy("runs/vancouver-seed0")
    policy.reset()                       # a new episode
    while True:
        levels = policy.act(state)       # one Decision per level, Root first
        if not levels:                   # the root task is over
            break
        action = levels[-1]              # the primitive: action index and its arguments
        state = game.step(action.action, action.args)

``act`` keeps the call stack between frames exactly as the executor does,
through the same two functions (:func:`hrlkit.executor.select_child` and
:func:`hrlkit.executor.terminations`): after each primitive step the
highest task whose termination holds returns with everything below it; the
tasks above it continue, and each task that needs a new child gets it the
way training's greedy evaluation does. Nothing learns, explores or records
here: no trainer, checkpoint or run folder writing is involved, only the
learned values and the hierarchy's terminations, bindings and hard-coded
behaviours. For a hierarchy built in
memory, wrap it directly: ``HierarchicalPolicy(hierarchy)``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from .errors import RunError, SimulationError
from .executor import select_child, terminations
from .hierarchy import Hierarchy, Node


class Decision(NamedTuple):
    """One level of the active call stack: the task, its parameters, and for a primitive its action."""

    task: str
    params: tuple
    action: int | None = None  # the simulator action (primitives only)
    args: Any = None  # the action's continuous arguments (primitives only)


class HierarchicalPolicy:
    """Greedy execution of a learned hierarchy, one primitive action per call of :meth:`act`."""

    def __init__(self, hierarchy: Hierarchy, seed: int = 0):
        self.h = hierarchy
        self.rng = np.random.default_rng(seed)  # greedy choices do not draw from it; behaviours may
        self.stack: list[list] = []  # [node, params, args] per level, root first

    def reset(self) -> None:
        """Forget the call stack: the next :meth:`act` starts a new episode at the root."""
        self.stack = []

    def act(self, state: tuple) -> list[Decision]:
        """The decision of every level for the simulator state ``state`` (empty once the root is done)."""
        s = self.h.augment(tuple(state))
        if self.stack:
            self.stack.pop()  # the primitive of the last frame has run
            flags = terminations([(node, p) for node, p, _ in self.stack], s)
            if True in flags:
                del self.stack[flags.index(True) :]  # the highest terminated task and all below it return
        if not self.stack:
            root = self.h.root
            if root.terminated(s, ()):
                return []
            self._enter(root, (), s)
        while self.stack[-1][0].kind != "primitive":
            node, p, _ = self.stack[-1]
            try:
                child, child_p, args, _ = select_child(node, s, p, self.rng, True)
            except SimulationError as exc:
                raise RunError(str(exc)) from None
            self._enter(child, child_p, s, args)
        top = self.stack[-1]
        if top[0].args is not None:
            top[2] = top[0].args(s, top[1])
        return [Decision(n.name, p) for n, p, _ in self.stack[:-1]] + [
            Decision(top[0].name, top[1], top[0].action, top[2])
        ]

    def _enter(self, node: Node, p: tuple, s: tuple, args: Any = None) -> None:
        self.stack.append([node, p, args])
        if node.kind != "primitive" and node.learner is not None:
            node.learner.task_started(s, p, True)


def load_policy(run_dir: str | Path, seed: int = 0) -> HierarchicalPolicy:
    """The learned policy of a run folder written by ``hrlkit run``."""
    from .job import load_policy_into, load_run_hierarchy
    from .runs import RunFolder

    folder = RunFolder(Path(run_dir))
    h = load_run_hierarchy(folder)
    load_policy_into(h, folder.load_policy(), str(folder.root / "policy.pkl"))
    return HierarchicalPolicy(h, seed)
