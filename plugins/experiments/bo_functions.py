"""Experiment: active policy search on standard test functions, against baselines.

Methods, all minimising on the unit cube mapped to each function's usual domain:

- ``ours``: ``hrlkit.bayesopt.ActivePolicySearch`` with ``OURS`` (85 evaluations): the
  default settings plus ``mean="auto"`` with a quadratic basis (each step the GP uses a
  quadratic GLS trend where it predicts left-out points better than a constant mean),
  the same on every function. ``variants={"ours-default": {}}`` runs the plain defaults.
- ``random``: uniform random search (500 evaluations).
- ``cma``: CMA-ES from the ``cma`` package, default population, sigma0 = 0.25 of the
  box, a random start, box-bounded (500 evaluations).
- ``bayes_opt``: the ``bayesian-optimization`` package with its defaults, the same
  number of random initial points as ours (3 x dim), 85 evaluations. It spends
  about 0.5-3 s of its own time per step, so by default it runs on the first 3
  seeds only (``bayes_opt_seeds``); the summary says how many seeds each used.

Outputs in ``out_dir``: ``curves.csv`` (method, function, seed, evaluation,
best_so_far), ``summary.json`` (per method and function: median / mean / min /
max of the best value at 85 and 500 evaluations where run, and wall time per
run), ``best_vs_evals.png`` (median distance to the known minimum, with the
inter-quartile band). ``cma`` and ``bayes_opt`` are benchmark-only
dependencies (``pip install hrlkit[bench]``): a missing one is skipped with a note.
"""

from __future__ import annotations

import csv
import dataclasses
import importlib.util
import json
import pathlib
import time
import warnings

import numpy as np

import hrlkit
from hrlkit import testfunctions
from hrlkit.bayesopt import ActivePolicySearch, BOSettings
from hrlkit.parallel import run_parallel, single_threaded_blas

FUNCTIONS = ("branin", "hartmann6", "sphere", "levy", "ackley")  # the last three in 15-D
CHECKPOINTS = (85, 500)
BUDGETS = {"ours": 85, "random": 500, "cma": 500, "bayes_opt": 85}
OURS = {"mean": "auto", "basis": "quadratic"}  # one configuration for all five functions
QUICK = {"functions": ("branin", "sphere"), "dim": 4, "budgets": {"ours": 20, "random": 40, "cma": 40, "bayes_opt": 16}}


def _objective(name: str, dim: int):
    """The test function as a function of a unit-cube point."""
    fn = testfunctions.get(name, dim)
    lo, hi = fn.bounds[:, 0], fn.bounds[:, 1]
    return fn, (lambda u: float(fn(lo + np.asarray(u, dtype=float) * (hi - lo))))


def _run_ours(f, d, budget, seed, settings):
    s = BOSettings(**{**settings, "max_evals": budget})
    opt = ActivePolicySearch(np.tile([0.0, 1.0], (d, 1)), settings=s, seed=seed)
    opt.run(lambda u: -f(u))
    return list(-opt.values)


def _run_random(f, d, budget, seed):
    rng = np.random.default_rng(seed)
    return [f(u) for u in rng.random((budget, d))]


def _run_cma(f, d, budget, seed):
    import cma

    x0 = np.random.default_rng(seed).random(d)
    es = cma.CMAEvolutionStrategy(x0, 0.25, {"bounds": [0.0, 1.0], "seed": seed + 1, "verbose": -9})
    values = []
    while len(values) < budget:
        X = es.ask()
        fx = [f(x) for x in X[: budget - len(values)]]
        values += fx
        if len(fx) == len(X):
            es.tell(X, fx)
    return values


def _run_bayes_opt(f, d, budget, seed):
    from bayes_opt import BayesianOptimization

    names = [f"x{i:02d}" for i in range(d)]
    bo = BayesianOptimization(
        f=lambda **kw: -f([kw[n] for n in names]), pbounds={n: (0.0, 1.0) for n in names}, random_state=seed, verbose=0
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bo.maximize(init_points=min(3 * d, budget), n_iter=max(budget - 3 * d, 0))
    return [-r["target"] for r in bo.res]


def _job(method: str, function: str, dim: int, seed: int, budget: int, settings: dict) -> dict:
    """One run of one method on one function (module level: it is sent to a worker process)."""
    fn, f = _objective(function, dim)
    t0 = time.perf_counter()
    if method.startswith("ours"):
        values = _run_ours(f, fn.dim, budget, seed, settings)
    else:
        values = {"random": _run_random, "cma": _run_cma, "bayes_opt": _run_bayes_opt}[method](f, fn.dim, budget, seed)
    return {
        "method": method,
        "function": fn.name,
        "seed": seed,
        "f_min": fn.f_min,
        "best": np.minimum.accumulate(values).tolist(),
        "wall_s": time.perf_counter() - t0,
    }


def _stats(values) -> dict:
    v = np.asarray(values, dtype=float)
    return {"median": float(np.median(v)), "mean": float(v.mean()), "min": float(v.min()), "max": float(v.max())}


def _summarise(results, notes, variants) -> dict:
    settings = {k: dataclasses.asdict(BOSettings(**v)) for k, v in variants.items()}
    summary: dict = {"methods": {}, "notes": notes, "settings": settings}
    for r in results:
        entry = summary["methods"].setdefault(r["method"], {}).setdefault(r["function"], {"runs": []})
        entry["runs"].append(r)
    for _method, per_fn in summary["methods"].items():
        for _name, entry in per_fn.items():
            runs = entry.pop("runs")
            entry["seeds"] = len(runs)
            entry["f_min"] = runs[0]["f_min"]
            for n in CHECKPOINTS:
                if all(len(r["best"]) >= n for r in runs):
                    entry[f"at_{n}"] = _stats([r["best"][n - 1] for r in runs])
            entry["at_budget"] = {"evaluations": len(runs[0]["best"]), **_stats([r["best"][-1] for r in runs])}
            entry["wall_s_per_run"] = float(np.mean([r["wall_s"] for r in runs]))
    summary["goals"] = _goals(summary["methods"])
    return summary


def _goals(methods: dict) -> dict:
    """Issue 4's goals, judged from the medians just measured."""
    ours, cma, bo = methods.get("ours", {}), methods.get("cma", {}), methods.get("bayes_opt", {})
    out = {}
    for name in ("levy15", "sphere15"):
        if "at_85" in ours.get(name, {}) and "at_500" in cma.get(name, {}):
            a, b = ours[name]["at_85"]["median"], cma[name]["at_500"]["median"]
            out[f"{name}: ours@85 < cma@500"] = {"ours_85": a, "cma_500": b, "met": a < b}
    wins = [
        n
        for n in ours
        if "at_85" in ours[n] and "at_85" in bo.get(n, {}) and ours[n]["at_85"]["median"] < bo[n]["at_85"]["median"]
    ]
    if bo:
        out["beats bayes_opt@85 (median) on >= 3 of 5"] = {"functions": wins, "met": len(wins) >= 3}
    return out


def _write_curves(path: pathlib.Path, results) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["method", "function", "seed", "evaluation", "best_so_far"])
        for r in results:
            for i, v in enumerate(r["best"], start=1):
                w.writerow([r["method"], r["function"], r["seed"], i, repr(v)])


def _plot(path: pathlib.Path, results) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(r["function"] for r in results))
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.6), squeeze=False)
    for ax, name in zip(axes[0], names):
        for method in dict.fromkeys(r["method"] for r in results):
            runs = [r for r in results if r["function"] == name and r["method"] == method]
            if not runs:
                continue
            n = min(len(r["best"]) for r in runs)
            gap = np.maximum(np.array([r["best"][:n] for r in runs]) - runs[0]["f_min"], 1e-12)
            q1, med, q3 = np.percentile(gap, [25, 50, 75], axis=0)
            x = np.arange(1, n + 1)
            ax.plot(x, med, label=f"{method} ({len(runs)})")
            ax.fill_between(x, q1, q3, alpha=0.2)
        ax.set_yscale("log")
        ax.set_xscale("log")
        ax.set_title(name)
        ax.set_xlabel("evaluations")
        ax.axvline(85, color="grey", lw=0.5, ls=":")
    axes[0][0].set_ylabel("best so far - known minimum")
    axes[0][-1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


@dataclasses.dataclass(frozen=True)
class BoFunctionsSettings:
    seeds: int = hrlkit.setting(10, "seeds per method")
    quick: bool = hrlkit.setting(False, "two small functions, few seeds")


def run(
    out_dir: pathlib.Path, jobs: int | None = None, bayes_opt_seeds: int = 3, variants: dict | None = None, **settings
) -> dict:
    """Run every method on every function, write curves.csv, summary.json, best_vs_evals.png.

    ``variants`` maps a method name starting with "ours" to BOSettings overrides
    (default: {"ours": OURS}), so settings can be compared in one run.
    """
    s = BoFunctionsSettings(**settings)
    seeds, quick = s.seeds, s.quick
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    variants = variants or {"ours": OURS}
    functions, dim, budgets = FUNCTIONS, 15, BUDGETS
    if quick:
        functions, dim, budgets = QUICK["functions"], QUICK["dim"], QUICK["budgets"]
        seeds, bayes_opt_seeds = min(seeds, 2), min(bayes_opt_seeds, 1)
    notes = []
    methods = list(variants) + ["random"]
    for method, module in (("cma", "cma"), ("bayes_opt", "bayes_opt")):
        if importlib.util.find_spec(module) is None:
            notes.append(f"{method} skipped: package '{module}' is not installed (pip install hrlkit[bench])")
        else:
            methods.append(method)
    plan = []
    for method in methods:
        n_seeds = min(seeds, bayes_opt_seeds) if method == "bayes_opt" else seeds
        budget = budgets["ours" if method.startswith("ours") else method]
        for name in functions:
            for seed in range(n_seeds):
                plan.append(
                    {
                        "method": method,
                        "function": name,
                        "dim": dim,
                        "seed": seed,
                        "budget": budget,
                        "settings": variants.get(method, {}),
                    }
                )
    # Longest jobs first keeps both workers busy to the end.
    cost = {"bayes_opt": 100.0, "cma": 0.1, "random": 0.01}
    plan.sort(
        key=lambda kw: -cost.get(kw["method"], 10.0) * (3.0 if kw["function"] in ("sphere", "levy", "ackley") else 1.0)
    )
    t0 = time.perf_counter()
    results = single_threaded_blas(lambda: run_parallel(_job, plan, jobs))
    fn_order = [testfunctions.get(n, dim).name for n in functions]
    results.sort(key=lambda r: (methods.index(r["method"]), fn_order.index(r["function"]), r["seed"]))
    summary = _summarise(results, notes, variants)
    summary["wall_s_total"] = time.perf_counter() - t0
    summary["seeds"], summary["bayes_opt_seeds"], summary["quick"] = seeds, min(seeds, bayes_opt_seeds), quick
    _write_curves(out_dir / "curves.csv", results)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    _plot(out_dir / "best_vs_evals.png", results)
    return summary
