"""MB-MAXQ on the 5x5 taxi with Dietterich's abstractions: what its greedy policy learns, and how fast."""

from __future__ import annotations

import statistics

import pytest

from conftest import HIERARCHIES
from hrlkit.job import train_run

DIETTERICH = HIERARCHIES / "taxi5x5.yaml"
COMMON = ["defaults.learner=mb_maxq", "training.stop_at_optimal=true", "training.eval_every_steps=250"]


def test_mb_maxq_reaches_the_optimum_in_few_samples_with_dietterich_abstractions():
    # Before the greedy policy stopped betting on untried children these seeds needed 3,759, 6,266 and
    # 6,256 steps (median 6,256): Get had to try Pickup at each of the 12 (stand, other stand) pairs,
    # which only an episode start puts it in. MAXQ-Q needs a median 15,009 (docs/results.md).
    runs = [
        train_run(DIETTERICH, COMMON + ["training.steps=8000"], results_dir=None, seed=seed)["summary"]
        for seed in (0, 1, 2)
    ]
    assert all(s["final_eval_return"] == pytest.approx(7.93) for s in runs)
    assert statistics.median(s["steps_to_optimal"] for s in runs) <= 1500


def test_greedy_policy_uses_untried_children_only_as_a_last_resort():
    """The same 1,000 training steps (training does not depend on the setting), two greedy policies."""
    settings = ["defaults.learner=mb_maxq", "training.steps=1000", "training.eval_every_steps=0"]
    last = train_run(DIETTERICH, settings, results_dir=None, seed=1)["summary"]
    optimistic = train_run(
        DIETTERICH, settings + ["defaults.params.greedy_untried=optimistic"], results_dir=None, seed=1
    )["summary"]
    assert last["primitive_steps"] == optimistic["primitive_steps"]
    # Trusting the optimism of an untried Pickup, the greedy taxi picks up at a stand without the
    # passenger for ever (36 of the 300 starts); used as a last resort, it drives to the passenger.
    assert last["final_eval_return"] == pytest.approx(7.93)
    assert optimistic["final_eval_return"] < 0.0
