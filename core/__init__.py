"""hrlkit: hierarchical reinforcement learning for game AI, driven by YAML.

The public API a plugin uses::

    import hrlkit

    @hrlkit.hookimpl
    def register_simulators():
        return [hrlkit.Component("simulator", "mygame", MyGame, params=[hrlkit.Param("size", "int", 5)])]
"""

__version__ = "0.1.0"

from pathlib import Path as _Path  # noqa: E402

import hrlkit.hierarchies as _shipped  # noqa: E402

#: The folder of the shipped hierarchies, maps (``maps/``), car presets (``cars/``) and Follow weights
#: (``weights/``): the source tree's ``hierarchies/`` in a checkout, package data in an install.
SHIPPED = _Path(_shipped.__file__).resolve().parent

from .api import Run, load_run, train  # noqa: E402


def make_env(source, **overrides):  # type: ignore[no-untyped-def]
    """A hierarchy's (or a run folder's) simulator as a ``gymnasium.Env`` (:mod:`hrlkit.gymenv`; needs Gymnasium)."""
    from .gymenv import make_env as make

    return make(source, **overrides)


from .behaviour import Behaviour, PolicyBehaviour  # noqa: E402
from .components import REQUIRED, Command, Component, Param, params_of, setting  # noqa: E402
from .errors import CheckpointError, ConfigError, HrlkitError, PluginError, RunError, SimulationError  # noqa: E402
from .export import DomainTable, FunctionTable  # noqa: E402
from .expr import carry_reads, reads_of, set_reads  # noqa: E402
from .hookspecs import hookimpl, hookspec  # noqa: E402
from .simulator import Action, Model, Simulator, Variable  # noqa: E402

__all__ = [
    "__version__",
    "SHIPPED",
    "Component",
    "Command",
    "Param",
    "REQUIRED",
    "setting",
    "params_of",
    "hookimpl",
    "hookspec",
    "Simulator",
    "Variable",
    "Action",
    "Model",
    "Behaviour",
    "PolicyBehaviour",
    "FunctionTable",
    "DomainTable",
    "set_reads",
    "carry_reads",
    "reads_of",
    "HrlkitError",
    "ConfigError",
    "PluginError",
    "CheckpointError",
    "RunError",
    "SimulationError",
    "train",
    "make_env",
    "load_run",
    "Run",
]
