"""The common world's hooks: pieces every hierarchy can use, whatever its simulator.

Terminations, abstractions, pseudo-rewards and parameter domains given by
expressions or lists; the generic behaviours of hard-coded tasks
(``constant_action``, ``controller``); the ``linear_tanh`` policy.
"""

from __future__ import annotations

import hrlkit

from .behaviours import ConstantAction, ConstantActionSettings, Controller, ControllerSettings
from .pieces import (
    ExpressionSettings,
    OnTerminationSettings,
    RangeSettings,
    ValuesSettings,
    VariableSettings,
    VariablesSettings,
    expression_termination,
    on_termination_reward,
    range_domain,
    values_domain,
    variable_domain,
    variables_abstraction,
)
from .policies import LinearTanhPolicy, LinearTanhSettings

C = hrlkit.Component


@hrlkit.hookimpl
def register_terminations():
    return [
        C(
            "termination",
            "expression",
            expression_termination,
            settings=ExpressionSettings,
            doc="T_i as an expression (a plain string in the YAML means the same)",
        )
    ]


@hrlkit.hookimpl
def register_abstractions():
    return [
        C(
            "abstraction",
            "variables",
            variables_abstraction,
            settings=VariablesSettings,
            doc="Z_i keeps the listed variables (a plain list in the YAML means the same)",
        )
    ]


@hrlkit.hookimpl
def register_rewards():
    return [
        C(
            "reward",
            "on_termination",
            on_termination_reward,
            settings=OnTerminationSettings,
            doc="a pseudo-reward R~_i paid at terminal states where a condition holds",
        )
    ]


@hrlkit.hookimpl
def register_domains():
    return [
        C("domain", "range", range_domain, settings=RangeSettings, doc="the integers low..high"),
        C("domain", "values", values_domain, settings=ValuesSettings, doc="a fixed list of values"),
        C(
            "domain",
            "variable",
            variable_domain,
            settings=VariableSettings,
            doc="every value of a discrete state variable",
        ),
    ]


@hrlkit.hookimpl
def register_tasks():
    return [
        C(
            "task",
            "constant_action",
            ConstantAction,
            settings=ConstantActionSettings,
            doc="a hard-coded task that always does the same thing (e.g. Park)",
        ),
        C(
            "task",
            "controller",
            Controller,
            settings=ControllerSettings,
            doc="a fixed continuous controller run for many primitive steps (e.g. Follow)",
        ),
    ]


@hrlkit.hookimpl
def register_policies():
    return [C("policy", "linear_tanh", LinearTanhPolicy, settings=LinearTanhSettings, doc="a = tanh(W x + b)")]
