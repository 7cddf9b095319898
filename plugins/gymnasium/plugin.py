"""The Gymnasium world's hooks: any Gymnasium environment as a simulator."""
from __future__ import annotations

import hrlkit

from .adapter import GymnasiumSimulator

@hrlkit.hookimpl
def register_simulators():
    return [hrlkit.Component("simulator", "gymnasium", GymnasiumSimulator, params=[
        hrlkit.Param("env_id", "str", doc="the Gymnasium id, e.g. Taxi-v4"),
        hrlkit.Param("make_kwargs", "dict", None, "keyword arguments for gymnasium.make (e.g. is_rainy: true)"),
        hrlkit.Param("decode", "str", None, "a method of the unwrapped env that decodes a Discrete observation"),
        hrlkit.Param("variables", "list", None, "names of the decoded components (with decode)"),
        hrlkit.Param("action_names", "list", None, "names of the Discrete actions, in order"),
        hrlkit.Param("max_steps", "int", None, "step limit (at most the env's own TimeLimit)", low=1),
    ], doc="wraps any Gymnasium env with a Discrete action space")]

