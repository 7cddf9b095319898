"""The executor hosts every kind of node, and follows MAXQ's termination rules."""

from __future__ import annotations

import kinds_plugin
import numpy as np
import pytest

from conftest import DATA
from hrlkit.executor import Executor
from hrlkit.loader import load_hierarchy
from hrlkit.registry import build_registry
from hrlkit.training import Trainer


@pytest.fixture(scope="module")
def trained():
    h = load_hierarchy(DATA / "linecar.yaml", registry=build_registry([kinds_plugin]))
    Trainer(h).train()
    return h


def test_all_node_kinds_learn_together(trained):
    h = trained
    ex = Executor(h)
    ex.record_route = True
    decisions = []
    root = h.nodes["Root"].learner
    original = root.choose
    root.choose = lambda *a: decisions.append(1) or original(*a)
    try:
        res = ex.run_episode(np.random.default_rng(0), learn=False)
    finally:
        root.choose = original
    # The greedy hierarchy drives to the last cell, parks, and finishes: +10 minus the driving cost.
    assert res.terminated and res.ret > 5.0
    final = res.route[-1]
    assert final[0] == 4 and final[3]  # in the last cell, stopped (Park worked)
    # Root decided three times (Travel, Park, Finish); the controllers drove for dozens of primitive steps.
    assert len(decisions) == 3 and res.steps > 20


def test_model_based_node_planned_the_way_forward(trained):
    travel = trained.nodes["Travel"].learner
    assert travel.plans > 0
    q = {key: v for (z, key), v in travel.Q.items() if z == (0,)}
    forward = next(v for k, v in q.items() if k[1] == 1)
    backward = next(v for k, v in q.items() if k[1] == -1)
    assert forward > backward


def test_continuous_feature_node_prefers_the_fast_controller(trained):
    hop = trained.nodes["Hop"].learner
    s = (0, 5.0, 0.0, True)
    assert hop.predict(s, (1, 0), 0) > hop.predict(s, (1, 0), 1)  # Fast (slot 0) beats Slow


def test_hard_coded_task_value_is_learned_from_its_returns(trained):
    park = trained.nodes["Park"].learner
    assert park.stored_values() > 0 and all(v < 0 for v in park.V.values())
