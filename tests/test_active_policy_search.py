"""The active_policy_search learner: trains a controller's weights through a hierarchy file."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from hrlkit.errors import ConfigError
from hrlkit.job import train_run
from hrlkit.loader import load_hierarchy
from hrlkit.plugins.car import load_weights
from hrlkit.registry import build_registry
from hrlkit.training import Trainer, evaluate

sys.path.insert(0, str(Path(__file__).resolve().parent))
import kinds_plugin  # noqa: E402  (the test-only linecar simulator)

from conftest import HIERARCHIES  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

# A car on a line must drive from x = 5 to x >= 40 and stop there; -0.1 per step.
# The policy is the generic linear_tanh (2 inputs + bias = 3 weights): the learner
# knows nothing about cars, and this simulator has no vectorised path.
LINECAR = """
format_version: 1
name: park_at_40
simulator: {name: linecar, params: {max_steps: 120}}
training: {seed: SEED}
tasks:
  Go:
    behaviour:
      name: controller
      params: {policy: linear_tanh, inputs: ["x - 45", "v"], weights: [0, 0, 0]}
    children: [Drive]
    termination: x >= 44 and x <= 46 and stopped
    learner:
      name: active_policy_search
      params: {max_evals: MAXEVALS, n_init: 6, direct_maxfun: 200, polish: 1}
  Drive: {action: Drive}
"""

# A small parking lot (3 headings, 60 m legs) so that a search takes seconds.
SMALL_LOT = """
format_version: 1
name: small_lot
simulator:
  name: parking_lot
  params: {car: race, episodes: 3, leg_length: 60, max_time: 25}
training: {seed: 3}
tasks:
  Follow:
    behaviour:
      name: controller
      params: {policy: follow, inputs: [Y_err, Omega_err, V_y, V_err]}
    children: [Drive]
    termination: "false"
    learner:
      name: active_policy_search
      params: {max_evals: MAXEVALS, n_init: 6, direct_maxfun: 300, polish: 2, save_weights: saved/w.json}
  Drive: {action: Drive}
"""


def _write(tmp_path, text, name="h.yaml", **subs):
    for key, value in subs.items():
        text = text.replace(key.upper(), str(value))
    path = tmp_path / name
    path.write_text(text)
    return path


def _linecar(tmp_path, seed=0, max_evals=16):
    path = _write(tmp_path, LINECAR, seed=seed, maxevals=max_evals)
    return load_hierarchy(path, registry=build_registry([kinds_plugin]))


def test_learns_to_park_a_car_with_a_generic_policy(tmp_path):
    h = _linecar(tmp_path, seed=1)
    untrained = evaluate(h, h.training)["mean_return"]  # weights 0: the car never moves
    assert untrained == pytest.approx(-12.0)
    rows = []
    trainer = Trainer(h, on_row=rows.append)
    trainer.train()
    summary = trainer.summary()
    final = summary["final_evaluation"]
    assert summary["search"]["evaluations"] == 16 and len(rows) == 16
    best_of_design = max(r["return"] for r in rows[:6])  # the 6 Latin-hypercube points
    # The guided search parks between 44 and 46 m in under 30 steps, better than any design point.
    assert final["mean_return"] > best_of_design and final["steps"] < 30
    assert final["mean_return"] == pytest.approx(summary["search"]["best_value"])
    # The policy in the task is the best one found.
    assert h.nodes["Go"].behaviour.policy.W.ravel().tolist() == pytest.approx(summary["search"]["best_weights"])


def test_resume_continues_the_same_sequence(tmp_path):
    def values_of(trainer):
        rows = []
        trainer.on_row = rows.append
        trainer.train()
        return [r["return"] for r in rows]

    whole = values_of(Trainer(_linecar(tmp_path, seed=4, max_evals=8)))
    h = _linecar(tmp_path, seed=4, max_evals=8)
    first = Trainer(h, settings={**h.training, "episodes": 7})  # stop after 7 evaluations (1 episode each)
    part1 = values_of(first)
    state = json.loads(json.dumps(first.state_dict()))  # a checkpoint is plain data
    resumed = Trainer(_linecar(tmp_path, seed=4, max_evals=8))
    resumed.load_state_dict(state)
    part2 = values_of(resumed)
    assert len(part1) == 7 and part1 + part2 == whole


def test_vectorised_evaluation_equals_the_executor_and_weights_are_saved(tmp_path):
    path = _write(tmp_path, SMALL_LOT, maxevals=9)
    result = train_run(path, results_dir=tmp_path / "runs", plots=False)
    s = result["summary"]
    # The search evaluated batches in one vectorised run; the final evaluation runs the
    # best weights through the executor, episode by episode: the same number.
    assert s["final_evaluation"]["mean_return"] == pytest.approx(s["search"]["best_value"], rel=1e-9)
    assert s["evaluations"] == 9 and s["episodes"] == 27
    assert set(s["final_evaluation"]["report"]) >= {"completed_round_trips", "mean_abs_y_err_m", "goal_met"}
    assert "goal_met" in s
    from hrlkit.plugins.car.follow import load_weights

    saved = load_weights(tmp_path / "saved" / "w.json", car="race")
    in_run = load_weights(result["run_dir"] / "weights.json")
    assert saved.weights.tolist() == in_run.weights.tolist() == s["search"]["best_weights"]
    assert saved.value == s["search"]["best_value"]


def test_trained_weights_load_into_another_hierarchy_and_reproduce_their_value(tmp_path):
    """The shipped race weights, loaded by a plain controller task, give their recorded value."""
    from hrlkit.plugins.car.follow import load_weights

    weights = ROOT / "hierarchies" / "weights" / "follow_race.json"
    stored = load_weights(weights, car="race")
    text = SMALL_LOT.replace("params: {car: race, episodes: 3, leg_length: 60, max_time: 25}", "params: {car: race}")
    text = text.replace(
        "inputs: [Y_err, Omega_err, V_y, V_err]}", f"inputs: [Y_err, Omega_err, V_y, V_err], weights: {weights}}}"
    )
    text = text.replace(
        "    learner:\n      name: active_policy_search\n"
        "      params: {max_evals: MAXEVALS, n_init: 6, direct_maxfun: 300, polish: 2, "
        "save_weights: saved/w.json}\n",
        "",
    )
    h = load_hierarchy(_write(tmp_path, text))
    sim = h.simulator
    sim.begin_report()
    res = evaluate(h, h.training)
    assert res["episodes"] == 10 and res["mean_return"] == pytest.approx(stored.value, abs=1e-9)
    assert sim.report()["goal_met"]


def test_bad_settings_are_reported_with_their_line(tmp_path):
    text = SMALL_LOT.replace("n_init: 6", "kernel: rbf, n_init: 6")
    with pytest.raises(ConfigError) as err:
        load_hierarchy(_write(tmp_path, text, maxevals=5))
    assert "h.yaml:17:" in str(err.value) and "kernel" in str(err.value) and "rbf" in str(err.value)
    composite = LINECAR.replace(
        "    behaviour:\n      name: controller\n      params: {policy: linear_tanh, "
        'inputs: ["x - 45", "v"], weights: [0, 0, 0]}\n    children: [Drive]',
        "    children: [Drive]",
    )
    with pytest.raises(ConfigError) as err:
        load_hierarchy(_write(tmp_path, composite, seed=0, maxevals=5), registry=build_registry([kinds_plugin]))
    assert "h.yaml:11:" in str(err.value) and "hard-coded task" in str(err.value) and "composite" in str(err.value)


def test_cli_run_trains_with_a_summary(tmp_path, cli):
    path = _write(tmp_path, SMALL_LOT, maxevals=4)
    out = cli("run", str(path), "--results-dir", str(tmp_path / "runs"), "--quiet", "--json")
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert summary["search"]["evaluations"] == 4 and summary["episodes"] == 12  # the design is cut to the budget
    assert (tmp_path / "runs" / "small_lot-seed3" / "weights.json").exists()
    assert np.isfinite(summary["final_eval_return"])


def test_warm_start_weights_are_evaluated_first(tmp_path):
    text = LINECAR.replace("n_init: 6,", "n_init: 1, warm_start: [[-0.9, -0.9, 0.3], w.json],")
    (tmp_path / "w.json").write_text(json.dumps({"weights": [-0.5, -1.0, 0.2]}))
    h = load_hierarchy(_write(tmp_path, text, seed=0, maxevals=3), registry=build_registry([kinds_plugin]))
    rows = []
    Trainer(h, on_row=rows.append).train()
    first = [r["return"] for r in rows[:2]]
    for i, w in enumerate(([-0.9, -0.9, 0.3], [-0.5, -1.0, 0.2])):
        h.nodes["Go"].learner.install(w)
        assert first[i] == evaluate(h, h.training)["mean_return"]
    assert len(rows) == 3


@pytest.mark.slow
@pytest.mark.parametrize("car", ["race", "buggy"])
def test_pybullet_weights_reproduce_their_value_and_meet_the_goal(car):
    """The weights trained on pybullet (hierarchies/weights/*_pybullet.json), re-evaluated there."""
    from hrlkit.plugins.car.follow import load_weights
    from hrlkit.plugins.car.parking_lot import evaluate as lot_evaluate

    stored = load_weights(ROOT / "hierarchies" / "weights" / f"follow_{car}_pybullet.json", car=car)
    assert stored.sim == "pybullet"
    res = lot_evaluate(stored.weights, car, sim="pybullet", workers=2, record=False)
    assert res.value == pytest.approx(stored.value, abs=1e-9) and res.meets_goal()


def test_lockstep_episodes_are_the_executor_s_episodes():
    """The batched path of black-box learners runs the hierarchy as the executor does, episode by episode."""
    from hrlkit.executor import Executor, lockstep_callbacks

    h = load_hierarchy(HIERARCHIES / "follow_race.yaml", ["simulator.params.episodes=4"])
    sim, behaviour, starts = h.simulator, h.root.behaviour, h.simulator.start_states()
    W = np.vstack(
        [
            np.random.default_rng(3).uniform(-1.0, 1.0, (2, 15)),
            load_weights(HIERARCHIES / "weights" / "follow_race.json").weights,
        ]
    )  # two random, one trained
    act, stop = lockstep_callbacks(h, behaviour.make_policy(np.repeat(W, len(starts), axis=0)), len(W) * len(starts))
    batch = sim.run_batch(starts * len(W), act, stop)
    executor = Executor(h)
    for i, w in enumerate(W):
        behaviour.set_weights(list(w))
        for j, start in enumerate(starts):
            one = executor.run_episode(np.random.default_rng(0), learn=False, start=start)
            lockstep = batch[i * len(starts) + j]
            assert one.steps == lockstep["steps"] and one.terminated == lockstep["terminated"]
            assert one.ret == pytest.approx(lockstep["return"], rel=1e-12, abs=1e-9)
    assert {r["steps"] for r in batch[:8]} != {r["steps"] for r in batch[8:]}  # the weights drove differently
