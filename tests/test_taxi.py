"""The 5x5 Taxi, its Gymnasium twin, and what flat Q and MAXQ-Q learn on them."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import HIERARCHIES
from hrlkit.job import train_run
from hrlkit.loader import load_hierarchy
from hrlkit.plugins.taxi.taxi import Taxi


def test_walls_block_moves_and_edges_hold():
    t = Taxi()
    t.reset(np.random.default_rng(0), start=(0, 1, 0, 1))
    s, r, done, _ = t.step(t.action_index("East"))  # wall between (0,1) and (0,2)
    assert s[:2] == (0, 1) and r == -1 and not done
    t.reset(np.random.default_rng(0), start=(0, 0, 0, 1))
    s, *_ = t.step(t.action_index("North"))
    assert s[:2] == (0, 0)


def test_pickup_putdown_rewards():
    t = Taxi()
    t.reset(np.random.default_rng(0), start=(0, 0, 0, 1))  # taxi on R with the passenger, destination G
    s, r, done, _ = t.step(t.action_index("Putdown"))
    assert r == -10 and not done  # nobody in the taxi
    s, r, done, _ = t.step(t.action_index("Pickup"))
    assert r == -1 and s[2] == 4
    s, r, done, _ = t.step(t.action_index("Pickup"))
    assert r == -10  # already in the taxi
    s, r, done, _ = t.step(t.action_index("Putdown"))
    assert r == -10 and s[2] == 4  # Dietterich: the wrong stand is illegal
    t.reset(np.random.default_rng(0), start=(0, 4, 4, 1))
    s, r, done, _ = t.step(t.action_index("Putdown"))
    assert (r, done, s[2]) == (20, True, 1)


def test_optimal_return_matches_the_known_value():
    assert Taxi().optimal_return() == pytest.approx(7.93, abs=1e-9)
    rainy = Taxi(rainy=True).optimal_return()
    assert 0 < rainy < 7.93  # slipping costs steps


def test_gymnasium_adapter_agrees_with_our_taxi():
    pytest.importorskip("gymnasium")
    h = load_hierarchy(HIERARCHIES / "taxi_gym.yaml")
    sim = h.simulator
    assert sim.optimal_return() == pytest.approx(7.93, abs=1e-9)
    assert len(sim.start_states()) == 300 and sim.deterministic
    ours = Taxi()
    rng = np.random.default_rng(3)
    for start in sim.start_states()[::37]:
        sim.reset(rng, start)
        ours.reset(rng, start)
        for name in ("West", "South", "South", "Pickup", "East", "North"):
            a, b = sim.step(sim.action_index(name)), ours.step(ours.action_index(name))
            assert a[0] == b[0] and a[1] == b[1]


def test_maxq_learns_the_optimal_policy_on_taxi():
    res = train_run(
        HIERARCHIES / "taxi5x5.yaml", ["training.steps=40000", "training.stop_at_optimal=true"], results_dir=None
    )
    s = res["summary"]
    assert s["final_eval_return"] == pytest.approx(7.93)
    assert s["steps_to_optimal"] is not None and s["steps_to_optimal"] <= 40000


def test_maxq_on_gymnasium_taxi_learns_the_optimum():
    pytest.importorskip("gymnasium")
    res = train_run(
        HIERARCHIES / "taxi_gym.yaml", ["training.steps=40000", "training.stop_at_optimal=true"], results_dir=None
    )
    assert res["summary"]["final_eval_return"] == pytest.approx(7.93)


def test_flat_q_learns_the_optimum_but_needs_more_samples():
    flat = train_run(
        HIERARCHIES / "taxi5x5_flat.yaml",
        ["training.steps=250000", "training.stop_at_optimal=true", "training.eval_every_steps=5000"],
        results_dir=None,
    )
    maxq = train_run(
        HIERARCHIES / "taxi5x5.yaml",
        ["training.steps=60000", "training.stop_at_optimal=true", "training.eval_every_steps=5000"],
        results_dir=None,
    )
    f, m = flat["summary"]["steps_to_optimal"], maxq["summary"]["steps_to_optimal"]
    assert f is not None and m is not None
    assert f >= 3 * m


def test_maxq_stores_far_fewer_values_than_flat_q():
    quiet = ["training.steps=30000", "training.eval_every_steps=0"]
    flat = train_run(HIERARCHIES / "taxi5x5_flat.yaml", quiet, results_dir=None)
    maxq = train_run(HIERARCHIES / "taxi5x5.yaml", quiet, results_dir=None)
    assert maxq["summary"]["policy_bytes"] * 3 < flat["summary"]["policy_bytes"]


def test_rainy_taxi_maxq_gets_close_to_optimal():
    h = load_hierarchy(
        HIERARCHIES / "taxi5x5.yaml",
        [
            "simulator.params.rainy=true",
            "training.steps=60000",
            "training.eval_every_steps=0",
            "training.eval_repeats=3",
        ],
    )
    res = train_run(h.path, [], results_dir=None, hierarchy=h)
    opt = h.simulator.optimal_return()
    assert res["summary"]["final_eval_return"] > opt - 1.5


def test_mb_maxq_learns_the_optimum_with_far_fewer_samples_than_maxq():
    common = ["training.steps=40000", "training.stop_at_optimal=true", "training.eval_every_steps=250"]
    mb, mf = [], []
    for seed in (0, 1):
        mb.append(
            train_run(
                HIERARCHIES / "taxi5x5_rel.yaml", common + ["defaults.learner=mb_maxq"], results_dir=None, seed=seed
            )["summary"]
        )
        mf.append(train_run(HIERARCHIES / "taxi5x5_rel.yaml", common, results_dir=None, seed=seed)["summary"])
    assert all(s["final_eval_return"] == pytest.approx(7.93) for s in mb)
    assert sum(s["steps_to_optimal"] for s in mf) >= 4 * sum(s["steps_to_optimal"] for s in mb)


def test_mb_maxq_handles_the_rainy_taxi():
    h = load_hierarchy(
        HIERARCHIES / "taxi5x5_rel.yaml",
        [
            "simulator.params.rainy=true",
            "defaults.learner=mb_maxq",
            "training.steps=8000",
            "training.eval_every_steps=0",
            "training.eval_repeats=3",
        ],
    )
    res = train_run(h.path, [], results_dir=None, hierarchy=h)
    assert res["summary"]["final_eval_return"] > h.simulator.optimal_return() - 1.5


def test_boltzmann_exploration_with_per_node_cooling_learns_the_optimum():
    """Dietterich's settings: T0 = 50, cooled after each episode at a rate of each node's own."""
    cooling = {"Root": 0.9074, "Get": 0.9526, "Put": 0.9526, "Navigate": 0.9879}
    overrides = [
        "defaults.params.exploration=boltzmann",
        "defaults.params.temperature=50",
        "training.steps=60000",
        "training.stop_at_optimal=true",
        "training.eval_every_steps=2000",
    ]
    overrides += [f"tasks.{task}.learner.params.cooling={rate}" for task, rate in cooling.items()]
    res = train_run(HIERARCHIES / "taxi5x5.yaml", overrides, results_dir=None)
    assert res["summary"]["final_eval_return"] == pytest.approx(7.93)
    temps = {n: res["hierarchy"].nodes[n].learner.explore.temperature for n in cooling}
    assert temps["Root"] < temps["Navigate"] < 50  # each node cooled at its own rate
