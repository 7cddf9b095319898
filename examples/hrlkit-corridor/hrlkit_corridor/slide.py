"""The slide: push a puck along a track to stop it on a mark. A continuous-control world for policy search.

It shows the optional capabilities a simulator declares: ``supports_batch`` with
``run_batch`` (many episodes in lockstep, what hrlkit's active policy search uses to
evaluate a whole batch of candidate weights in one numpy run), ``start_states``
(exact evaluation) and ``report`` (what a goal is judged by). The ``push``
behaviour finds its policy through ``ctx.registry``; the ``pd`` policy is a
two-gain controller that takes a batch of weight vectors.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import hrlkit
from hrlkit.behaviour import PolicyBehaviour

DT = 0.25  # seconds per Push
FRICTION = 0.5  # 1/s: the puck slows by this fraction of its speed per second
ACCEL = 2.0  # m/s^2 at full force


@dataclass(frozen=True)
class SlideSettings:
    marks: int = hrlkit.setting(4, "evaluation starts: the mark at 2, 4, ... metres (one episode each)", low=1)
    max_steps: int = hrlkit.setting(80, "Push steps after which an episode is cut", low=1)


class Slide(hrlkit.Simulator):
    """Push a puck from rest at 0 m so that it stops on the mark.

    Description:
        A puck on a straight frictional track; each step a force in [-1, 1]
        accelerates it by 2 m/s^2 at most while friction slows it.

    State:
        ``x`` (m), ``v`` (m/s), ``mark`` (m).

    Actions:
        ``Push(force)``: one 0.25 s step.

    Rewards:
        -|x - mark| x 0.25 per step (metre-seconds away from the mark); +5 when
        the puck stops within 0.1 m of the mark, which ends the episode.

    Termination:
        Stopped on the mark; ``max_steps`` cuts the rest (truncation).
    """

    supports_batch = True

    def __init__(self, **settings: Any) -> None:
        s = self.settings = SlideSettings(**settings)
        self.max_steps = s.max_steps
        self.deterministic = True
        self.variables = (
            hrlkit.Variable("x", "float", doc="m"),
            hrlkit.Variable("v", "float", doc="m/s"),
            hrlkit.Variable("mark", "float", doc="where the puck should stop (m)"),
        )
        self.actions = (hrlkit.Action("Push", ("force",), "a force in [-1, 1] for one step"),)
        self.batches = 0  # run_batch calls, so a test can see the batch path was taken
        self._done: list[bool] = []
        self._reporting = False

    # -- the rules, written once for one puck or many -----------------------------------------
    @staticmethod
    def _advance(x, v, mark, force):
        """One step of every puck: (x', v', reward, stopped on the mark)."""
        force = np.clip(force, -1.0, 1.0)
        v2 = v + (ACCEL * force - FRICTION * v) * DT
        x2 = x + v2 * DT
        on_mark = (abs(x2 - mark) < 0.1) & (abs(v2) < 0.1)
        reward = -abs(x2 - mark) * DT + 5.0 * on_mark
        return x2, v2, reward, on_mark

    # -- one episode ---------------------------------------------------------------------------
    def start_states(self):
        return [(0.0, 0.0, 2.0 * (k + 1)) for k in range(self.settings.marks)]

    def reset(self, rng, start=None):
        self.state = tuple(start) if start is not None else (0.0, 0.0, float(rng.uniform(1.0, 8.0)))
        return self.state

    def step(self, action, args=None):
        x, v, mark = self.state
        x2, v2, reward, done = self._advance(x, v, mark, float(args[0]))
        self.state = (float(x2), float(v2), mark)
        if done and self._reporting:
            self._done.append(True)
        return self.state, float(reward), bool(done), DT

    # -- many episodes at once: the declared batch capability ------------------------------------
    def run_batch(self, starts, act, stop=None):
        self.batches += 1
        x, v, mark = (np.array(c, dtype=float) for c in zip(*starts))
        B = len(starts)
        ret, steps = np.zeros(B), np.zeros(B, dtype=int)
        active, ended = np.ones(B, dtype=bool), np.zeros(B, dtype=bool)
        for _ in range(self.max_steps):
            if stop is not None:
                active &= ~np.asarray(stop((x, v, mark)), dtype=bool)
            if not active.any():
                break
            (force,) = act((x, v, mark))
            x2, v2, reward, done = self._advance(x, v, mark, np.broadcast_to(force, (B,)))
            x, v = np.where(active, x2, x), np.where(active, v2, v)
            ret += np.where(active, reward, 0.0)
            steps += active
            ended |= active & done
            active &= ~done
        if self._reporting:
            self._done.extend(bool(e) for e in ended)
        return [
            {
                "return": float(ret[i]),
                "steps": int(steps[i]),
                "sim_seconds": float(steps[i]) * DT,
                "terminated": bool(ended[i]),
            }
            for i in range(B)
        ]

    # -- the goal ---------------------------------------------------------------------------------
    def begin_report(self):
        self._done, self._reporting = [], True

    def report(self):
        self._reporting = False
        return {"stopped_on_the_mark": sum(self._done), "goal_met": len(self._done) == self.settings.marks}


@dataclass(frozen=True)
class PDSettings:
    weights: Any = hrlkit.setting(
        None, "two weights in [-1, 1] (a list, or none for both 0); a (B, 2) array drives B pucks", type="any"
    )


class PD:
    """force = tanh(a e - b v): a proportional-derivative push, a = 2 (w1 + 1), b = 2 (w2 + 1) in (0, 4)."""

    def __init__(self, **settings: Any) -> None:
        w = PDSettings(**settings).weights
        w = np.zeros(2) if w is None else np.asarray(w, dtype=float)
        self.a, self.b = 2.0 * (w[..., 0] + 1.0), 2.0 * (w[..., 1] + 1.0)

    def __call__(self, x):
        error, v = np.asarray(x, dtype=float)
        return (np.tanh(self.a * error - self.b * v),)


@dataclass(frozen=True)
class PushSettings:
    policy: str = hrlkit.setting("pd", "the registered policy that gives the force")
    weights: list | None = hrlkit.setting(None, "its starting weights")


class Push(PolicyBehaviour):
    """Push(force) with a registered policy of the error (mark - x) and the speed."""

    def __init__(self, node, ctx, **settings: Any) -> None:
        s = PushSettings(**settings)
        self.policy_component = ctx.registry.get("policy", s.policy)  # any registered policy, by name
        self.policy_params = {}
        self.features = [ctx.compile("mark - x"), ctx.compile("v")]
        self.slot = 0
        self.weights = s.weights
        self.policy = self.make_policy(s.weights)
