"""`hrlkit export` and hrlkit.runtime: the exported policy acts as the greedy policy of training (issue 15, 2)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import hrlkit
from conftest import ROOT
from hrlkit.cli import main
from hrlkit.export import export_policy
from hrlkit.runtime import ExportedPolicy

TAXI_STATES = [(r, c, p, d) for r in range(5) for c in range(5) for p in range(5) for d in range(4) if p != d]


def _exported(run) -> ExportedPolicy:
    return ExportedPolicy(json.loads(json.dumps(export_policy(run.hierarchy))))  # through JSON, as a game reads it


def _same_first_decisions(run, states) -> None:
    ours, theirs = run.policy, _exported(run)
    for s in states:
        ours.reset()
        theirs.reset()
        assert [(d.task, d.params, d.action) for d in ours.act(s)] == [(t, p, a) for t, p, a, _ in theirs.act(s)], s


def _args(args) -> tuple | None:
    return None if args is None else tuple(args)


def _same_episodes(run, episodes: int, seed: int = 0) -> int:
    """Play whole episodes with the runtime's actions; at every step both policies decide the same, arguments too."""
    sim, ours, theirs = run.hierarchy.simulator, run.policy, _exported(run)
    rng = np.random.default_rng(seed)
    steps = 0
    for _ in range(episodes):
        s = sim.reset(rng)
        ours.reset()
        theirs.reset()
        for _ in range(sim.max_steps):
            a, b = ours.act(s), theirs.act(s)
            assert [(d.task, d.params, d.action, _args(d.args)) for d in a] == [
                (t, p, x, _args(y)) for t, p, x, y in b
            ], s
            if not b:
                break
            s, _, done, _ = sim.step(b[-1][2], b[-1][3])
            steps += 1
            if done:
                break
    return steps


@pytest.mark.parametrize("learner", ["maxq_q", "mb_maxq"])
@pytest.mark.parametrize("steps", [400, 4000])
def test_every_state_of_the_taxi_gets_the_same_decisions(learner, steps):
    # Half-trained policies too: their ties, untried children and loops must come out the same.
    run = hrlkit.train("taxi5x5", defaults__learner=learner, training__steps=steps, seed=1)
    _same_first_decisions(run, TAXI_STATES)


def test_whole_episodes_match_on_the_fickle_and_rainy_taxis():
    # The fickle passenger ends Navigate by its rebound binding; the rainy one slips.
    fickle = hrlkit.train("taxi5x5", simulator__params__fickle=True, training__steps=6000, seed=0)
    assert _same_episodes(fickle, 60) > 300
    rainy = hrlkit.train("taxi5x5", defaults__learner="mb_maxq", simulator__params__rainy=True, training__steps=3000)
    assert _same_episodes(rainy, 60, seed=3) > 300


def test_flat_q_and_waypoints_on_gymnasium(tmp_path):
    flat = hrlkit.train("taxi_gym_flat", training__steps=20000, seed=0)
    _same_first_decisions(flat, [flat.hierarchy.simulator.decoder(i) for i in range(500)])
    assert main(["init", "gym-waypoints", str(tmp_path / "w"), "--name", "lake"]) == 0
    waypoints = hrlkit.train(str(tmp_path / "w" / "lake.yaml"), training__steps=20000, seed=0)
    _same_first_decisions(waypoints, [(i,) for i in range(64)])
    assert _same_episodes(waypoints, 20) > 0


def test_export_writes_the_file_and_refuses_what_it_cannot_carry(tmp_path, capsys):
    hrlkit.train("taxi5x5", training__steps=2000, results_dir=tmp_path, run_id="t", plots=False)
    assert main(["export", str(tmp_path / "t"), "--out", str(tmp_path / "taxi.json")]) == 0
    assert capsys.readouterr().out == f"wrote {tmp_path / 'taxi.json'}\n"
    document = json.loads((tmp_path / "taxi.json").read_text())
    assert document["format"] == "hrlkit-exported-policy" and document["root"] == "Root"
    hrlkit.train("taxi5x5", defaults__learner="rar", training__steps=500, results_dir=tmp_path, run_id="rar")
    assert main(["export", str(tmp_path / "rar")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "task 'Root''s learner 'rar' has no exported form yet" in err


def test_the_vancouver_taxis_export_v_nav_follow_and_park():
    """Tabulated stand_node() and adjacent nodes, V_Nav's values, the Follow controller and Park, on both taxis.

    Every decision of 20 greedy episodes (thousands of states, the car's continuous ones on the driving
    taxi) is the same, steer and throttle to the last bit.
    """
    drive = hrlkit.train("vancouver", training__episodes=40, seed=0)
    assert _same_episodes(drive, 20) > 1000
    document = export_policy(drive.hierarchy)
    assert document["functions"]["stand_node"]["default"] == 0
    assert {document["tasks"][t]["behaviour"]["kind"] for t in ("Follow", "Park")} == {"follow_edge", "constant"}
    hop = hrlkit.train("vancouver_hop", training__episodes=30, seed=0)
    assert _same_episodes(hop, 20, seed=1) > 100


def test_the_runtime_needs_nothing_but_the_standard_library(tmp_path):
    """Copied alone into a folder, with no hrlkit and no numpy importable, it plays the exported taxi."""
    run = hrlkit.train("taxi5x5", defaults__learner="mb_maxq", training__steps=3000, seed=0)
    (tmp_path / "policy.json").write_text(json.dumps(export_policy(run.hierarchy)))
    (tmp_path / "runtime.py").write_text((ROOT / "core" / "runtime.py").read_text())
    script = (
        "import sys; sys.modules['numpy'] = None; sys.modules['hrlkit'] = None\n"
        "from runtime import ExportedPolicy\n"
        "p = ExportedPolicy.load('policy.json'); p.reset()\n"
        "print(p.act((4, 4, 0, 1)))\n"
    )
    out = subprocess.run([sys.executable, "-S", "-c", script], cwd=tmp_path, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    run.policy.reset()
    expected = [(d.task, d.params, d.action, d.args) for d in run.policy.act((4, 4, 0, 1))]
    assert out.stdout.strip() == str(expected)


def test_a_policy_planned_in_time_exports_with_its_clock():
    # Model keys leave steps_left out (-1 there): the runtime must find what was tried the same way.
    run = hrlkit.train("frozenlake8x8_timed", training__steps=3000, seed=2)
    _same_first_decisions(run, [(obs, left) for obs in range(64) for left in range(1, 201)])
