"""The two generic behaviours of hard-coded tasks.

``constant_action`` (Park: steer 0, throttle -1) and ``controller`` (a
registered parameterised policy fed with expressions of the state, e.g. the
Follow task's tracking controller).
"""
from __future__ import annotations

import json
from pathlib import Path

from hrlkit.behaviour import Behaviour, PolicyBehaviour
from hrlkit.errors import ConfigError


class ConstantAction(Behaviour):
    """Always calls the same primitive child with the same arguments (e.g. Park)."""

    def __init__(self, node, ctx, child=0, args=None):
        if not 0 <= child < len(node.children):
            raise ConfigError(f"child index {child} is out of range (the task has {len(node.children)} children)")
        self.slot = child
        self.args = tuple(float(a) for a in args) if args is not None else None

    def act(self, s, p, rng):
        return self.slot, self.args


class Controller(PolicyBehaviour):
    """Runs a registered policy on features computed from the state.

    ``inputs`` are expressions (state variables, task parameters); the
    policy maps the feature vector to the arguments of the primitive child.
    ``weights`` is a JSON file with {"weights": [...]} or a list of numbers.
    """

    def __init__(self, node, ctx, policy, inputs, weights=None, child=0, policy_params=None):
        if not 0 <= child < len(node.children):
            raise ConfigError(f"child index {child} is out of range (the task has {len(node.children)} children)")
        self.policy_component = ctx.registry.get("policy", policy)
        self.policy_params = dict(policy_params or {})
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
        #: The weights the task starts with (None: the policy's own default).
        self.weights = w
        self.policy = self.make_policy(w)
        self.slot = child
