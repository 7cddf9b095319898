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

Suites (``suite``): ``five`` (the default) is the five functions the defaults were
tuned on, the last three in 15-D. ``wide`` (``WIDE``) is eleven other standard
functions in 6-20 dimensions: valleys (Rosenbrock, Dixon-Price), ill-conditioned
bowls (an ellipsoid of condition 1e6, the rotated hyper-ellipsoid, Zakharov,
Powell) and multimodal ones (Rastrigin, Griewank, Schwefel, Styblinski-Tang,
Michalewicz). Where a function's minimiser is the centre of its box, it is shifted
off the centre (``testfunctions.shifted``), since DIRECT samples the centre first.
There ``ours`` is ``OURS_WIDE`` (``OURS`` plus ``transform="log"`` and
``trust_region=True``), measured in docs/bo_suite.md; the five keep ``OURS``.
From the command line: ``hrlkit experiment bo-functions --set suite=wide``. The
summary's ``goals`` then has, per ``ours*`` method, a row per function (median
best of ours at 85, bayes_opt at 85, CMA-ES and random at 500) and issue 16's
win counts: beats CMA-ES@500 on >= 70 %, beats bayes_opt@85 on >= 80 %, never
worse than random@500.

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
from hrlkit.errors import RunError
from hrlkit.experiment import common_overrides
from hrlkit.parallel import run_parallel, single_threaded_blas

FUNCTIONS = ("branin", "hartmann6", "sphere", "levy", "ackley")  # the last three in 15-D
CHECKPOINTS = (85, 500)
BUDGETS = {"ours": 85, "random": 500, "cma": 500, "bayes_opt": 85}
OURS = {"mean": "auto", "basis": "quadratic"}  # one configuration for all five functions
# The wide suite's ours (docs/bo_suite.md): OURS plus the log transform and a trust region, one
# configuration for all eleven functions; it measured best of the four tried there.
OURS_WIDE = {**OURS, "transform": "log", "trust_region": True}
QUICK = {"functions": ("branin", "sphere"), "dim": 4, "budgets": {"ours": 20, "random": 40, "cma": 40, "bayes_opt": 16}}
# The wide suite: (function, dimension, shifted off the box's centre).
WIDE = (
    ("rosenbrock", 10, False),
    ("dixon_price", 10, False),
    ("elliptic", 10, True),
    ("rotated_hyper_ellipsoid", 15, True),
    ("zakharov", 8, False),
    ("powell", 12, False),
    ("rastrigin", 10, True),
    ("griewank", 15, True),
    ("schwefel", 6, False),
    ("styblinski_tang", 20, False),
    ("michalewicz", 10, False),
)
SUITES = ("five", "wide")
SHIFT_SEED = 16  # the seed of every shift: the same shifted functions for every method and run


def _suite(suite: str, quick: bool) -> list[tuple[str, int, bool]]:
    """The (function, dimension, shifted) triples a run covers."""
    if suite == "five":
        dim = QUICK["dim"] if quick else 15
        return [(n, dim, False) for n in (QUICK["functions"] if quick else FUNCTIONS)]
    if suite == "wide":
        return [(n, 4, shift) for n, _, shift in WIDE[:3]] if quick else list(WIDE)
    raise RunError(f"bo-functions: unknown suite {suite!r}; choose {' or '.join(SUITES)}")


def _test_function(name: str, dim: int, shift: bool = False) -> testfunctions.TestFunction:
    fn = testfunctions.get(name, dim)
    return testfunctions.shifted(fn, seed=SHIFT_SEED) if shift else fn


def _objective(name: str, dim: int, shift: bool = False):
    """The test function as a function of a unit-cube point."""
    fn = _test_function(name, dim, shift)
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


def _job(method: str, function: str, dim: int, seed: int, budget: int, settings: dict, shift: bool = False) -> dict:
    """One run of one method on one function (module level: it is sent to a worker process)."""
    fn, f = _objective(function, dim, shift)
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


def _summarise(results, notes, variants, suite: str = "five") -> dict:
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
    summary["goals"] = _suite_goals(summary["methods"]) if suite == "wide" else _goals(summary["methods"])
    return summary


def _at_budget(methods: dict, method: str, name: str) -> tuple[float, int] | None:
    """The median best value of a method at its budget, and that budget (85 or 500; less in quick mode)."""
    entry = methods.get(method, {}).get(name, {}).get("at_budget")
    return None if entry is None else (entry["median"], entry["evaluations"])


def _suite_goals(methods: dict) -> dict:
    """Issue 16's goals on the wide suite, per ``ours*`` method, judged from the medians just measured.

    Each function's row: median best of ours and bayes_opt at their budget (85),
    CMA-ES and random search at theirs (500). A win is a strictly lower median;
    "no worse than random" allows a tie (both at the minimum).
    """
    goals = (("cma", "beats cma@500 on >= 70 %", 0.7), ("bayes_opt", "beats bayes_opt@85 on >= 80 %", 0.8))
    out = {}
    for method in (m for m in methods if m.startswith("ours")):
        rows: dict = {}
        for name in methods[method]:
            ours = _at_budget(methods, method, name)
            assert ours is not None
            row: dict = {f"ours_{ours[1]}": ours[0]}
            for other in ("bayes_opt", "cma", "random"):
                theirs = _at_budget(methods, other, name)
                if theirs is not None:
                    row[f"{other}_{theirs[1]}"] = theirs[0]
                    row[f"vs_{other}"] = "win" if ours[0] < theirs[0] else "tie" if ours[0] == theirs[0] else "loss"
            rows[name] = row
        verdict: dict = {"functions": rows}
        for other, label, share in goals:
            judged = [r[f"vs_{other}"] for r in rows.values() if f"vs_{other}" in r]
            wins = judged.count("win")
            verdict[label] = {"wins": wins, "of": len(judged), "met": bool(judged) and wins >= share * len(judged)}
        worse = [n for n, r in rows.items() if r.get("vs_random") == "loss"]
        judged = [r for r in rows.values() if "vs_random" in r]
        verdict["no function worse than random@500"] = {
            "worse": worse,
            "of": len(judged),
            "met": bool(judged) and not worse,
        }
        out[method] = verdict
    return out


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
    cols = len(names) if len(names) <= 5 else 4
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.6 * rows), squeeze=False)
    for ax in axes.flat[len(names) :]:
        ax.set_visible(False)
    for ax, name in zip(axes.flat, names):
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
    for row in axes:
        row[0].set_ylabel("best so far - known minimum")
    axes.flat[len(names) - 1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


@dataclasses.dataclass(frozen=True)
class BoFunctionsSettings:
    seeds: int = hrlkit.setting(10, "seeds per method")
    quick: bool = hrlkit.setting(False, "two small functions, few seeds (wide: three in 4-D)")
    suite: str = hrlkit.setting(
        "five", "five: the tuned five; wide: eleven other functions in 6-20-D (or --set suite=wide)", choices=SUITES
    )


def run(
    out_dir: pathlib.Path, jobs: int | None = None, bayes_opt_seeds: int = 3, variants: dict | None = None, **settings
) -> dict:
    """Run every method on every function, write curves.csv, summary.json, best_vs_evals.png.

    ``variants`` maps a method name starting with "ours" to BOSettings overrides
    (default: {"ours": OURS}), so settings can be compared in one run.
    """
    s = BoFunctionsSettings(**settings)
    seeds, quick = s.seeds, s.quick
    if common_overrides():
        raise RunError(
            f"bo-functions runs no hierarchy, so --set {common_overrides()[0]} has nothing to set; "
            "its own settings: suite=five|wide"
        )
    suite = s.suite
    functions = _suite(suite, quick)
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    variants = variants or {"ours": OURS_WIDE if suite == "wide" else OURS}
    budgets = QUICK["budgets"] if quick else BUDGETS
    if quick:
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
        for name, dim, shift in functions:
            for seed in range(n_seeds):
                plan.append(
                    {
                        "method": method,
                        "function": name,
                        "dim": dim,
                        "seed": seed,
                        "budget": budget,
                        "settings": variants.get(method, {}),
                        "shift": shift,
                    }
                )
    # Longest jobs first keeps both workers busy to the end.
    cost = {"bayes_opt": 100.0, "cma": 0.1, "random": 0.01}
    plan.sort(
        key=lambda kw: -cost.get(kw["method"], 10.0) * (1.0 if kw["function"] in ("branin", "hartmann6") else 3.0)
    )
    t0 = time.perf_counter()
    results = single_threaded_blas(lambda: run_parallel(_job, plan, jobs))
    fn_order = [_test_function(n, dim, shift).name for n, dim, shift in functions]
    results.sort(key=lambda r: (methods.index(r["method"]), fn_order.index(r["function"]), r["seed"]))
    summary = _summarise(results, notes, variants, suite)
    summary["wall_s_total"] = time.perf_counter() - t0
    summary["seeds"], summary["bayes_opt_seeds"], summary["quick"] = seeds, min(seeds, bayes_opt_seeds), quick
    summary["suite"] = suite
    _write_curves(out_dir / "curves.csv", results)
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2))
    _plot(out_dir / "best_vs_evals.png", results)
    return summary
