"""Where a car is with respect to the straight line it should follow: the tracking errors of Table 2.2.

The geometry that the parking lot, the Follow policy and the city's driving
taxi share; its formulas live in :mod:`hrlkit.runtime` (what an exported
policy runs, standard library only) and are called here. Every function takes Python floats (one car) or
numpy arrays of shape (B,) (B cars at once) and gives the same numbers for
both: the one-car form uses ``math`` where the batch form uses numpy
(:data:`SCALAR` and :data:`ARRAY`), so each keeps the speed of its kind.

Conventions: a line runs from A = (ax, ay) to B = (bx, by); ``along`` is
the distance from A along the line, ``Y_err`` the signed distance from the
line (positive when the car is left of it), ``Omega_err`` the car's yaw
minus the line's heading wrapped to (-pi, pi], ``V_err`` the forward speed
minus the target, ``V_y`` the car's lateral speed in its own frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from hrlkit import runtime
from hrlkit.runtime import wrap_angle as wrap_angle  # re-exported: the parking lot and the city use it


class Ops(NamedTuple):
    """The two transcendental functions the geometry needs, for one kind of number."""

    hypot: Callable[..., Any]
    atan2: Callable[..., Any]


#: One car in Python floats.
SCALAR = Ops(math.hypot, math.atan2)
#: Many cars in numpy arrays.
ARRAY = Ops(np.hypot, np.arctan2)


def line_errors(
    ax: Any,
    ay: Any,
    bx: Any,
    by: Any,
    x: Any,
    y: Any,
    yaw: Any,
    vx: Any,
    vy: Any,
    target_speed: float,
    ops: Ops = ARRAY,
) -> tuple[Any, Any, Any, Any, Any, Any]:
    """(along, Y_err, Omega_err, V_err, V_y, length) of cars at (x, y, yaw, vx, vy) on the lines A -> B.

    The formula is :func:`hrlkit.runtime.line_errors`'s (its one home, which an exported policy runs too).
    """
    return runtime.line_errors(ax, ay, bx, by, x, y, yaw, vx, vy, target_speed, ops.hypot, ops.atan2)


def tracking_errors(x, y, yaw, vx, vy, start: np.ndarray, end: np.ndarray, target_speed: float):
    """:func:`line_errors` of B cars against lines start -> end, each an array of shape (B, 2)."""
    return line_errors(start[:, 0], start[:, 1], end[:, 0], end[:, 1], x, y, yaw, vx, vy, target_speed)


def reached(along: Any, y_err: Any, length: Any, radius: float) -> Any:
    """Whether cars have reached the end of their line: within ``radius`` of it, at most ``radius`` short."""
    return (along >= length - radius) & (abs(y_err) <= radius)
