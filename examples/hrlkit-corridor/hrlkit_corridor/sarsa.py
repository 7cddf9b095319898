"""Tabular SARSA(0) for one composite task, with an ε that decays every episode."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import hrlkit
from hrlkit.learner import Learner, argmax, argmax_random_tie, discounted_suffix_returns


@dataclass(frozen=True)
class SarsaSettings:
    alpha: float = hrlkit.setting(0.2, "learning rate α", low=0.0, high=1.0)
    gamma: float = hrlkit.setting(1.0, "discount γ per primitive step", low=0.0, high=1.0)
    epsilon: float = hrlkit.setting(0.3, "starting ε of ε-greedy", low=0.0, high=1.0)
    decay: float = hrlkit.setting(0.99, "ε is multiplied by this after every episode", low=0.0, high=1.0)
    min_epsilon: float = hrlkit.setting(0.02, "ε never falls below this", low=0.0, high=1.0)


class Sarsa(Learner):
    """Q(s, a) ← Q(s, a) + α [R + γ^N Q(s', a') − Q(s, a)], a' the child chosen next at s'.

    The target needs the next choice, so each update waits for it: ``update``
    stores the child's transition, and the next ``choose`` (or the task's end)
    completes it. All-states updating applies the target to every state the
    child visited, each with its own exponent.
    """

    def __init__(self, node, **settings: Any) -> None:
        super().__init__(node, **settings)
        s = SarsaSettings(**settings)
        self.alpha, self.gamma, self.decay, self.min_epsilon = s.alpha, s.gamma, s.decay, s.min_epsilon
        self.epsilon = s.epsilon
        self.Q: dict = {}
        self.Z = node.abstraction
        self.waiting = None  # (transition, discounted returns) awaiting the next choice

    def _q(self, z, key):
        return self.Q.get((z, key), 0.0)

    def choose(self, s, p, actions, rng, greedy):
        z = self.Z(s, p)
        values = [self._q(z, a.key) for a in actions]
        if greedy:
            return argmax(values)
        i = int(rng.integers(len(actions))) if rng.random() < self.epsilon else argmax_random_tie(values, rng)
        self._complete(values[i])
        return i

    def value(self, s, p):
        if self.node.terminated(s, p):
            return 0.0
        z = self.Z(s, p)
        return max((self._q(z, a.key) for a in self.node.child_actions(s, p)), default=0.0)

    def update(self, tr):
        self._complete(0.0)
        self.waiting = (tr, discounted_suffix_returns(tr.rewards, self.gamma))
        if tr.done:
            self._complete(0.0)

    def _complete(self, next_q):
        if self.waiting is None:
            return
        tr, returns = self.waiting
        self.waiting = None
        for j, s in enumerate(tr.states):
            k = (self.Z(s, tr.params), tr.action.key)
            target = returns[j] + self.gamma ** (tr.N - j) * next_q
            self.Q[k] = self.Q.get(k, 0.0) + self.alpha * (target - self.Q.get(k, 0.0))

    def task_ended(self, trajectory, rewards, p, done):
        self._complete(0.0)

    def episode_ended(self):
        self.epsilon = max(self.min_epsilon, self.epsilon * self.decay)

    def state_dict(self):
        return {"Q": dict(self.Q), "epsilon": self.epsilon}

    def load_state_dict(self, state):
        self.Q, self.epsilon = dict(state["Q"]), state["epsilon"]

    def stored_values(self):
        return len(self.Q)
