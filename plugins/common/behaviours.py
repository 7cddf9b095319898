"""The two generic behaviours of hard-coded tasks.

``constant_action`` (Park: steer 0, throttle -1) and ``controller`` (a
registered parameterised policy fed with expressions of the state, e.g. the
Follow task's tracking controller).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hrlkit.errors import ConfigError


class ConstantAction:
    """Always calls the same primitive child with the same arguments (e.g. Park)."""

    def __init__(self, node, ctx, child=0, args=None):
        if not 0 <= child < len(node.children):
            raise ConfigError(f"child index {child} is out of range (the task has {len(node.children)} children)")
        self.slot = child
        self.args = tuple(float(a) for a in args) if args is not None else None

    def act(self, s, p, rng):
        return self.slot, self.args


class Controller:
    """Runs a registered policy on features computed from the state.

    ``inputs`` are expressions (state variables, task parameters); the
    policy maps the feature vector to the arguments of the primitive child.
    ``weights`` is a JSON file with {"weights": [...]} or a list of numbers.
    """

    def __init__(self, node, ctx, policy, inputs, weights=None, child=0, policy_params=None):
        from hrlkit.registry import get_registry
        comp = get_registry().get("policy", policy)
        self.features = [ctx.compile(x) for x in inputs]
        w = weights
        if isinstance(weights, str):
            path = Path(weights)
            if not path.is_absolute():
                path = ctx.base_dir / path
            try:
                w = json.loads(path.read_text())
            except FileNotFoundError:
                raise ConfigError(f"weights file {path} not found (train it first)") from None
            except json.JSONDecodeError as exc:
                raise ConfigError(f"weights file {path} is not valid JSON: {exc}") from None
            if isinstance(w, dict):
                w = w.get("weights")
        self.policy = comp.factory(weights=w, **(policy_params or {}))
        self.slot = child

    def act(self, s, p, rng):
        x = np.array([f(s, p) for f in self.features], dtype=float)
        return self.slot, tuple(float(v) for v in self.policy(x))
