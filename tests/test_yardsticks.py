"""Honest yardsticks: exact evaluation on a known model, checked Gymnasium models, optima within a
time limit, optima over the evaluated starts, a child that ends when its goal changes, and warnings."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from conftest import HIERARCHIES
from hrlkit.exact import evaluate_exactly, horizon_moments, optimal_values
from hrlkit.executor import terminations
from hrlkit.job import train_run
from hrlkit.loader import load_hierarchy
from hrlkit.plugins.taxi.taxi import Taxi
from hrlkit.training import Trainer, evaluate

TAXI = HIERARCHIES / "taxi5x5.yaml"


def _trained(file, overrides):
    h = load_hierarchy(file, overrides)
    Trainer(h).train()
    return h


# -- exact evaluation -----------------------------------------------------------------------
def test_exact_evaluation_equals_the_rollouts_of_a_deterministic_taxi():
    h = _trained(TAXI, ["training.steps=8000", "training.eval_every_steps=0"])
    exact = evaluate(h, h.training)
    rolled = evaluate(h, {**h.training, "eval_exact": False})
    assert exact["exact"] and not rolled.get("exact")
    assert exact["mean_return"] == pytest.approx(rolled["mean_return"], abs=1e-9)
    assert exact["completed"] == pytest.approx(rolled["completed"], abs=1e-9)


def test_exact_evaluation_agrees_with_many_rollouts_on_the_rainy_taxi():
    h = _trained(TAXI, ["simulator.params.rainy=true", "training.steps=15000", "training.eval_every_steps=0"])
    exact = evaluate(h, h.training)
    rolled = evaluate(h, {**h.training, "eval_exact": False, "eval_repeats": 6})
    se = rolled["std_return"] / np.sqrt(rolled["episodes"])
    assert abs(exact["mean_return"] - rolled["mean_return"]) < 4.0 * se + 1e-9, (exact, rolled, se)
    # The spread of one episode's return, from the second moment, matches the rollouts' to a few per cent.
    assert exact["std_return"] == pytest.approx(rolled["std_return"], rel=0.15)


def test_a_policy_with_per_call_memory_is_evaluated_by_rollouts():
    # V_Nav counts the visits of its call: its greedy choice is not a function of (state, stack).
    from hrlkit.exact import policy_is_markov

    h = load_hierarchy(HIERARCHIES / "vancouver_hop.yaml", ["tasks.Navigate.learner=vnav"])
    assert not policy_is_markov(h)
    assert policy_is_markov(load_hierarchy(TAXI))


# -- optima of Gymnasium envs -------------------------------------------------------------
gym = pytest.importorskip("gymnasium")


def _gym(env_id, **kwargs):
    from hrlkit.plugins.gymnasium import GymnasiumSimulator

    return GymnasiumSimulator(env_id, **kwargs)


def test_the_rainy_gymnasium_taxi_optimum_equals_an_independent_value_iteration():
    sim = _gym("Taxi-v4", make_kwargs={"is_rainy": True}, decode="decode")
    assert sim.model() is not None and not sim.notes() and not sim.deterministic
    ours = Taxi(rainy=True).optimal_return()  # our own taxi's dynamics, solved by its own code
    assert sim.optimal_return() == pytest.approx(ours, abs=1e-6)
    # And per start, against a plain dict value iteration on the env's published P.
    P, V = sim.raw.P, np.zeros(500)
    for _ in range(200):
        V = np.array([max(sum(p * (r + (0.0 if d else V[s2])) for p, s2, r, d in P[s][a]) for a in P[s]) for s in P])
    start = sim.start_states()[17]
    assert sim.optimal_return_from(start) == pytest.approx(V[sim._index_of(start)], abs=1e-6)


def test_an_env_whose_step_leaves_its_published_model_gets_no_optimum():
    sim = _gym("Taxi-v4", make_kwargs={"fickle_passenger": True}, decode="decode")
    assert sim.model() is None and sim.optimal_return() is None and sim.optimal_return_from((0, 0, 0, 1)) is None
    assert not sim.deterministic  # its P has one outcome per move; step() does not follow it
    (note,) = sim.notes()
    assert "P does not list" in note and "no exact optimum is known" in note


def test_frozenlake_optima_are_within_its_time_limit():
    plain = _gym("FrozenLake8x8-v1", make_kwargs={"is_slippery": True})
    timed = _gym("FrozenLake8x8-v1", make_kwargs={"is_slippery": True}, time_feature=True)
    assert plain.max_steps == 200 and [v.name for v in timed.variables] == ["obs", "steps_left"]
    forever = optimal_values(plain.model(), None)[0]
    assert forever > 0.9999  # without the limit the goal is reached almost surely
    assert timed.optimal_return() == pytest.approx(0.91322015, abs=1e-6)  # knowing the steps left
    # A policy of the square alone is held to what such a policy reaches (at least 0.8857), and told why.
    assert plain.optimal_return() == pytest.approx(0.88565392, abs=1e-6)
    (note,) = plain.notes()
    assert "0.91322" in note and "0.885654" in note and "time_feature" in note


def test_a_frozenlake_run_reaches_its_yardstick_and_stops_there():
    out = train_run(HIERARCHIES / "frozenlake8x8.yaml", results_dir=None)
    s = out["summary"]
    assert s["steps_to_optimal"] is not None and s["primitive_steps"] < 200_000  # stop_at_optimal stopped it
    assert s["final_eval_return"] >= s["optimal_return"] - 1e-6
    assert s["final_eval_exact"] and s["warnings"] == [] and "time_feature" in s["notes"][0]


# -- a child ends when its parent's goal for it changes ---------------------------------------
def test_navigate_ends_when_the_destination_it_was_bound_to_changes():
    h = load_hierarchy(TAXI, ["simulator.params.fickle=true"])
    root, put, nav = h.nodes["Root"], h.nodes["Put"], h.nodes["Navigate"]
    stack = [(root, ()), (put, ()), (nav, (1,))]  # driving to the destination stand G (1)
    assert terminations(stack, h.augment((2, 2, 4, 1))) == [False, False, False]
    assert terminations(stack, h.augment((2, 2, 4, 3))) == [False, False, True]  # the passenger now wants B
    # A delivered passenger ends Root; what Put would bind then is not asked.
    assert terminations(stack, h.augment((0, 4, 1, 1)))[0]


def test_the_fickle_taxi_learns_its_true_optimum():
    h = load_hierarchy(TAXI, ["simulator.params.fickle=true", "training.steps=60000", "training.stop_at_optimal=true"])
    t = Trainer(h)
    t.train()
    assert t.optimal == pytest.approx(8.38, abs=1e-9)  # value iteration over (state, hidden flag)
    assert t.progress.steps_to_optimal is not None
    exact = evaluate(h, h.training)
    assert exact["exact"] and exact["mean_return"] == pytest.approx(8.38, abs=1e-9)


# -- the optimum of the evaluated starts, and warnings -----------------------------------------
def test_steps_to_optimal_compares_with_the_optimum_of_the_sampled_starts(tmp_path):
    from hrlkit.plugins.city import write_city

    city = tmp_path / "small.yaml"
    write_city(city, blocks=(3, 2), block_length=(90.0, 110.0), oneway_fraction=0.5, stands=4, seed=2)
    over = [
        f"simulator.params.map_file={city}",
        "defaults.learner=mb_maxq",
        "tasks.Navigate.learner=mb_maxq",
        "training.episodes=400",
        "training.eval_episodes=12",
        "training.eval_every_steps=500",
        "training.stop_at_optimal=true",
    ]
    s = train_run(HIERARCHIES / "vancouver_hop.yaml", over, results_dir=None)["summary"]
    h = load_hierarchy(HIERARCHIES / "vancouver_hop.yaml", over)
    sim, rng = h.simulator, np.random.default_rng(12345)
    sampled = float(np.mean([sim.optimal_return_from(sim.reset(rng)) for _ in range(12)]))
    assert s["optimal_return_of_eval"] == pytest.approx(sampled)
    assert s["optimal_return_of_eval"] != pytest.approx(s["optimal_return"])  # 12 starts are not all of them
    assert s["steps_to_optimal"] is not None and s["final_eval_return"] == pytest.approx(sampled)


def test_a_run_that_loops_says_so_in_its_last_lines_and_its_summary(capsys, tmp_path):
    from hrlkit.cli import main

    rc = main(["run", str(TAXI), "--results-dir", str(tmp_path), "--run-id", "loop", "--quiet",
               "--set", "training.steps=300", "--set", "training.eval_every_steps=0"])  # fmt: skip
    assert rc == 0
    out = capsys.readouterr().out.splitlines()
    summary = json.loads((tmp_path / "loop" / "summary.json").read_text())
    loop, short = summary["warnings"]
    assert "start states the greedy policy may run into the step limit" in loop and "looping in Root > " in loop
    assert "falls short of the optimum 7.93" in short
    assert out[-2:] == [f"warning: {loop}", f"warning: {short}"]
    # metrics.csv says how much of the evaluation ended by itself (exact: the probability), beside its return.
    with open(tmp_path / "loop" / "metrics.csv") as fh:
        last = list(csv.DictReader(fh))[-1]
    assert 0.0 <= float(last["eval_completed"]) < 1.0 and float(last["eval_return"]) == summary["final_eval_return"]


def test_a_policy_at_the_optimum_gets_no_warning():
    h = load_hierarchy(TAXI, ["training.steps=60000", "training.stop_at_optimal=true"])
    t = Trainer(h)
    t.train()
    assert t.progress.steps_to_optimal is not None and t.summary()["warnings"] == []


def test_exact_evaluation_reports_the_chance_of_running_into_the_limit():
    h = load_hierarchy(TAXI)  # untrained: argmax picks the first child everywhere
    out = evaluate_exactly(h, h.simulator.model(), 200)
    assert out["p_completed"] < 0.5 and out["cut"] and 0.0 < out["cut"][0]["chance"] <= 1.0


def test_a_frozenlake_run_that_knows_the_time_left_plans_in_time_and_stops_at_the_200_step_optimum():
    out = train_run(HIERARCHIES / "frozenlake8x8_timed.yaml", results_dir=None)
    s = out["summary"]
    assert s["optimal_return"] == pytest.approx(0.91322015, abs=1e-6)  # the finite-horizon optimum
    assert s["final_eval_exact"] and s["steps_to_optimal"] is not None and s["primitive_steps"] < 200_000
    assert s["final_eval_return"] >= s["optimal_return"] - 4.5e-3  # 0.5 %: beyond 0.8857, a clock-blind policy's best
    root = out["hierarchy"].nodes["Root"].learner
    assert root.clock() == 1  # steps_left: one model entry per (square, move), values per (square, steps left)
    assert {key[0] for key in root.n} <= {(obs, -1) for obs in range(64)}


def test_planning_in_time_needs_a_clock_no_task_below_chooses_by():
    plain = load_hierarchy(HIERARCHIES / "frozenlake8x8_timed.yaml", ["defaults.params.plan_in_time=false"])
    assert plain.nodes["Root"].learner.clock() is None
    blind = load_hierarchy(HIERARCHIES / "frozenlake8x8_timed.yaml", ["tasks.Root.abstraction=[obs]"])
    assert blind.nodes["Root"].learner.clock() is None  # its abstraction does not keep the clock


@pytest.mark.parametrize("seed", range(5))
def test_the_deterministic_horizon_recursion_is_the_sparse_one_bit_for_bit(seed):
    """One outcome per configuration (loops, ends, chains of any length): gathers give the sparse products' numbers."""
    rng = np.random.default_rng(seed)
    n = 200
    nxt = rng.integers(-1, n, size=n)  # -1: the episode ends there; loops arise by themselves
    edges = [[(1.0, int(k), float(rng.choice([-1.0, -10.0, 20.0, 0.5])))] for k in nxt]
    for horizon in (1, 7, 200):
        fast = horizon_moments(edges, horizon)
        ref = horizon_moments(edges, horizon, sparse_only=True)
        for a, b in zip(fast, ref):
            assert np.array_equal(a, b)
    assert (horizon_moments(edges, 200)[2] > 0).any()  # some configurations loop: the horizon matters


def test_the_early_return_of_one_pass_is_a_shorter_horizon():
    """first_at gives E[G] within that many steps from the same pass: the numbers of a pass that stops there."""
    rng = np.random.default_rng(7)
    n = 120
    chains = [
        [[(1.0, int(k), float(rng.choice([-1.0, 20.0])))] for k in rng.integers(-1, n, size=n)],  # deterministic
        [[(0.5, int(rng.integers(-1, n)), -1.0), (0.5, int(rng.integers(-1, n)), 3.0)] for _ in range(n)],
    ]
    for edges in chains:
        for horizon, first in ((200, 100), (9, 4), (1, 0)):
            early = horizon_moments(edges, horizon, first_at=first)[4]
            assert np.array_equal(early, horizon_moments(edges, first)[0] if first else np.zeros(n))
