"""``hrlkit init TEMPLATE DIR``: a designer's first files, which validate, pass ``hrlkit check`` and train.

Templates:

* ``gym`` — flat Q-learning on a Gymnasium env (FrozenLake 8x8, not slippery);
* ``gym-waypoints`` — the same env as a hierarchy: Root picks the next
  waypoint, ``GoTo(W)`` walks there (MAXQ-Q);
* ``plugin`` — a third-party plugin package: a simulator with its transition
  model, its hierarchy, the entry point, and a test that trains it.

Each is a set of texts with ``{name}`` / ``{package}`` filled in; nothing is
written into a folder that already holds anything.
"""

from __future__ import annotations

import re
from pathlib import Path

from .errors import RunError, allowed, did_you_mean

_LAKE_SIM = """\
simulator:
  name: gymnasium
  params:
    env_id: FrozenLake-v1
    make_kwargs: {{map_name: 8x8, is_slippery: false}}
    action_names: [Left, Down, Right, Up]   # the env's actions, in its order
"""

_MOVES = """\
  # A move pays 1 into the goal and 0 elsewhere: its value must keep the square (hrlkit check says so).
  Left: {{action: Left, abstraction: [obs]}}
  Down: {{action: Down, abstraction: [obs]}}
  Right: {{action: Right, abstraction: [obs]}}
  Up: {{action: Up, abstraction: [obs]}}
"""

GYM = {
    "{name}.yaml": f"""\
# Flat Q-learning on Gymnasium's FrozenLake 8x8 (not slippery): one task choosing among the four moves.
#   hrlkit check {{name}}.yaml      the abstractions are safe
#   hrlkit run {{name}}.yaml        trains until the greedy policy is optimal (exactly evaluated on the env's model)
format_version: 1
name: {{name}}
description: FrozenLake 8x8, flat Q-learning.
{_LAKE_SIM}
defaults:
  learner: q_learning
  params: {{{{alpha: 0.5, gamma: 0.99, epsilon: 0.1}}}}
training:
  steps: 60000
  eval_every_steps: 2000
  stop_at_optimal: true
tasks:
  Root:
    doc: The episode ends in a hole or at the goal (square 63, reward 1).
    children: [Left, Down, Right, Up]
    termination: "false"
    abstraction: [obs]
{_MOVES}""",
}

GYM_WAYPOINTS = {
    "{name}.yaml": f"""\
# FrozenLake 8x8 (not slippery) as a hierarchy: Root picks the next waypoint, GoTo(W) walks there.
#   Root -> GoTo(W) for W in the waypoints;  GoTo(W) -> Left, Down, Right, Up
#   hrlkit show {{name}}.yaml       the task tree, terminations and abstractions
#   hrlkit run {{name}}.yaml        trains until the greedy policy is optimal (exactly evaluated on the env's model)
format_version: 1
name: {{name}}
description: FrozenLake 8x8 with waypoints, MAXQ-Q.
{_LAKE_SIM}
defaults:
  learner: maxq_q
  params: {{{{alpha: 0.5, gamma: 0.99, epsilon: 0.1}}}}
training:
  steps: 100000
  eval_every_steps: 2000
  stop_at_optimal: true
tasks:
  Root:
    doc: Choose the next waypoint; the episode ends in a hole or at the goal (square 63).
    children:
      - {{{{task: GoTo, bind: {{{{W: {{{{domain: values, params: {{{{values: [18, 36, 54, 63]}}}}}}}}}}}}}}}}
    termination: "false"
    abstraction: [obs]
  GoTo:
    doc: Walk to square W (its completion values are per target, so the abstraction keeps W).
    params: [W]
    children: [Left, Down, Right, Up]
    termination: obs == W
    abstraction: [obs, W]
{_MOVES}""",
}

PLUGIN = {
    "pyproject.toml": """\
# A third-party hrlkit plugin: `pip install -e .`, then `hrlkit plugins` lists it.
[build-system]
requires = ["setuptools>=61"]
build-backend = "setuptools.build_meta"

[project]
name = "{name}"
version = "0.1.0"
description = "A walk-to-the-goal game for hrlkit."
requires-python = ">=3.10"
dependencies = ["hrlkit>=0.1,<0.2"]   # install hrlkit first where it is on no index (docs/plugin-guide.md)

# The hrlkit entry-point group: NAME = the module holding the @hrlkit.hookimpl functions.
[project.entry-points.hrlkit]
{package} = "{package}.plugin"

[tool.setuptools]
packages = ["{package}"]

[tool.setuptools.package-data]
{package} = ["*.yaml"]
""",
    "README.md": """\
# {name}

An hrlkit plugin: the `walk` simulator (a corridor; reach its last cell) and
a hierarchy that learns it.

```bash
pip install -e .
hrlkit plugins                      # lists {package}: simulator walk
hrlkit check {package}/walk.yaml    # the abstractions are safe
hrlkit run {package}/walk.yaml      # trains to the exact optimum
python -m pytest -q tests           # the package's own test
```
""",
    "{package}/__init__.py": '"""{name}: an hrlkit plugin."""\n',
    "{package}/plugin.py": '''\
"""Every hook of the plugin: what it adds to hrlkit."""

import hrlkit

from .game import Walk, WalkSettings


@hrlkit.hookimpl
def register_simulators():
    return [hrlkit.Component("simulator", "walk", Walk, settings=WalkSettings, doc="walk along a corridor to its end")]
''',
    "{package}/game.py": '''\
"""The walk: a corridor of ``length`` cells; Left and Right move one cell; the last cell ends the episode."""

from dataclasses import dataclass

import numpy as np

import hrlkit

STEP, GOAL = -1.0, 10.0


@dataclass(frozen=True)
class WalkSettings:
    length: int = hrlkit.setting(8, "cells of the corridor", low=2, high=10_000)
    max_steps: int = hrlkit.setting(200, "steps after which an episode is cut", low=1)


class Walk(hrlkit.Simulator):
    actions = (hrlkit.Action("Left", doc="one cell left (a wall at 0)"), hrlkit.Action("Right", doc="one cell right"))
    deterministic = True

    def __init__(self, **params):
        s = self.settings = WalkSettings(**params)
        self.n, self.max_steps = s.length, s.max_steps
        self.variables = (hrlkit.Variable("pos", "int", 0, self.n - 1, "the cell the walker is on"),)
        self.pos = 0

    def _move(self, pos: int, action: int) -> tuple[int, float, bool]:
        pos = max(0, pos - 1) if action == 0 else min(self.n - 1, pos + 1)
        done = pos == self.n - 1
        return pos, GOAL if done else STEP, done

    def reset(self, rng: np.random.Generator, start=None) -> tuple:
        self.pos = int(start[0]) if start is not None else int(rng.integers(self.n - 1))
        return (self.pos,)

    def step(self, action: int, args=None):
        self.pos, reward, done = self._move(self.pos, action)
        return (self.pos,), reward, done, 1.0

    def start_states(self):
        return [(x,) for x in range(self.n - 1)]

    def optimal_return(self, gamma: float = 1.0):
        """From x: n - 2 - x steps of -1, then the goal's 10 (undiscounted)."""
        if gamma != 1.0:
            return None
        return float(np.mean([GOAL + STEP * (self.n - 2 - x) for x in range(self.n - 1)]))

    def model(self):
        """The whole game as a transition model: exact evaluations, exact `hrlkit check`."""
        starts = [(1.0 / (self.n - 1), (x,)) for x in range(self.n - 1)]

        def outcomes(key, action):
            pos, reward, done = self._move(key[0], action)
            return [(1.0, (pos,), reward, done)]

        return hrlkit.Model(starts, outcomes, lambda key: key, 2, lambda key: key[0] == self.n - 1)
''',
    "{package}/walk.yaml": """\
# Root -> Left, Right on the walk. `hrlkit run` stops once the greedy policy is optimal from every start.
format_version: 1
name: walk
simulator: {{name: walk, params: {{length: 8}}}}
defaults:
  learner: maxq_q
  params: {{alpha: 0.5, gamma: 1.0, epsilon: 0.1}}
training: {{steps: 20000, eval_every_steps: 200, stop_at_optimal: true}}
tasks:
  Root:
    children: [Left, Right]
    termination: "false"          # the simulator ends the episode at the last cell
    abstraction: [pos]
  # A move pays -1, or 10 into the last cell: its value must keep the cell.
  Left: {{action: Left, abstraction: [pos]}}
  Right: {{action: Right, abstraction: [pos]}}
""",
    "tests/test_{package}.py": '''\
"""The plugin trains: works whether or not the package is installed (the registry is given the module)."""

from pathlib import Path

import hrlkit.registry
from hrlkit.job import train_run
from hrlkit.loader import load_hierarchy

import {package}.plugin

HIERARCHY = Path({package}.plugin.__file__).parent / "walk.yaml"


def test_the_walk_is_learned_to_its_optimum():
    registry = hrlkit.registry.build_registry([{package}.plugin])
    h = load_hierarchy(HIERARCHY, registry=registry)
    summary = train_run(HIERARCHY, results_dir=None, hierarchy=h)["summary"]
    assert summary["steps_to_optimal"] is not None
    assert abs(summary["final_eval_return"] - summary["optimal_return"]) < 1e-9
''',
}

TEMPLATES = {"gym": GYM, "gym-waypoints": GYM_WAYPOINTS, "plugin": PLUGIN}


def write_template(template: str, folder: str | Path, name: str | None = None) -> list[Path]:
    """Write the template's files into ``folder`` (absent or empty); returns the files written."""
    if template not in TEMPLATES:
        raise RunError(f"unknown template '{template}'{did_you_mean(template, TEMPLATES)}; {allowed(TEMPLATES)}")
    folder = Path(folder)
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise RunError(f"{folder} exists and is not empty: hrlkit init writes only into a new or empty folder")
    name = name or folder.resolve().name
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_-]*", name):
        raise RunError(f"--name '{name}': use a letter, then letters, digits, '-' or '_'")
    package = name.replace("-", "_").lower()
    written = []
    for rel, text in TEMPLATES[template].items():
        path = folder / rel.format(name=name, package=package)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text.format(name=name, package=package))
        written.append(path)
    return written
