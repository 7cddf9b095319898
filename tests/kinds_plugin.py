"""A test-only plugin: a car on a line, and two stand-in learners.

It exists to prove that the executor hosts, with no change to core, every
kind of node the thesis's hierarchy needs: a tabular node (MAXQ-Q at Root),
a model-based node that plans when its task ends (Travel), a node whose
learner regresses over continuous features (Hop, a kernel regression
standing in for a GP), a fixed continuous controller that runs for many
primitive steps (Fast/Slow, the built-in ``controller`` behaviour) and a
hard-coded node (Park, the built-in ``constant_action`` behaviour).
"""

from __future__ import annotations

import math

import numpy as np

import hrlkit
from hrlkit.learner import Exploration, Learner

DT = 0.5


class LineCar(hrlkit.Simulator):
    """A car on a 50 m line: five 10 m cells; park in the last cell and finish (+10)."""

    def __init__(self, max_steps: int = 400):
        self.max_steps = max_steps
        self.deterministic = True
        self.variables = (
            hrlkit.Variable("cell", "int", 0, 4),
            hrlkit.Variable("x", "float"),
            hrlkit.Variable("v", "float"),
            hrlkit.Variable("stopped", "bool"),
        )
        self.actions = (hrlkit.Action("Drive", ("throttle",)), hrlkit.Action("Finish"))

    def _state(self):
        return (min(4, int(self.x // 10)), self.x, self.v, abs(self.v) < 0.1)

    def reset(self, rng, start=None):
        self.x, self.v = 5.0, 0.0
        return self._state()

    def step(self, action, args=None):
        if action == 1:
            s = self._state()
            if s[3] and s[0] == 4:
                return s, 10.0, True, DT
            return s, -5.0, False, DT
        throttle = max(-1.0, min(1.0, float(args[0])))
        self.v += (2.0 * throttle - 0.5 * self.v) * DT
        self.x = min(50.0, max(0.0, self.x + self.v * DT))
        if self.x in (0.0, 50.0):
            self.v = 0.0
        return self._state(), -0.1, False, DT

    def start_states(self):
        return [None]


class PlanningLearner(Learner):
    """Stand-in for model-based MAXQ: an empirical model of its children, planned on at task end."""

    PARAMS = (hrlkit.Param("epsilon", "float", 0.2, "exploration"),)

    def __init__(self, node, epsilon=0.2):
        super().__init__(node)
        self.model: dict = {}  # (z, key) -> {z': [count, total reward]}
        self.Q: dict = {}
        self.plans = 0
        self.explore = Exploration("epsilon", epsilon)

    def _q(self, z, key):
        return self.Q.get((z, key), 0.0)

    def choose(self, s, p, actions, rng, greedy):
        z = self.node.abstraction(s, p)
        return self.explore.select([self._q(z, a.key) for a in actions], rng, greedy)

    def value(self, s, p):
        if self.node.terminated(s, p):
            return 0.0
        z = self.node.abstraction(s, p)
        return max((self._q(z, a.key) for a in self.node.child_actions(s, p)), default=0.0)

    def update(self, tr):
        z, z2 = self.node.abstraction(tr.states[0], tr.params), self.node.abstraction(tr.s_next, tr.params)
        out = self.model.setdefault((z, tr.action.key), {})
        entry = out.setdefault((z2, tr.done), [0, 0.0])
        entry[0] += 1
        entry[1] += sum(tr.rewards)

    def task_ended(self, trajectory, rewards, p, done):
        self.plans += 1
        for _ in range(30):  # value iteration on the empirical model
            for (z, key), outs in self.model.items():
                n = sum(c for c, _ in outs.values())
                total = 0.0
                for (z2, terminal), (c, r) in outs.items():
                    future = 0.0 if terminal else max((q for (zz, _), q in self.Q.items() if zz == z2), default=0.0)
                    total += c / n * (r / c + future)
                self.Q[(z, key)] = total

    def stored_values(self):
        return len(self.Q)


class KernelLearner(Learner):
    """Stand-in for a GP learner: kernel regression of each child's return over continuous features."""

    PARAMS = (
        hrlkit.Param("features", "list", doc="state variables used as features"),
        hrlkit.Param("width", "float", 5.0, "kernel width"),
        hrlkit.Param("epsilon", "float", 0.2, "exploration"),
    )

    def __init__(self, node, features, width=5.0, epsilon=0.2):
        super().__init__(node)
        self.features = features
        self.width = width
        self.data: dict = {}  # child slot -> list of (feature vector, return)
        self.explore = Exploration("epsilon", epsilon)
        self._idx = None

    def _x(self, s, p):
        if self._idx is None:
            names = self.node.hierarchy.variable_names
            self._idx = [names.index(f) for f in self.features]
        return np.array([s[i] for i in self._idx] + list(p), dtype=float)

    def predict(self, s, p, slot):
        pts = self.data.get(slot)
        if not pts:
            return 0.0
        x = self._x(s, p)
        w = np.array([math.exp(-np.sum((x - xi) ** 2) / (2 * self.width**2)) for xi, _ in pts]) + 1e-12
        return float(np.dot(w, [y for _, y in pts]) / w.sum())

    def choose(self, s, p, actions, rng, greedy):
        return self.explore.select([self.predict(s, p, a.slot) for a in actions], rng, greedy)

    def value(self, s, p):
        if self.node.terminated(s, p):
            return 0.0
        return max((self.predict(s, p, a.slot) for a in self.node.child_actions(s, p)), default=0.0)

    def update(self, tr):
        self.data.setdefault(tr.action.slot, []).append((self._x(tr.states[0], tr.params), sum(tr.rewards)))

    def stored_values(self):
        return sum(len(v) for v in self.data.values())


@hrlkit.hookimpl
def register_simulators():
    return [
        hrlkit.Component(
            "simulator",
            "linecar",
            LineCar,
            [hrlkit.Param("max_steps", "int", 400, "step limit")],
            doc="a car on a line (tests)",
        )
    ]


@hrlkit.hookimpl
def register_learners():
    return [
        hrlkit.Component(
            "learner", "test_planning", PlanningLearner, PlanningLearner.PARAMS, doc="model-based stand-in (tests)"
        ),
        hrlkit.Component(
            "learner", "test_kernel", KernelLearner, KernelLearner.PARAMS, doc="continuous-feature stand-in (tests)"
        ),
    ]
