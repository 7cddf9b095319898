"""RAR (average-reward MAXQ) learns the taxi; its gains are the reward rates they claim to be."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import HIERARCHIES
from hrlkit.job import train_run
from hrlkit.loader import load_hierarchy
from hrlkit.plugins.taxi.taxi import Taxi

RAR = ["defaults.learner=rar_shared_gain", "training.stop_at_optimal=true", "training.eval_every_steps=500"]


def test_rar_learns_the_optimal_taxi_policy():
    res = train_run(HIERARCHIES / "taxi5x5.yaml", RAR + ["training.steps=60000"], results_dir=None)
    s = res["summary"]
    assert s["final_eval_return"] == pytest.approx(s["optimal_return"])  # 7.93 on all 300 starts
    root = res["hierarchy"].root.learner
    # The root's gain is the reward per step of whole deliveries: the optimal policy earns 7.93 over
    # 13.07 steps (0.607). Measured on the executions in which nothing explored, it runs high: those
    # are the shorter ones (0.51-0.81 over 8 seeds).
    assert 0.45 < root.rho < 0.85


def test_per_task_gains_are_the_reward_rates_of_completed_executions():
    res = train_run(
        HIERARCHIES / "taxi5x5.yaml",
        ["defaults.learner=rar", "defaults.params.gain=task", "training.steps=20000", "training.eval_every_steps=0"],
        results_dir=None,
    )
    nodes = res["hierarchy"].nodes
    # Every step of Navigate costs -1: its gain is exactly that, and then every route looks the same
    # to it (the documented limitation of per-task gains).
    assert nodes["Navigate"].learner.rho == pytest.approx(-1.0)
    # Put's executions end with the +20 delivery, Get's with a -1 pickup: Put earns more per step.
    assert nodes["Put"].learner.rho > nodes["Get"].learner.rho


def test_rar_checkpoint_round_trip_keeps_the_gains():
    res = train_run(
        HIERARCHIES / "taxi5x5.yaml",
        ["defaults.learner=rar", "training.steps=3000", "training.eval_every_steps=0"],
        results_dir=None,
    )
    h = res["hierarchy"]
    fresh = load_hierarchy(HIERARCHIES / "taxi5x5.yaml", ["defaults.learner=rar"])
    for name, node in h.nodes.items():
        if node.learner is not None:
            fresh.nodes[name].learner.load_state_dict(node.learner.state_dict())
    assert fresh.root.learner.rho == h.root.learner.rho
    assert fresh.nodes["Get"].learner.C == h.nodes["Get"].learner.C


def test_continuing_taxi_brings_a_new_passenger_after_each_delivery():
    h = load_hierarchy(HIERARCHIES / "taxi5x5.yaml", ["simulator.params.continuing=true"])
    sim = h.simulator
    rng = np.random.default_rng(0)
    sim.reset(rng, (0, 0, 4, 0))  # passenger in the taxi, destination R, taxi on R
    state, reward, done, _ = sim.step(5)  # Putdown
    assert reward == 20.0 and not done
    assert state[:2] == (0, 0) and state[2] != 0 and state[2] != state[3] and state[2] < 4
    assert not sim.deterministic and sim.optimal_return() is None


def test_continuing_taxi_has_an_exact_optimal_gain():
    # Relative value iteration on the model: 6 points over 15 steps per delivery on shortest routes.
    assert Taxi(continuing=True).optimal_gain() == pytest.approx(0.4, abs=1e-9)
    assert Taxi().optimal_gain() is None


def test_rar_learns_the_continuing_taxi():
    res = train_run(
        HIERARCHIES / "taxi5x5.yaml",
        RAR + ["simulator.params.continuing=true", "training.steps=30000", "training.eval_every_steps=1000"],
        results_dir=None,
    )
    s = res["summary"]
    assert s["optimal_gain"] == pytest.approx(0.4)
    # The evaluation is the greedy reward per step of 10 rollouts of 2,000 steps from random starts:
    # within 5 % of the optimal gain (a rollout that loops anywhere would cost it 10 %).
    assert s["steps_to_optimal"] is not None
    assert s["final_eval_return"] >= 0.95 * s["optimal_gain"]
    assert 0.0 < res["hierarchy"].root.learner.rho < 1.0


def test_rar_as_published_reaches_the_continuing_taxis_optimal_gain_exactly():
    """A gain per task, Navigate's arrival reward counted in its gain (so that its gain ranks routes): the greedy
    policy's gain, computed on the model, is the optimum 0.400 itself."""
    res = train_run(
        HIERARCHIES / "taxi5x5.yaml",
        [
            "defaults.learner=rar",
            "simulator.params.continuing=true",
            "tasks.Navigate.rewards=[{when: taxi_at == T, value: 10}]",
            "training.steps=80000",
            "training.eval_every_steps=8000",
        ],
        results_dir=None,
    )
    s = res["summary"]
    assert s["final_eval_exact"] and s["final_eval_return"] == pytest.approx(0.4, abs=1e-9)
    nav = res["hierarchy"].nodes["Navigate"].learner
    # Its gain is (arrival reward − steps) / steps of its greedy routes: above −1 (every step's reward).
    assert nav.gain_scope == "task" and -1.0 < nav.rho < 10.0


def test_without_an_arrival_reward_a_gain_per_task_cannot_rank_routes():
    res = train_run(
        HIERARCHIES / "taxi5x5.yaml",
        ["defaults.learner=rar", "simulator.params.continuing=true", "training.steps=20000"],
        results_dir=None,
    )
    assert res["hierarchy"].nodes["Navigate"].learner.rho == pytest.approx(-1.0)
    assert res["summary"]["final_eval_return"] < 0.9 * 0.4


def test_the_average_reward_experiment_reports_both_forms(tmp_path, capsys):
    """From the command line, its own settings by --set (steps, eval_every): one seed of 6,000 steps."""
    import json

    from hrlkit.cli import main
    from hrlkit.plugins.experiments import average_reward

    argv = ["experiment", "average-reward", "--seeds", "1", "--jobs", "1", "--sim", "taxi", "--results-dir"]
    assert main(argv + [str(tmp_path), "--set", "steps=6000", "--set", "eval_every=3000"]) == 0
    out = json.loads(capsys.readouterr().out.rsplit("results:", 1)[0])
    assert set(out) == {"taxi"}  # --sim taxi: the hop taxi's rows are not run
    assert set(out["taxi"]["methods"]) == set(average_reward.METHODS)
    assert out["taxi"]["optimal gain"] == pytest.approx(0.4)
    summary = json.loads((tmp_path / "average-reward" / "summary.json").read_text())
    assert summary["taxi"]["steps"] == 6000
    assert (tmp_path / "average-reward" / "gain_vs_steps_taxi.png").is_file()
    assert main(argv + [str(tmp_path / "x"), "--set", "step=6000"]) == 2
    err = capsys.readouterr().err
    assert "experiment 'average-reward' has no setting 'step' (did you mean 'steps'" in err and err.count("\n") == 1


def test_the_average_reward_experiments_budget_is_its_steps_on_both_worlds():
    """vancouver_hop.yaml's 400 episodes of 1,000 steps once cut a 1,000,000-step run at 400,000, silently."""
    from hrlkit.loader import load_hierarchy
    from hrlkit.plugins.experiments import average_reward

    for file in (average_reward.FILE, average_reward.HOP_FILE):
        h = load_hierarchy(file, average_reward.budget(1_000_000, 200_000))
        assert h.simulator.continuing and h.training["steps"] == 1_000_000
        assert h.training.get("episodes") is None  # the steps alone end a run
