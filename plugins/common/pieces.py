"""Terminations, abstractions, pseudo-rewards and parameter domains that fit any simulator."""
from __future__ import annotations

from hrlkit.errors import ConfigError


# -- terminations, abstractions, rewards ----------------------------------------------

def expression_termination(ctx, expression):
    """T_i given as an expression, e.g. ``PassLoc == 0 or PassLoc == PassDest``."""
    fn = ctx.compile(expression)
    return lambda s, p: bool(fn(s, p))


def variables_abstraction(ctx, vars):
    """Z_i keeps the listed state variables and task parameters."""
    unknown = [v for v in vars if v not in ctx.names]
    if unknown:
        raise ConfigError(f"unknown variable(s) {', '.join(map(str, unknown))}; known: {', '.join(ctx.names)}")
    fns = [ctx.compile(v) for v in vars]
    return lambda s, p: tuple(f(s, p) for f in fns)


def on_termination_reward(ctx, value, when="true"):
    """R̃_i: ``value`` at a terminal state where ``when`` holds."""
    cond = ctx.compile(when)
    return lambda s, p: value if cond(s, p) else 0.0


# -- parameter domains -------------------------------------------------------------------

def range_domain(ctx, low, high):
    """The integers low..high inclusive."""
    values = list(range(low, high + 1))
    return lambda s, p: values


def values_domain(ctx, values):
    """A fixed list of values."""
    values = list(values)
    return lambda s, p: values


def variable_domain(ctx, variable):
    """Every value of a discrete state variable with a known range."""
    for v in ctx.simulator.variables:
        if v.name == variable:
            if v.size() is None:
                raise ConfigError(f"variable '{variable}' has no finite range to range over")
            values = [bool(i) for i in range(2)] if v.kind == "bool" else list(range(int(v.low), int(v.high) + 1))
            return lambda s, p: values
    raise ConfigError(f"the simulator has no variable '{variable}'")
