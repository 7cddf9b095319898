"""The common world's hooks: pieces every hierarchy can use, whatever its simulator.

Terminations, abstractions, pseudo-rewards and parameter domains given by
expressions or lists; the generic behaviours of hard-coded tasks
(``constant_action``, ``controller``); the ``linear_tanh`` policy.
"""
from __future__ import annotations

import hrlkit

from .behaviours import ConstantAction, Controller
from .pieces import (expression_termination, on_termination_reward, range_domain, values_domain, variable_domain,
                     variables_abstraction)
from .policies import LinearTanhPolicy

P = hrlkit.Param


@hrlkit.hookimpl
def register_terminations():
    return [hrlkit.Component("termination", "expression", expression_termination,
                             [P("expression", "str", doc="a predicate over state variables and task parameters")],
                             doc="T_i as an expression (a plain string in the YAML means the same)")]


@hrlkit.hookimpl
def register_abstractions():
    return [hrlkit.Component("abstraction", "variables", variables_abstraction,
                             [P("vars", "list", doc="the state variables and parameters to keep")],
                             doc="Z_i keeps the listed variables (a plain list in the YAML means the same)")]


@hrlkit.hookimpl
def register_rewards():
    return [hrlkit.Component("reward", "on_termination", on_termination_reward,
                             [P("value", "float", doc="the pseudo-reward"),
                              P("when", "str", "true", "where it is paid (an expression)")],
                             doc="a pseudo-reward R~_i paid at terminal states where a condition holds")]


@hrlkit.hookimpl
def register_domains():
    return [
        hrlkit.Component("domain", "range", range_domain, [P("low", "int", doc="first value"),
                                                            P("high", "int", doc="last value (inclusive)")],
                         doc="the integers low..high"),
        hrlkit.Component("domain", "values", values_domain, [P("values", "list", doc="the values")],
                         doc="a fixed list of values"),
        hrlkit.Component("domain", "variable", variable_domain,
                         [P("variable", "str", doc="a discrete state variable")],
                         doc="every value of a discrete state variable"),
    ]


@hrlkit.hookimpl
def register_tasks():
    return [
        hrlkit.Component("task", "constant_action", ConstantAction,
                         [P("child", "int", 0, "which child to call", low=0),
                          P("args", "list", None, "the child's continuous arguments, e.g. [0, -1]")],
                         doc="a hard-coded task that always does the same thing (e.g. Park)"),
        hrlkit.Component("task", "controller", Controller,
                         [P("policy", "str", doc="a registered policy"),
                          P("inputs", "list", doc="expressions giving the policy's features"),
                          P("weights", "any", None, "a JSON weights file or a list of numbers"),
                          P("child", "int", 0, "which child to call", low=0),
                          P("policy_params", "dict", None, "extra parameters of the policy")],
                         doc="a fixed continuous controller run for many primitive steps (e.g. Follow)"),
    ]


@hrlkit.hookimpl
def register_policies():
    return [hrlkit.Component("policy", "linear_tanh", LinearTanhPolicy,
                             [P("weights", "list", doc="W row by row, bias last in each row"),
                              P("outputs", "int", 1, "number of outputs", low=1)],
                             doc="a = tanh(W x + b)")]
