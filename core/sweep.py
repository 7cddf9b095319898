"""``hrlkit sweep``: one hierarchy trained over a grid of ``--set`` values and several seeds.

    hrlkit sweep hierarchies/taxi5x5.yaml --grid defaults.params.alpha=0.2,0.5 \\
        --grid defaults.learner=maxq_q,mb_maxq --seeds 3 [--executor ray]

Every point of the grid (the product of the ``--grid`` lists) is checked
before anything runs, then every (point, seed) job runs through
:func:`hrlkit.parallel.run_parallel`, locally or on Ray. The sweep folder
gets ``runs.csv`` (one row per job) and ``summary.json`` (per point: mean,
median and range of the final evaluation, of the steps to the optimum and
of the primitive steps).
"""

from __future__ import annotations

import csv
import itertools
import json
from pathlib import Path
from typing import Any

import yaml

from .errors import ConfigError, Diagnostic, Location
from .experiment import _job, stats
from .loader import load_hierarchy, parse_override
from .parallel import run_parallel


def parse_grid(items: list[str]) -> list[tuple[str, list[Any]]]:
    """``KEY=V1,V2,...`` (or ``KEY=[V1, V2]`` in YAML) -> [(KEY, [values])], keys in order."""
    grid: list[tuple[str, list[Any]]] = []
    for item in items:
        label = Location(f"--grid {item}")
        if "=" not in item:
            raise ConfigError(Diagnostic(label, "expected KEY=V1,V2,... e.g. defaults.params.alpha=0.1,0.5"))
        key, raw = item.split("=", 1)
        parse_override(f"{key}=0")  # the same key rules as --set
        if raw.strip().startswith("["):
            try:
                values = yaml.safe_load(raw)
            except yaml.YAMLError as exc:
                raise ConfigError(Diagnostic(label, f"the values are not a YAML list: {exc.problem or exc}")) from None
            if not isinstance(values, list):
                raise ConfigError(Diagnostic(label, "the values are not a YAML list"))
            texts = [yaml.safe_dump(v, default_flow_style=True).strip().removesuffix("...").strip() for v in values]
        else:
            texts = [v.strip() for v in raw.split(",")]
        if not texts or any(t == "" for t in texts):
            raise ConfigError(Diagnostic(label, "give at least one value, and no empty ones"))
        if key in (k for k, _ in grid):
            raise ConfigError(Diagnostic(label, f"'{key}' is swept twice"))
        grid.append((key.strip(), texts))
    if not grid:
        raise ConfigError(Diagnostic(None, "a sweep needs at least one --grid KEY=V1,V2,..."))
    return grid


def grid_points(grid: list[tuple[str, list[str]]]) -> list[list[str]]:
    """Every combination, as lists of ``KEY=VALUE`` overrides."""
    keys = [k for k, _ in grid]
    return [[f"{k}={v}" for k, v in zip(keys, combo)] for combo in itertools.product(*(vs for _, vs in grid))]


def run_sweep(
    file: str | Path, grid_items: list[str], overrides: list[str], seeds: int, out_dir: Path, jobs: int | None = None
) -> dict[str, Any]:
    grid = parse_grid(grid_items)
    points = grid_points(grid)
    for point in points:  # every problem before any job starts
        load_hierarchy(file, list(overrides) + point)
    plan = [(i, seed) for i in range(len(points)) for seed in range(seeds)]
    results = run_parallel(
        _job, [{"file": str(file), "overrides": list(overrides) + points[i], "seed": seed} for i, seed in plan], jobs
    )
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    keys = [k for k, _ in grid]
    with open(out_dir / "runs.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(
            keys
            + [
                "seed",
                "final_eval_return",
                "steps_to_optimal",
                "primitive_steps",
                "episodes",
                "policy_bytes",
                "wall_seconds",
            ]
        )
        for (i, seed), res in zip(plan, results):
            s = res["summary"]
            w.writerow(
                [p.split("=", 1)[1] for p in points[i]]
                + [
                    seed,
                    s["final_eval_return"],
                    s["steps_to_optimal"],
                    s["primitive_steps"],
                    s["episodes"],
                    s["policy_bytes"],
                    s["wall_seconds"],
                ]
            )
    table = []
    for i, point in enumerate(points):
        runs = [res["summary"] for (j, _), res in zip(plan, results) if j == i]
        table.append(
            {
                "set": point,
                "final_eval_return": stats([r["final_eval_return"] for r in runs]),
                "steps_to_optimal": stats([r["steps_to_optimal"] for r in runs]),
                "primitive_steps": stats([r["primitive_steps"] for r in runs]),
            }
        )
    summary = {
        "sweep": str(file),
        "overrides": list(overrides),
        "grid": {k: v for k, v in grid},
        "seeds": seeds,
        "points": table,
    }
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
