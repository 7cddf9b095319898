"""The exported policy runtime returns, frame by frame, the actions of the trained hierarchy's greedy execution."""

from __future__ import annotations

import numpy as np
import pytest

import hrlkit.policy
from conftest import DATA, HIERARCHIES
from hrlkit.executor import Executor
from hrlkit.job import train_run


def greedy_trace(h, rng, episodes):
    """(state before the step, [(task, params) of the stack], primitive action, args) of every greedy step."""
    ex = Executor(h)
    sim = h.simulator
    trace, step = [], sim.step

    def recording_step(action, args=None):
        trace[-1].append(
            (tuple((n.name, p) for n, p in ex.stack), action, None if args is None else tuple(args), ex.state)
        )
        return step(action, args)

    sim.step = recording_step
    try:
        for _ in range(episodes):
            trace.append([])
            ex.run_episode(rng, learn=False)
    finally:
        sim.step = step
    return trace


@pytest.mark.parametrize(
    "file,overrides",
    [
        (
            "vancouver.yaml",
            [
                f"simulator.params.map_file={DATA / 'maps' / 'ladder.yaml'}",
                "training.episodes=40",
                "tasks.Navigate.learner.params.lengthscale=200",
            ],
        ),
        ("taxi5x5.yaml", ["training.steps=3000", "training.episodes=null"]),
    ],
)
def test_runtime_returns_the_greedy_actions_of_every_level(tmp_path, file, overrides):
    res = train_run(
        HIERARCHIES / file, overrides + ["training.eval_every_steps=0"], results_dir=tmp_path, run_id="run", plots=False
    )
    trained = res["hierarchy"]
    policy = hrlkit.policy.load_policy(res["run_dir"])
    assert policy.h is not trained  # rebuilt from the run folder
    trace = greedy_trace(trained, np.random.default_rng(7), episodes=12)
    steps = 0
    for episode in trace:
        policy.reset()
        for stack, action, args, state in episode:
            levels = policy.act(state)
            assert [(d.task, d.params) for d in levels[:-1]] == list(stack)
            assert levels[-1].action == action
            assert (levels[-1].args is None and args is None) or tuple(levels[-1].args) == pytest.approx(args)
            steps += 1
    assert steps > 40


def test_runtime_is_done_when_the_root_terminates(tmp_path):
    res = train_run(
        HIERARCHIES / "taxi5x5.yaml",
        ["training.steps=500", "training.episodes=null", "training.eval_every_steps=0"],
        results_dir=tmp_path,
        run_id="run",
        plots=False,
    )
    policy = hrlkit.policy.load_policy(res["run_dir"])
    sim = policy.h.simulator
    s = sim.reset(np.random.default_rng(0))
    done_state = tuple(s[:2]) + (s[3], s[3])  # passenger already at its destination
    assert policy.act(done_state) == []
    levels = policy.act(s)
    assert levels[0].task == "Root" and levels[-1].action is not None
