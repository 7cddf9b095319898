"""`hrlkit experiment follow --quick`: GP search, random search and CMA-ES on both cars."""

import csv
import json

import numpy as np
import pytest

from hrlkit.plugins.experiments.follow import Evaluator, _trace, run_search, summarise


def test_quick_experiment_runs_and_its_numbers_are_sane(tmp_path, cli):
    out = cli("experiment", "follow", "--quick", "--results-dir", str(tmp_path), "--jobs", "1")
    assert out.returncode == 0, out.stderr
    folder = tmp_path / "follow"
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["quick"] and summary["budget"] == 6 and summary["sim"] == "numpy"
    methods = summary["methods"]
    assert set(methods) >= {"gp", "random"}
    for per_car in methods.values():
        assert set(per_car) == {"race", "buggy"}
        for entry in per_car.values():
            assert entry["seeds"] == 1 and entry["evaluations"] == 6
            # A value is minus a sum of bounded per-step costs over at most 10 x 240 steps.
            assert -3.95 * 240 * 1.5 < entry["best_at_6_median"] < 0
            assert entry["sim_steps_per_search_median"] > 6 * 10 * 50  # 6 evaluations of 10 episodes
    with open(folder / "curves.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    gp = [r for r in rows if r["method"] == "gp" and r["car"] == "race"]
    assert [int(r["evaluation"]) for r in gp] == list(range(1, 7))
    best = [float(r["best_so_far"]) for r in gp]
    assert best == sorted(best) and best[-1] == max(float(r["value"]) for r in gp)
    for name in ("best_vs_evals.png", "best_vs_steps.png", "trajectories.png"):
        assert (folder / name).stat().st_size > 10_000
    assert (folder / "weights" / "gp_race_numpy_best.json").exists()


def test_batched_evaluation_equals_one_at_a_time():
    ev = Evaluator("buggy", "numpy")
    W = np.random.default_rng(5).uniform(-1, 1, size=(2, 15))
    together = [r.value for r in ev(W)]
    alone = [ev(w)[0].value for w in W]
    assert together == pytest.approx(alone, abs=1e-9)


def test_success_is_judged_on_the_best_valued_policy():
    run = run_search("random", "race", "numpy", seed=2, budget=6)
    t = _trace(run)
    run["goal"] = [False] * 6
    run["goal"][t.best_index()] = True
    assert _trace(run).success_at(6)
    s = summarise([run])
    assert s["methods"]["random"]["race"]["success_at_6"] == 1
