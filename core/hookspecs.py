"""The hooks a plugin can implement. Each returns a list of Components.

A plugin is any module (or object) with functions decorated by
``@hrlkit.hookimpl`` and named after these specs. Third-party packages
expose theirs through the ``hrlkit`` entry-point group::

    [project.entry-points.hrlkit]
    mytaxi = "mytaxi.plugin"

Hooks only ever gain arguments; none is removed.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import pluggy

if TYPE_CHECKING:
    from .components import Command, Component

hookspec = pluggy.HookspecMarker("hrlkit")
hookimpl = pluggy.HookimplMarker("hrlkit")


@hookspec
def register_simulators() -> list[Component]:
    """Return a list of simulator Components (factory(**params) -> Simulator)."""


@hookspec
def register_learners() -> list[Component]:
    """Return a list of learner Components (factory(node, **params) -> Learner)."""


@hookspec
def register_tasks() -> list[Component]:
    """Return a list of task-type Components (factory(node, **params) -> TaskBehaviour)."""


@hookspec
def register_abstractions() -> list[Component]:
    """Return a list of state-abstraction Components (factory(ctx, **params) -> Abstraction)."""


@hookspec
def register_terminations() -> list[Component]:
    """Return a list of termination-predicate Components (factory(ctx, **params) -> Predicate)."""


@hookspec
def register_rewards() -> list[Component]:
    """Return a list of pseudo-reward Components (factory(ctx, **params) -> Reward)."""


@hookspec
def register_policies() -> list[Component]:
    """Return a list of parameterised-policy Components (factory(**params) -> Policy)."""


@hookspec
def register_domains() -> list[Component]:
    """Return a list of parameter-domain Components (factory(ctx, **params) -> Domain)."""


@hookspec
def register_experiments() -> list[Component]:
    """Return a list of experiment Components (factory(out_dir, jobs, **params) -> summary dict)."""


@hookspec
def register_commands() -> list[Command]:
    """Return a list of hrlkit.Command: subcommands of the ``hrlkit`` command line."""
