"""The step loop's throughput, as ratios against hand-written loops in the same run.

    python benchmarks/bench_executor.py [--steps 50000] [--rounds 5]

Every row is flat Q-learning (α 0.1, γ 0.99, ε 0.1, a dict of (state, action)
values, numpy's generator) for ``steps`` primitive steps, except the last,
which is MAXQ-Q: its time is the algorithm's own work (the recursion over
Root, Get/Put and Navigate at every decision) as much as the executor's, so it
is reported per step and not as an overhead. Two reference rows bound what a
Python step can cost:

- ``table``: Q-learning over our taxi's transition table, precomputed (a dict
  lookup per step: the physical limit of a step in Python);
- ``gymnasium``: the loop a Gymnasium user writes, straight against
  ``gymnasium.make("Taxi-v4")`` (the user's baseline).

The variants run interleaved: each round runs every row once, in an order
rotated by one each round, and the figures are medians over rounds, so a
burst of load on the machine hits every row alike. No evaluation runs in
any timed loop.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium
import numpy as np

from hrlkit.executor import Executor
from hrlkit.loader import load_hierarchy
from hrlkit.plugins.taxi.taxi import Taxi

HIER = Path(__file__).resolve().parents[1] / "hierarchies"
ALPHA, GAMMA, EPS, N_ACTIONS = 0.1, 0.99, 0.1, 6


def _q_loop(reset: Callable, step: Callable, steps: int, rng: np.random.Generator, cap: int = 200) -> float:
    """Flat Q-learning against reset()/step(a) -> (s2, r, done); seconds for ``steps`` steps."""
    Q: dict = {}
    done_steps = 0
    t0 = time.perf_counter()
    while done_steps < steps:
        s = reset()
        for _ in range(cap):
            qs = [Q.get((s, a), 0.0) for a in range(N_ACTIONS)]
            if rng.random() < EPS:
                a = int(rng.integers(N_ACTIONS))
            else:
                best = max(qs)
                ties = [i for i, q in enumerate(qs) if q == best]
                a = ties[int(rng.integers(len(ties)))] if len(ties) > 1 else ties[0]
            s2, r, done = step(a)
            target = r if done else r + GAMMA * max(Q.get((s2, b), 0.0) for b in range(N_ACTIONS))
            Q[(s, a)] = (1 - ALPHA) * Q.get((s, a), 0.0) + ALPHA * target
            s = s2
            done_steps += 1
            if done:
                break
    return time.perf_counter() - t0


def table_loop(steps: int) -> float:
    """Q-learning over the taxi's transition table: one dict lookup per step."""
    sim, rng = Taxi(), np.random.default_rng(0)
    model = sim.model()
    assert model is not None
    table = {}
    for key in _reachable(model):
        for a in range(N_ACTIONS):
            ((_, nxt, r, done),) = model.outcomes(key, a)  # deterministic: one outcome
            table[(key, a)] = (nxt, r, done or model.terminal(nxt))
    starts = [key for _, key in model.starts]
    at = [starts[0]]

    def reset():
        at[0] = starts[int(rng.integers(len(starts)))]
        return at[0]

    def step(a):
        s2, r, done = table[(at[0], a)]
        at[0] = s2
        return s2, r, done

    return _q_loop(reset, step, steps, rng)


def _reachable(model) -> list:
    seen, todo = set(), [key for _, key in model.starts]
    while todo:
        key = todo.pop()
        if key in seen or model.terminal(key):
            continue
        seen.add(key)
        for a in range(N_ACTIONS):
            todo.extend(nxt for _, nxt, _, _ in model.outcomes(key, a))
    return list(seen)


def bare_loop(steps: int) -> float:
    """Q-learning written straight against our Taxi simulator object."""
    sim, rng = Taxi(), np.random.default_rng(0)

    def step(a):
        s2, r, done, _ = sim.step(a)
        return s2, r, done

    return _q_loop(lambda: sim.reset(rng), step, steps, rng)


def gymnasium_loop(steps: int) -> float:
    """The plain Gymnasium loop on Taxi-v4."""
    env, rng = gymnasium.make("Taxi-v4"), np.random.default_rng(0)
    seeds = iter(range(10**9))

    def reset():
        return env.reset(seed=next(seeds))[0]

    def step(a):
        obs, r, terminated, truncated, _ = env.step(a)
        return obs, r, terminated or truncated

    return _q_loop(reset, step, steps, rng)


def executor_loop(file: str, steps: int) -> float:
    h = load_hierarchy(HIER / file)
    ex, rng = Executor(h), np.random.default_rng(0)
    done_steps = 0
    t0 = time.perf_counter()
    while done_steps < steps:
        done_steps += ex.run_episode(rng).steps
    return (time.perf_counter() - t0) * steps / done_steps


ROWS: dict[str, Callable[[int], float]] = {
    "table: Q over the taxi's transition table": table_loop,
    "bare: Q against our Taxi object": bare_loop,
    "hrlkit flat Q, our taxi (taxi5x5_flat.yaml)": lambda n: executor_loop("taxi5x5_flat.yaml", n),
    "gymnasium: the plain loop on Taxi-v4": gymnasium_loop,
    "hrlkit flat Q, Taxi-v4 (taxi_gym_flat.yaml)": lambda n: executor_loop("taxi_gym_flat.yaml", n),
    "hrlkit MAXQ-Q, our taxi (taxi5x5.yaml)": lambda n: executor_loop("taxi5x5.yaml", n),
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=50_000)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    names = list(ROWS)
    times: dict[str, list[float]] = {n: [] for n in names}
    for k in range(args.rounds):
        for name in names[k % len(names) :] + names[: k % len(names)]:
            times[name].append(ROWS[name](args.steps))
    us = {n: float(np.median(t)) / args.steps * 1e6 for n, t in times.items()}
    table, bare, gym = us[names[0]], us[names[1]], us[names[3]]
    out = {
        "machine": f"{platform.machine()} {platform.python_implementation()} {platform.python_version()}",
        "steps": args.steps,
        "rounds": args.rounds,
        "us_per_step_median": {n: round(v, 2) for n, v in us.items()},
        "us_per_step_range": {
            n: [round(min(t) / args.steps * 1e6, 2), round(max(t) / args.steps * 1e6, 2)] for n, t in times.items()
        },
        "ratios": {
            "hrlkit flat Q / bare loop (our taxi)": round(us[names[2]] / bare, 2),
            "hrlkit flat Q / plain Gymnasium loop (Taxi-v4)": round(us[names[4]] / gym, 2),
            "plain Gymnasium loop / table loop": round(gym / table, 2),
            "bare loop / table loop": round(bare / table, 2),
        },
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
