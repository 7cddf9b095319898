"""Learners on the city-map taxi (hop mode): shortest routes on a hand-made map."""

from __future__ import annotations

import pytest

from conftest import DATA, HIERARCHIES
from hrlkit.job import train_run
from hrlkit.loader import load_hierarchy

LADDER = [
    "simulator.params.map_file=" + str(DATA / "maps" / "ladder.yaml"),
    "training.stop_at_optimal=true",
    "training.eval_every_steps=500",
    "training.episodes=null",
    "training.eval_episodes=0",
]


@pytest.mark.parametrize("learner,steps", [("mb_maxq", 5000), ("maxq_q", 10000), ("rar_shared_gain", 10000)])
def test_hierarchical_learner_finds_the_shortest_routes(learner, steps):
    h = load_hierarchy(
        HIERARCHIES / "vancouver_hop.yaml",
        LADDER + [f"defaults.learner={learner}", f"tasks.Navigate.learner={learner}", f"training.steps={steps}"],
    )
    assert len(h.simulator.start_states()) == 8 * 3 * 2  # small enough to evaluate every start
    res = train_run(h.path, [], results_dir=None, hierarchy=h)
    s = res["summary"]
    # Optimal on every start: shortest routes both ways, park, pick up and drop off.
    assert s["final_eval_return"] == pytest.approx(s["optimal_return"], abs=1e-6)


def test_model_based_maxq_needs_fewer_samples_on_the_city_map():
    steps = {}
    for learner in ("mb_maxq", "maxq_q"):
        for seed in (0, 1, 2):
            res = train_run(
                HIERARCHIES / "vancouver_hop.yaml",
                LADDER
                + [
                    f"defaults.learner={learner}",
                    f"tasks.Navigate.learner={learner}",
                    "training.steps=10000",
                    "training.eval_every_steps=50",
                ],
                results_dir=None,
                seed=seed,
            )
            assert res["summary"]["steps_to_optimal"] is not None, (learner, seed)
            steps[learner] = steps.get(learner, 0) + res["summary"]["steps_to_optimal"]
    assert steps["mb_maxq"] * 1.5 <= steps["maxq_q"]


def test_vancouver_hop_experiment_model_based_maxq_reaches_90_percent_quickly(tmp_path):
    from hrlkit.plugins.experiments.vancouver_hop import run

    out = run(tmp_path, seeds=1, jobs=1, quick=True, methods="MB-MAXQ")
    row = out["table"]["methods"]["MB-MAXQ"]
    # 10,000 steps (about 25 simulated hours) are enough for the whole 61-node city.
    assert row["seeds_reaching_90pct"] == "1/1"
    assert row["median_hours_to_90pct"] < 25
    assert (tmp_path / "return_vs_hours.png").exists() and (tmp_path / "runs.csv").exists()


def test_vancouver_hop_experiment_refuses_an_unknown_method(tmp_path):
    from hrlkit.errors import RunError
    from hrlkit.plugins.experiments.vancouver_hop import run

    with pytest.raises(RunError, match="unknown method.*MB-MAXQ"):
        run(tmp_path, seeds=1, quick=True, methods="MB-MAXQ,MAXQ")


def test_vancouver_experiment_counts_sustained_hours_and_stops_after_holding(tmp_path):
    import json

    import hrlkit
    from hrlkit.experiment import hours_to_fraction
    from hrlkit.plugins.experiments.vancouver import run

    # A run that dips below the level after reaching it is counted from its last crossing.
    curve = [(0, 1800.0, 0.0, 900.0), (0, 3600.0, 0.0, 1100.0), (0, 5400.0, 0.0, 1000.0), (0, 7200.0, 0.0, 1100.0)]
    assert hours_to_fraction(curve, 1062.0) == 2.0 and hours_to_fraction(curve[:2], 1062.0) == 1.0
    out = run(tmp_path, seeds=1, jobs=1, quick=True, hours=3.0, methods="V_Nav GP (ε=0.2)")
    row = out["table"]["methods"]["V_Nav GP (ε=0.2)"]
    summary = json.loads((tmp_path / "summary.json").read_text())
    held = summary["table"]["V_Nav GP (ε=0.2)"]["hours_to_90pct_each"][0]
    assert row["seeds_reaching"] == "1/1" and row["median_hours_to_90pct"] == held and held <= 2.0
    assert summary["criterion"].startswith("sustained") and summary["budget_hours"] == 3.0
    with pytest.raises(hrlkit.RunError, match="unknown method"):
        run(tmp_path, seeds=1, quick=True, methods="V_Nav")


def test_a_run_can_stop_after_holding_the_optimum_for_several_evaluations():
    import hrlkit

    once = hrlkit.train("taxi5x5", training__stop_at_optimal=True, training__eval_every_steps=1000, seed=0)
    held = hrlkit.train(
        "taxi5x5",
        training__stop_at_optimal=True,
        training__stop_after_holding=4,
        training__eval_every_steps=1000,
        seed=0,
    )
    first, last = once.summary["steps_to_optimal"], held.summary["primitive_steps"]
    assert held.summary["steps_to_optimal"] == first and once.summary["primitive_steps"] == first
    assert 3000 <= last - first <= 3000 + 200  # three more evaluations, each 1,000 steps apart (and an episode)
