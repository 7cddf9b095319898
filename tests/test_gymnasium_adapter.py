"""The Gymnasium adapter as the designer guide documents it: Box intervals, step time, names (issue 15, 3b)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import yaml

import hrlkit
from conftest import ROOT
from hrlkit.plugins.gymnasium.adapter import GymnasiumSimulator


def test_bins_cut_a_box_into_intervals_between_its_bounds():
    sim = GymnasiumSimulator("CartPole-v1", bins=[0, 4, 2, 8], bounds=[[-2.4, 2.4], [-2, 2], [-0.2, 0.2], [-4, 4]])
    assert [(v.name, v.kind, v.low, v.high) for v in sim.variables] == [
        ("obs_0", "float", None, None),
        ("obs_1", "int", 0, 3),
        ("obs_2", "int", 0, 1),
        ("obs_3", "int", 0, 7),
    ]
    obs = np.array([0.3, -2.5, 0.05, 1.1])  # below the first bound: the first interval; 1.1 in [1, 2): the fifth
    assert sim._observe(obs) == (pytest.approx(0.3), 0, 1, 5)
    with pytest.raises(hrlkit.ConfigError, match="dimension 1 of the Box runs from -inf to inf"):
        GymnasiumSimulator("CartPole-v1", bins=6)
    with pytest.raises(hrlkit.ConfigError, match="a list of 4 such counts"):
        GymnasiumSimulator("CartPole-v1", bins=[6, 6])


def test_step_seconds_is_what_a_step_takes():
    sim = GymnasiumSimulator("CartPole-v1", step_seconds=0.02)
    sim.reset(np.random.default_rng(0))
    assert sim.step(0)[3] == 0.02
    lake = GymnasiumSimulator("FrozenLake-v1", step_seconds=0.5)
    assert lake.model().step_seconds == 0.5


def test_the_guides_cartpole_learns_to_balance():
    text = (ROOT / "docs" / "designer-guide.md").read_text().split("## A Gymnasium game")[1]
    doc = yaml.safe_load(re.search(r"```yaml\n(.*?)```", text, re.S).group(1))
    run = hrlkit.train(doc, seed=0)
    # A random policy balances about 22 steps; the learned one several times longer, in 0.02 s steps.
    assert run.summary["final_eval_return"] > 100
    assert math.isclose(run.summary["sim_seconds"], 0.02 * run.summary["primitive_steps"], rel_tol=1e-9)
