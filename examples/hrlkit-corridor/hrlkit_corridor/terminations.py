"""The at_cell termination: a position variable equals a target."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import hrlkit


@dataclass(frozen=True)
class AtCellSettings:
    variable: str = hrlkit.setting("pos", "the state variable holding the position")
    target: str = hrlkit.setting("T", "the task parameter (or variable) it must equal")


def at_cell(ctx, **settings: Any):
    """T_i: the named position variable equals the named task parameter (or state variable)."""
    s = AtCellSettings(**settings)
    for name in (s.variable, s.target):
        if name not in ctx.names:
            raise hrlkit.ConfigError(f"at_cell: unknown name '{name}'; known: {', '.join(sorted(ctx.names))}")
    pos, tgt = ctx.names[s.variable], ctx.names[s.target]

    def value(slot, s, p):
        return s[slot.index] if slot.where == "state" else p[slot.index]

    return lambda s, p: value(pos, s, p) == value(tgt, s, p)
