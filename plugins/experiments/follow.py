"""Experiment ``follow``: learning to drive on two cars (thesis §4.1, Fig. 4.1 / 4.2).

For each car (race, buggy) and seed, three searches over the 15 Follow weights
with the same evaluation budget (85 policy evaluations, the thesis's 45 + ~40):

- ``gp``: active policy search (``hrlkit.bayesopt.ActivePolicySearch``, the
  defaults of ``BOSettings``);
- ``random``: weights drawn uniformly from (-1, 1)^15;
- ``cma``: CMA-ES (the ``cma`` package, sigma0 = 0.5, a random start, bounded to
  the box); skipped with a note when ``cma`` is not installed.

One policy evaluation is the parking-lot round trip from 10 evenly spaced
headings (``hrlkit.plugins.car.evaluate``). On the numpy model a
batch of points (the Latin hypercube, a CMA-ES generation, random search) is
evaluated in one vectorised run, which gives the same values as one at a time.

Outputs in ``out_dir``: ``curves.csv`` (one row per evaluation: method, car,
seed, evaluation, value, best_so_far, simulated control steps so far, whether
the best-so-far policy meets the goal), ``summary.json`` (success rates at 60
and 85 evaluations, first evaluation meeting the goal, best values, wall time of
a whole search), ``best_vs_evals.png`` (Fig. 4.1), ``best_vs_steps.png``
(Fig. 4.2), ``trajectories.png`` (top view of the learned policies of seed 0
and of a failing random policy), ``weights/<method>_<car>_seed<k>.json``.

"Meets the goal" (issue 5): all 10 round trips completed, mean |Y_err| < 0.5 m
and mean speed within 10 % of 60 km/h on the straights
(``EvalResult.meets_goal``); a search succeeds at n evaluations when the
best-valued policy among its first n meets it.
"""

from __future__ import annotations

import csv
import dataclasses
import importlib.util
import json
import pathlib
import time

import numpy as np

import hrlkit
from hrlkit.bayesopt import ActivePolicySearch, BOSettings
from hrlkit.parallel import run_parallel, single_threaded_blas

CARS = ("race", "buggy")
BUDGET = 85
GOAL_AT = 60
METHODS = ("gp", "random", "cma")


@dataclasses.dataclass
class Trace:
    """What one search did, one entry per policy evaluation."""

    values: list = dataclasses.field(default_factory=list)
    goal: list = dataclasses.field(default_factory=list)  # did this evaluation meet the goal
    completed: list = dataclasses.field(default_factory=list)  # round trips completed (of 10)
    steps: list = dataclasses.field(default_factory=list)  # control steps this evaluation simulated
    weights: list = dataclasses.field(default_factory=list)

    def add(self, w, result) -> None:
        self.weights.append([float(x) for x in w])
        self.values.append(float(result.value))
        self.goal.append(bool(result.meets_goal()))
        self.completed.append(int(result.completed_round_trips))
        self.steps.append(int(result.sim_steps))

    def best_index(self, n: int | None = None) -> int:
        v = self.values[:n] if n else self.values
        return int(np.argmax(v))

    def success_at(self, n: int) -> bool:
        """The best-valued policy among the first n evaluations meets the goal."""
        return len(self.values) >= 1 and self.goal[self.best_index(n)]

    def first_goal(self) -> int | None:
        return next((i + 1 for i, g in enumerate(self.goal) if g), None)


class Evaluator:
    """Evaluates weight vectors on one car and simulator, one at a time or in batches."""

    def __init__(self, car: str, sim: str, workers: int = 1, sim_options: dict | None = None):
        from hrlkit.plugins import car as parking_lot

        self.lot, self.car, self.sim = parking_lot, car, sim
        self.sim_options = sim_options or {}
        self.workers = workers
        self.pool = parking_lot.make_pool(workers) if (sim == "pybullet" and workers > 1) else None

    def __call__(self, W) -> list:
        W = np.atleast_2d(np.asarray(W, dtype=float))
        if self.sim == "numpy":
            if len(W) == 1:
                return [self.lot.evaluate(W[0], self.car, record=False, sim_options=self.sim_options)]
            return self.lot.evaluate_many(W, self.car, sim_options=self.sim_options)
        return [
            self.lot.evaluate(
                w,
                self.car,
                sim=self.sim,
                workers=self.workers,
                pool=self.pool,
                record=False,
                sim_options=self.sim_options,
            )
            for w in W
        ]

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown()


def gp_settings(settings: dict | None, budget: int) -> BOSettings:
    """The active_policy_search learner's defaults (what `hrlkit run` uses), then ``settings``."""
    from hrlkit.plugins.learners import POLICY_SEARCH_TRANSFORM, default_n_init

    base = {"n_init": min(default_n_init(15), budget), "transform": POLICY_SEARCH_TRANSFORM}
    return BOSettings(**{**base, **(settings or {}), "max_evals": budget})


def search_gp(
    evaluate: Evaluator, seed: int, budget: int = BUDGET, settings: dict | None = None, warm_start=None
) -> Trace:
    """GP search; ``warm_start`` weight vectors (e.g. trained on the other simulator) are evaluated first."""
    s = gp_settings(settings, budget)
    opt = ActivePolicySearch(dim=15, settings=s, seed=seed)
    trace = Trace()
    if warm_start is not None and len(warm_start):
        W = np.atleast_2d(np.asarray(warm_start, dtype=float))
        for w, res in zip(W, evaluate(W)):
            opt.tell(w, res.value)  # extra data: the GP sees it, the design still follows
            trace.add(w, res)
    while not opt.done():
        W = opt.ask_batch()
        for w, res in zip(W, evaluate(W)):
            opt.tell(w, res.value)
            trace.add(w, res)
    return trace


def search_random(evaluate: Evaluator, seed: int, budget: int = BUDGET) -> Trace:
    W = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(budget, 15))
    trace = Trace()
    for w, res in zip(W, evaluate(W)):
        trace.add(w, res)
    return trace


def search_cma(evaluate: Evaluator, seed: int, budget: int = BUDGET) -> Trace:
    import cma

    x0 = np.random.default_rng(seed).uniform(-1.0, 1.0, 15)
    es = cma.CMAEvolutionStrategy(x0, 0.5, {"bounds": [-1.0, 1.0], "seed": seed + 1, "verbose": -9})
    trace = Trace()
    while len(trace.values) < budget:
        X = np.clip(np.array(es.ask()), -1.0, 1.0)
        take = X[: budget - len(trace.values)]
        results = evaluate(take)
        for w, res in zip(take, results):
            trace.add(w, res)
        if len(take) == len(X):
            es.tell(list(X), [-r.value for r in results])  # cma minimises
    return trace


def run_search(
    method: str,
    car: str,
    sim: str,
    seed: int,
    budget: int = BUDGET,
    settings: dict | None = None,
    workers: int = 1,
    sim_options: dict | None = None,
    warm_start=None,
) -> dict:
    """One search (module level: it runs in a worker process); returns its trace as plain data."""
    evaluate = Evaluator(car, sim, workers, sim_options)
    t0 = time.perf_counter()
    try:
        if method.startswith("gp"):
            trace = search_gp(evaluate, seed, budget, settings, warm_start)
        elif method == "random":
            trace = search_random(evaluate, seed, budget)
        elif method == "cma":
            trace = search_cma(evaluate, seed, budget)
        else:
            raise ValueError(f"unknown method {method!r}")
    finally:
        evaluate.close()
    return {
        "method": method,
        "car": car,
        "sim": sim,
        "seed": seed,
        "wall_s": time.perf_counter() - t0,
        **dataclasses.asdict(trace),
    }


def _trace(run: dict) -> Trace:
    return Trace(**{f.name: run[f.name] for f in dataclasses.fields(Trace)})


# -- the whole experiment --------------------------------------------------------------------

QUICK = {
    "seeds": 1,
    "budget": 6,
    "settings": {"n_init": 4, "direct_maxfun": 100, "polish": 1},
    "sim_options": {"substep": 0.05},
}


def _first_at_or_before(cum_steps: np.ndarray, best: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Best-so-far as a function of simulated steps, read on a grid (nan before the first evaluation)."""
    idx = np.searchsorted(cum_steps, grid, side="right") - 1
    return np.where(idx >= 0, best[np.clip(idx, 0, None)], np.nan)


def summarise(runs: list[dict], goal_at: int = GOAL_AT) -> dict:
    """Per method and car: success rates, first goal, best values, wall time of one search."""
    out: dict = {}
    for r in runs:
        out.setdefault(r["method"], {}).setdefault(r["car"], []).append(r)
    table = {}
    for method, per_car in out.items():
        for car, rs in per_car.items():
            traces = [_trace(r) for r in rs]
            n = min(len(t.values) for t in traces)
            firsts = [t.first_goal() for t in traces]
            entry = {
                "seeds": len(rs),
                "evaluations": n,
                f"success_at_{goal_at}": sum(t.success_at(goal_at) for t in traces),
                f"success_at_{n}": sum(t.success_at(n) for t in traces),
                "first_goal_median": (float(np.median([f for f in firsts if f])) if any(firsts) else None),
                "never_met_goal": sum(f is None for f in firsts),
                f"best_at_{goal_at}_median": float(np.median([max(t.values[:goal_at]) for t in traces])),
                f"best_at_{n}_median": float(np.median([max(t.values[:n]) for t in traces])),
                "sim_steps_per_search_median": float(np.median([sum(t.steps[:n]) for t in traces])),
                "wall_s_per_search_median": float(np.median([r["wall_s"] for r in rs])),
                "wall_s_per_search_max": float(np.max([r["wall_s"] for r in rs])),
            }
            out[method][car] = entry
            table[f"{method} / {car}"] = (
                f"goal at {goal_at} evals: {entry[f'success_at_{goal_at}']}/{len(rs)}; "
                f"at {n}: {entry[f'success_at_{n}']}/{len(rs)}; best@{n} median "
                f"{entry[f'best_at_{n}_median']:.1f}; search {entry['wall_s_per_search_median']:.0f} s"
            )
    return {"methods": out, "table": table}


def _write_curves(path: pathlib.Path, runs: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "method",
                "car",
                "sim",
                "seed",
                "evaluation",
                "value",
                "best_so_far",
                "sim_steps_so_far",
                "best_meets_goal",
                "completed_round_trips",
            ]
        )
        for r in runs:
            t = _trace(r)
            best, steps = np.maximum.accumulate(t.values), np.cumsum(t.steps)
            for i in range(len(t.values)):
                w.writerow(
                    [
                        r["method"],
                        r["car"],
                        r["sim"],
                        r["seed"],
                        i + 1,
                        repr(t.values[i]),
                        repr(float(best[i])),
                        int(steps[i]),
                        t.goal[t.best_index(i + 1)],
                        t.completed[i],
                    ]
                )


def _plots(out_dir: pathlib.Path, runs: list[dict], cars, methods, sim: str) -> list[pathlib.Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for kind in ("evals", "steps"):
        fig, axes = plt.subplots(1, len(cars), figsize=(5.2 * len(cars), 3.8), squeeze=False)
        for ax, car in zip(axes[0], cars):
            for method in methods:
                rs = [r for r in runs if r["car"] == car and r["method"] == method]
                if not rs:
                    continue
                traces = [_trace(r) for r in rs]
                n = min(len(t.values) for t in traces)
                best = np.array([np.maximum.accumulate(t.values[:n]) for t in traces])
                if kind == "evals":
                    x = np.arange(1, n + 1)
                    ys = best
                else:
                    cum = [np.cumsum(t.steps[:n]) for t in traces]
                    x = np.linspace(min(c[0] for c in cum), max(c[-1] for c in cum), 200)
                    ys = np.array([_first_at_or_before(c, b, x) for c, b in zip(cum, best)])
                with np.errstate(all="ignore"), warnings_ignored():
                    q1, med, q3 = np.nanpercentile(ys, [25, 50, 75], axis=0)
                    mean = np.nanmean(ys, axis=0)
                (line,) = ax.plot(x, mean, lw=1.6, label=f"{method} (mean of {len(rs)})")
                ax.plot(x, med, lw=0.8, ls="--", color=line.get_color())
                ax.fill_between(x, q1, q3, alpha=0.15, color=line.get_color())
            if kind == "evals":
                ax.axvline(GOAL_AT, color="grey", lw=0.6, ls=":")
                ax.set_xlabel("policy evaluations (10 episodes each)")
            else:
                ax.set_xlabel("simulated control steps (0.25 s each)")
            ax.set_title(f"{car} ({sim})")
            ax.set_ylim(bottom=max(ax.get_ylim()[0], -1500))
        axes[0][0].set_ylabel("best value so far (eq. 4.1, mean of 10 episodes)")
        axes[0][-1].legend(fontsize=8, loc="lower right")
        fig.tight_layout()
        path = out_dir / f"best_vs_{kind}.png"
        fig.savefig(path, dpi=120)
        plt.close(fig)
        paths.append(path)
    return paths


class warnings_ignored:
    """nan-percentile of a column with no data yet warns; the plot just leaves that part out."""

    def __enter__(self):
        import warnings

        self._ctx = warnings.catch_warnings()
        self._ctx.__enter__()
        warnings.simplefilter("ignore")

    def __exit__(self, *exc):
        return self._ctx.__exit__(*exc)


def plot_trajectories(path: pathlib.Path, policies: dict, sim: str = "numpy") -> pathlib.Path:
    """Top view of the 10 episodes of each policy: {title: (weights, car)}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from hrlkit.plugins.car import LEG_LENGTH, TRAJECTORY_COLUMNS, evaluate

    col = {name: i for i, name in enumerate(TRAJECTORY_COLUMNS)}
    fig, axes = plt.subplots(len(policies), 1, figsize=(9, 2.6 * len(policies)), squeeze=False)
    for ax, (title, (w, car)) in zip(axes[:, 0], policies.items()):
        res = evaluate(w, car, sim=sim, record=True)
        for tr in res.trajectories:
            ax.plot(tr[:, col["x"]], tr[:, col["y"]], lw=0.9)
        ax.plot([0, LEG_LENGTH], [0, 0], "k--", lw=0.6)
        ax.plot([0, LEG_LENGTH], [0, 0], "ko", ms=4)
        verdict = "meets the goal" if res.meets_goal() else "fails the goal"
        ax.set_title(
            f"{title}: value {res.value:.1f}, {res.completed_round_trips}/10 round trips, {verdict}", fontsize=9
        )
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_ylabel("y (m)")
    axes[-1, 0].set_xlabel("x (m): start S at 0, waypoint W at 200")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


@dataclasses.dataclass(frozen=True)
class FollowExperimentSettings:
    seeds: int = hrlkit.setting(15, "seeds per method and car", low=1)
    quick: bool = hrlkit.setting(False, "1 seed, 6 evaluations, 50 ms substeps (a smoke test)")
    sim: str = hrlkit.setting("numpy", "vehicle model", choices=("numpy", "pybullet"))


def run(
    out_dir,
    jobs: int | None = None,
    cars=CARS,
    methods=METHODS,
    budget: int = BUDGET,
    settings: dict | None = None,
    workers: int | None = None,
    **declared,
) -> dict:
    """Every method on every car for seeds 0..seeds-1; curves, summary, plots and weights in out_dir."""
    s_ = FollowExperimentSettings(**declared)
    seeds, quick, sim = s_.seeds, s_.quick, s_.sim
    out_dir = pathlib.Path(out_dir)
    (out_dir / "weights").mkdir(parents=True, exist_ok=True)
    settings = dict(settings or {})
    if quick:
        seeds, budget = min(seeds, QUICK["seeds"]), QUICK["budget"]
        settings = {**QUICK["settings"], **settings}
    notes = []
    methods = list(methods)
    if "cma" in methods and importlib.util.find_spec("cma") is None:
        methods.remove("cma")
        notes.append("cma skipped: the 'cma' package is not installed (pip install hrlkit[bench])")
    if sim == "pybullet":
        # Episodes of one evaluation run in parallel processes; seeds one after another.
        workers, jobs = workers or 2, 1
    sim_options = QUICK["sim_options"] if quick else None
    plan = [
        dict(
            method=m,
            car=c,
            sim=sim,
            seed=s,
            budget=budget,
            settings=settings if m == "gp" else None,
            workers=workers or 1,
            sim_options=sim_options,
        )
        for m in methods
        for c in cars
        for s in range(seeds)
    ]
    plan.sort(key=lambda kw: kw["method"] != "gp")  # the long searches first keeps workers busy
    t0 = time.perf_counter()
    runs = single_threaded_blas(lambda: run_parallel(run_search, plan, jobs))
    summary = summarise(runs, min(GOAL_AT, budget))
    summary.update(
        sim=sim,
        seeds=seeds,
        budget=budget,
        quick=quick,
        notes=notes,
        wall_s_total=time.perf_counter() - t0,
        settings=dataclasses.asdict(gp_settings(settings, budget)),
        date=time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
    )
    _write_curves(out_dir / "curves.csv", runs)
    summary["plots"] = [str(p) for p in _plots(out_dir, runs, cars, methods, sim)]
    from hrlkit.plugins.car import save_weights

    policies = {}
    for car in cars:
        gp = [r for r in runs if r["method"] == "gp" and r["car"] == car]
        if gp:
            best_run = max(gp, key=lambda r: max(r["values"]))
            t = _trace(best_run)
            w = t.weights[t.best_index()]
            save_weights(
                out_dir / "weights" / f"gp_{car}_{sim}_best.json",
                w,
                car=car,
                value=max(t.values),
                sim=sim,
                info={"seed": best_run["seed"], "evaluations": len(t.values)},
            )
            t0_ = _trace(gp[0])
            policies[f"{car}: GP search, seed {gp[0]['seed']}"] = (t0_.weights[t0_.best_index()], car)
    rand = [r for r in runs if r["method"] == "random"]
    if rand:
        t = _trace(rand[0])
        failing = next((i for i, g in enumerate(t.goal) if not g and t.completed[i] < 10), int(np.argmin(t.values)))
        policies[f"{rand[0]['car']}: a failing random policy"] = (t.weights[failing], rand[0]["car"])
    if policies and sim == "numpy":
        summary["plots"].append(str(plot_trajectories(out_dir / "trajectories.png", policies, sim)))
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    return summary
