"""Numerical faults: a simulator that returns NaN or explodes ends the episode with a clear error,
and the learners' tables are left exactly as they were before that episode."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import faulty_plugin
import pytest

from conftest import HIERARCHIES, ROOT
from hrlkit.errors import SimulationError
from hrlkit.loader import load_hierarchy
from hrlkit.registry import build_registry
from hrlkit.training import Trainer

FAULT_EPISODE = 20


@pytest.fixture(scope="module")
def registry():
    return build_registry([faulty_plugin])


def _hierarchy(
    registry,
    file="taxi5x5.yaml",
    learner=None,
    fault="nan_reward",
    episode=FAULT_EPISODE,
    step=7,
    episodes=FAULT_EPISODE + 10,
):
    overrides = [
        "simulator.name=faulty_taxi",
        f"simulator.params.fault={fault}",
        f"simulator.params.fault_episode={episode}",
        f"simulator.params.fault_step={step}",
        f"training.episodes={episodes}",
        "training.eval_every_steps=0",
        "training.steps=1000000",
    ]
    if learner is not None:
        overrides.append(f"defaults.learner={learner}")
    return load_hierarchy(HIERARCHIES / file, overrides, registry)


def _tables(h) -> dict:
    return {n: node.learner.state_dict() for n, node in h.nodes.items() if node.learner}


@pytest.mark.parametrize(
    "fault,what",
    [
        ("nan_reward", "reward nan"),
        ("inf_reward", "reward -inf"),
        ("explode", "meter=1e+300"),
        ("nan_state", "meter=nan"),
    ],
)
def test_fault_names_episode_task_and_step(registry, fault, what):
    h = _hierarchy(registry, "taxi5x5_flat.yaml", fault=fault)
    with pytest.raises(SimulationError) as info:
        Trainer(h).train()
    message = str(info.value)
    assert re.match(
        rf"training episode {FAULT_EPISODE}, task '(North|South|East|West|Pickup|Putdown)', "
        rf"primitive step 7 of the episode: the simulator returned {re.escape(what)} ",
        message,
    ), message
    assert message.endswith(f"the learners are as they were before episode {FAULT_EPISODE}")
    assert "\n" not in message


@pytest.mark.parametrize(
    "file,learner",
    [
        ("taxi5x5_flat.yaml", "q_learning"),
        ("taxi5x5.yaml", "maxq_q"),
        ("taxi5x5.yaml", "mb_maxq"),
        ("taxi5x5.yaml", "rar"),
    ],
)
def test_tables_are_as_before_the_broken_episode(registry, file, learner):
    if registry.find("learner", learner) is None:
        pytest.skip(f"learner '{learner}' is not registered yet")
    broken = _hierarchy(registry, file, learner, step=3)
    trainer = Trainer(broken)
    with pytest.raises(SimulationError, match=f"as they were before episode {FAULT_EPISODE}"):
        trainer.train()
    assert trainer.progress.episode == FAULT_EPISODE - 1
    # A clean run stopped after the episode before the fault has the very same tables and generator.
    clean = _hierarchy(registry, file, learner, episode=0, episodes=FAULT_EPISODE - 1)
    reference = Trainer(clean)
    reference.train()
    assert _tables(broken) == _tables(clean)
    assert trainer.rng.bit_generator.state == reference.rng.bit_generator.state
    # ... and the broken episode had changed them before it was abandoned (the test can fail).
    assert _tables(clean) != _tables(_after_partial_episode(registry, file, learner))


def _after_partial_episode(registry, file, learner):
    """The tables as the broken episode left them, had nobody restored them."""
    h = _hierarchy(registry, file, learner, step=3)
    trainer = Trainer(h)
    trainer.rollback.undo_episode = lambda exc: exc  # no restoring
    with pytest.raises(SimulationError):
        trainer.train()
    return h


def test_a_fault_during_evaluation_names_the_evaluation(registry):
    # Episode FAULT_EPISODE + 1 is the final evaluation's first episode.
    h = _hierarchy(registry, "taxi5x5_flat.yaml", episode=FAULT_EPISODE + 1, episodes=FAULT_EPISODE, step=1)
    with pytest.raises(
        SimulationError,
        match=r"^evaluation episode 1 \(the learners are unchanged\), task '\w+', "
        r"primitive step 1 of the episode: the simulator returned reward nan",
    ):
        Trainer(h).train()


def test_healthy_runs_are_unaffected(registry):
    """The checks and snapshots change nothing: the faulty simulator without a fault learns like the taxi."""
    plain = load_hierarchy(HIERARCHIES / "taxi5x5.yaml", ["training.episodes=40", "training.eval_every_steps=0"])
    Trainer(plain).train()
    meter = _hierarchy(registry, "taxi5x5.yaml", "maxq_q", episode=0, episodes=40)
    Trainer(meter).train()
    # taxi5x5.yaml's abstractions leave the meter out, so the tables are the same.
    assert _tables(plain) == _tables(meter)


def test_cli_exits_2_keeps_the_checkpoint(tmp_path):
    """`hrlkit run` on a simulator that breaks: one error line, exit 2, the last good checkpoint kept."""
    code = (
        "import sys, faulty_plugin; from hrlkit import cli, registry; "
        "registry._REGISTRY = registry.build_registry([faulty_plugin]); sys.exit(cli.main(sys.argv[1:]))"
    )
    args = [
        sys.executable,
        "-c",
        code,
        "run",
        str(HIERARCHIES / "taxi5x5_flat.yaml"),
        "--quiet",
        "--results-dir",
        str(tmp_path),
        "--run-id",
        "r",
        "--set",
        "simulator.name=faulty_taxi",
        "--set",
        "simulator.params.fault_episode=25",
        "--set",
        "training.checkpoint_every_episodes=10",
        "--set",
        "training.eval_every_steps=0",
    ]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "tests"), os.environ.get("PYTHONPATH", "")]))
    env.pop("HRLKIT_TRACEBACK", None)
    res = subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: training episode 25, task '"), lines
    run = tmp_path / "r"
    assert not (run / "summary.json").exists()
    from hrlkit.runs import RunFolder

    state = RunFolder(run).load_checkpoint()
    assert state["progress"]["episode"] == 20
    assert [int(r["episode"]) for r in RunFolder(run).read_metrics()] == list(range(1, 21))


def test_snapshots_are_rare_when_they_are_costly(registry):
    """Snapshots are spaced so that taking them costs about 0.5 % of the training time."""
    h = load_hierarchy(HIERARCHIES / "taxi5x5_flat.yaml", ["training.episodes=400", "training.eval_every_steps=0"])
    trainer = Trainer(h)
    taken = []
    take = trainer.rollback._take

    def counting_take():
        taken.append(trainer.progress.episode)
        take()

    trainer.rollback._take = counting_take
    trainer.train()
    assert taken[0] == 0 and len(taken) < 400
