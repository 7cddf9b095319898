"""Terminations, abstractions, pseudo-rewards and parameter domains that fit any simulator.

Each factory is called by the loader as ``factory(ctx, **settings)`` with
every setting of its dataclass (the one place its defaults and docs live).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import hrlkit
from hrlkit.errors import ConfigError, type_name

#: The most values a child parameter may range over (each is a choice the learner weighs at every decision).
MAX_DOMAIN = 100_000

Predicate = Callable[[tuple, tuple], Any]


# -- terminations, abstractions, rewards ----------------------------------------------


@dataclass(frozen=True)
class ExpressionSettings:
    expression: str = hrlkit.setting(doc="a predicate over state variables and task parameters")


def expression_termination(ctx, **settings) -> Predicate:
    """T_i given as an expression, e.g. ``PassLoc == 0 or PassLoc == PassDest``."""
    fn = ctx.compile(ExpressionSettings(**settings).expression)
    return lambda s, p: bool(fn(s, p))


@dataclass(frozen=True)
class VariablesSettings:
    vars: list = hrlkit.setting(doc="the state variables and parameters to keep")


def variables_abstraction(ctx, **settings) -> Predicate:
    """Z_i keeps the listed state variables and task parameters."""
    names = VariablesSettings(**settings).vars
    unknown = [v for v in names if v not in ctx.names]
    if unknown:
        raise ConfigError(f"unknown variable(s) {', '.join(map(str, unknown))}; known: {', '.join(ctx.names)}")
    fns = [ctx.compile(v) for v in names]
    return lambda s, p: tuple(f(s, p) for f in fns)


@dataclass(frozen=True)
class OnTerminationSettings:
    value: float = hrlkit.setting(doc="the pseudo-reward")
    when: str = hrlkit.setting("true", "where it is paid (an expression)")


def on_termination_reward(ctx, **settings) -> Predicate:
    """R̃_i: ``value`` at a terminal state where ``when`` holds."""
    s_ = OnTerminationSettings(**settings)
    cond, value = ctx.compile(s_.when), s_.value
    return hrlkit.carry_reads(lambda s, p: value if cond(s, p) else 0.0, cond)


# -- parameter domains -------------------------------------------------------------------


@dataclass(frozen=True)
class RangeSettings:
    low: int = hrlkit.setting(doc="first value")
    high: int = hrlkit.setting(doc="last value (inclusive)")


def range_domain(ctx, **settings) -> Predicate:
    """The integers low..high inclusive."""
    s_ = RangeSettings(**settings)
    n = s_.high - s_.low + 1
    if n < 1:
        raise ConfigError(f"the range {s_.low}..{s_.high} is empty: a child that ranges over it could never run")
    if n > MAX_DOMAIN:
        raise ConfigError(f"the range {s_.low}..{s_.high} has {n} values; a child ranges over at most {MAX_DOMAIN}")
    values = list(range(s_.low, s_.high + 1))
    return hrlkit.set_reads(lambda s, p: values, ())


@dataclass(frozen=True)
class ValuesSettings:
    values: list = hrlkit.setting(doc="the values")


def values_domain(ctx, **settings) -> Predicate:
    """A fixed list of values."""
    values = list(ValuesSettings(**settings).values)
    if not values:
        raise ConfigError("the list of values is empty: a child that ranges over it could never run")
    if len(values) > MAX_DOMAIN:
        raise ConfigError(f"the list has {len(values)} values; a child ranges over at most {MAX_DOMAIN}")
    for v in values:
        if isinstance(v, (list, dict)) or v is None:
            raise ConfigError(f"a value of a domain must be a number, true/false or text, got {type_name(v)}")
    return hrlkit.set_reads(lambda s, p: values, ())


@dataclass(frozen=True)
class VariableSettings:
    variable: str = hrlkit.setting(doc="a discrete state variable")


def variable_domain(ctx, **settings) -> Predicate:
    """Every value of a discrete state variable with a known range."""
    variable = VariableSettings(**settings).variable
    for v in ctx.simulator.variables:
        if v.name == variable:
            size = v.size()
            if size is None:
                raise ConfigError(f"variable '{variable}' has no finite range to range over")
            if size > MAX_DOMAIN:
                raise ConfigError(f"variable '{variable}' has {size} values; a child ranges over at most {MAX_DOMAIN}")
            values = [bool(i) for i in range(2)] if v.kind == "bool" else list(range(int(v.low), int(v.high) + 1))
            return lambda s, p: values
    raise ConfigError(f"the simulator has no variable '{variable}'")
