"""Cost of the numerical-fault checks and of the rollback snapshots, measured in one process.

    python benchmarks/bench_faults.py [--steps 20000] [--reps 9]

Interleaves, on the 5x5 Taxi (flat Q and MAXQ-Q), runs of

* the executor with the per-step check of reward, duration and float state
  (hrlkit.executor.Executor) against the same executor without it;
* the trainer with its rollback snapshots (hrlkit.rollback.Rollback) against
  the trainer with them switched off;

each from the same seed, and reports the best time per step of each (the
minimum over ``--reps`` runs is the least disturbed by a busy machine).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from hrlkit.executor import Executor
from hrlkit.loader import load_hierarchy
from hrlkit.training import Trainer

HIER = Path(__file__).resolve().parents[1] / "hierarchies"


class UncheckedExecutor(Executor):
    """The executor with the numerical check removed: hrlkit.executor.Executor._primitive minus two lines."""

    def _primitive(self, node, p, args):
        s = self.state
        if node.args is not None:
            args = node.args(s, p)
        s2, r, done, seconds = self.sim.step(node.action, args)
        s2 = self.h.augment(s2)
        self.steps += 1
        self.ret += r
        self.seconds += seconds
        self.state = s2
        self._rewards.append(r)
        self._secs.append(seconds)
        if self._seen is not None and not done:
            self._check_cycle(node, p, s2)
        if self.route is not None:
            self.route.append(s2)
        if self.learn and node.learner is not None:
            node.learner.observe_reward(s, p, r)
        flags = [n.terminated(s2, q) for n, q in self.stack]
        self._flags = flags
        if done:
            self.ended = True
            self.stop_level = 0
        else:
            for level, flag in enumerate(flags):
                if flag:
                    self.stop_level = level
                    break
            else:
                if self.steps >= self.limit:
                    self.truncated = True
                    self.stop_level = 0
        return [s]


def executor_seconds_per_step(cls, file: str, steps: int) -> float:
    h = load_hierarchy(HIER / file)
    ex, rng = cls(h), np.random.default_rng(0)
    done = 0
    t0 = time.perf_counter()
    while done < steps:
        done += ex.run_episode(rng).steps
    return (time.perf_counter() - t0) / done


def trainer_seconds_per_step(rollback: bool, file: str, steps: int) -> float:
    h = load_hierarchy(HIER / file, [f"training.steps={steps}", "training.eval_every_steps=0"])
    trainer = Trainer(h)
    trainer.evaluate_now = lambda: 0.0  # time training, not the final evaluation
    if not rollback:
        trainer.rollback.before_episode = lambda: None
        trainer.rollback.after_episode = lambda result, seconds: None
    t0 = time.perf_counter()
    trainer.train()
    return (time.perf_counter() - t0) / trainer.progress.steps


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--reps", type=int, default=9)
    args = ap.parse_args()
    out = {
        "machine": f"{platform.machine()} {platform.python_implementation()} {platform.python_version()}",
        "steps": args.steps,
        "reps": args.reps,
    }
    for file in ("taxi5x5_flat.yaml", "taxi5x5.yaml"):
        t = {"unchecked": [], "checked": [], "no_rollback": [], "rollback": []}
        for _ in range(args.reps):
            t["unchecked"].append(executor_seconds_per_step(UncheckedExecutor, file, args.steps))
            t["checked"].append(executor_seconds_per_step(Executor, file, args.steps))
            t["no_rollback"].append(trainer_seconds_per_step(False, file, args.steps))
            t["rollback"].append(trainer_seconds_per_step(True, file, args.steps))
        best = {k: min(v) for k, v in t.items()}
        out[file] = {f"{k}_us_per_step": round(1e6 * v, 2) for k, v in best.items()}
        out[file]["check_overhead_pct"] = round(100 * (best["checked"] / best["unchecked"] - 1), 2)
        out[file]["rollback_overhead_pct"] = round(100 * (best["rollback"] / best["no_rollback"] - 1), 2)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
