"""The 15-weight trajectory-tracking policy of the Follow task (thesis §3.2.1, Fig. 3.1).

The policy maps the tracking errors of Table 2.2 to steer and throttle in
(-1, 1) through tanh "decision functions". Steering depends on the lateral
error Y_err, the heading error Omega_err and the lateral velocity V_y;
throttle on the speed error V_err and on |Omega_err|, so that the car can
learn to brake when it faces the wrong way (the U-turn). Exactly::

    steer    = tanh( - A1 tanh(k1 Y)
                     - A2 tanh(k2 (Omega + G tanh(k3 Y)))
                     + A3 tanh(k4 V_y)
                     + Bs )
    throttle = tanh( - A4 tanh(k5 V_err)
                     + A5 (tanh(k6 (|Omega| - Theta)) + tanh(k6 Theta)) / 2
                     + Bt )

with Y in metres (positive: the car is left of the trajectory), Omega in
radians (car heading minus trajectory heading, wrapped to (-pi, pi]), V_y and
V_err = v - v_target in m/s; steer +1 turns left, throttle -1 is full brake.
``A1 tanh(k1 Y)`` steers back toward the line; ``G tanh(k3 Y)`` is an
approach angle (the car aims at the line at up to G rad) that ``A2`` steers
to; ``A3`` (either sign) steers with or into a skid. ``A4`` regulates the
speed, Bt trims it. The throttle's second term is a decision that switches
on (toward A5, either sign) when |Omega| exceeds the threshold Theta, so the
car can brake for a U-turn (or power through one); it is exactly 0 when the
car faces along the trajectory, so it never upsets the speed on the
straights.

The 15 weights w1..w15 all lie in (-1, 1) (the box the optimiser searches);
they are rescaled internally, in this order::

    A1 = 1.5 (w1 + 1)      k1 = 0.02 * 10^(1.5 w2)  [1/m]
    A2 = 1.5 (w3 + 1)      k2 = 1.0 * 10^(1.5 w4)   [1/rad]
    G  = (pi/4) (w5 + 1)   k3 = 0.05 * 10^(1.5 w6)  [rad; 1/m]
    A3 = 1.5 w7            k4 = 0.1 * 10^(1.5 w8)   [s/m]
    Bs = 0.02 w9   (a trim: a symmetric car needs none, and any bias is a steady offset)
    A4 = 1.5 (w10 + 1)     k5 = 0.3 * 10^(1.5 w11)  [s/m]
    A5 = 3 w12             k6 = 3.0 * 10^(1.5 w13)  [1/rad]
    Theta = (pi/2) (w14 + 1)                         [rad, in (0, pi)]
    Bt = 0.5 w15

The feedback terms that must correct an error (A1, A2, G, A4) have their
direction built in and search only their size in (0, 3) (3 saturates a
tanh); the rest take either sign. Inner gains are logarithmic over three
decades around a nominal value, because a gain's useful size is a ratio, not
a difference; the nominal values (the centre of the box) are gains of the order
a kinematic car at 60 km/h needs for a closed loop of about 1 rad/s, so the
box spans from sluggish to violently unstable. The directions make most of
the box drive toward the line; whether it gets there, how fast, and how it
takes the U-turn is what the search finds, and it differs from car to car.

The formula's code is :func:`hrlkit.runtime.follow_law` (an exported policy
runs the same function). Weights are saved as JSON (:func:`save_weights`) together with the car they
were trained for, so the Vancouver hierarchy's Follow task can load them
(:func:`load_weights`).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import hrlkit
from hrlkit.errors import CheckpointError
from hrlkit.runtime import follow_law as follow_law  # the control law's one home (an exported policy runs it)

N_WEIGHTS = 15
#: Names of the rescaled parameters, in the order of the weights.
PARAM_NAMES = ("A1", "k1", "A2", "k2", "G", "k3", "A3", "k4", "Bs", "A4", "k5", "A5", "k6", "Theta", "Bt")
_OUTER = 3.0
# (kind, scale): "lin" -> scale * w; "log" -> scale * 10^(1.5 w); "pos" -> scale * (w + 1).
_MAP = (
    ("pos", _OUTER / 2),
    ("log", 0.02),
    ("pos", _OUTER / 2),
    ("log", 1.0),
    ("pos", math.pi / 4),
    ("log", 0.05),
    ("lin", _OUTER / 2),
    ("log", 0.1),
    ("lin", 0.02),
    ("pos", _OUTER / 2),
    ("log", 0.3),
    ("lin", _OUTER),
    ("log", 3.0),
    ("pos", math.pi / 2),
    ("lin", 0.5),
)
_LOG_DECADES = 1.5
FORMAT = "hrlkit.follow-weights"
FORMAT_VERSION = 1


def rescale(weights: np.ndarray) -> np.ndarray:
    """Map weights in (-1, 1), shape (..., 15), to the policy parameters (same shape)."""
    w = np.asarray(weights, dtype=float)
    if w.shape[-1] != N_WEIGHTS:
        raise ValueError(f"the Follow policy has {N_WEIGHTS} weights, got an array of shape {w.shape}")
    out = np.empty_like(w)
    for i, (kind, scale) in enumerate(_MAP):
        wi = w[..., i]
        if kind == "lin":
            out[..., i] = scale * wi
        elif kind == "log":
            out[..., i] = scale * 10.0 ** (_LOG_DECADES * wi)
        else:
            out[..., i] = scale * (wi + 1.0)
    return out


class FollowPolicy:
    """The tanh tracking controller; see the module docstring for the formula.

    ``weights`` has shape (15,) for one policy, or (B, 15) for one policy per
    row of the batch (to evaluate many policies in one vectorised run).
    """

    n_weights = N_WEIGHTS

    def __init__(self, weights: Any):
        w = np.asarray(weights, dtype=float)
        if w.ndim not in (1, 2) or w.shape[-1] != N_WEIGHTS:
            raise ValueError(
                f"the Follow policy takes {N_WEIGHTS} weights (or a (B, {N_WEIGHTS}) array), got shape {w.shape}"
            )
        if not np.all(np.isfinite(w)) or np.any(np.abs(w) > 1.0):
            raise ValueError("Follow policy weights must be finite and lie in [-1, 1]")
        self.weights = w
        p = rescale(w)
        #: One entry per parameter (PARAM_NAMES): scalars for one policy, (B,) arrays for a batch.
        self.c = tuple(p[..., i] for i in range(N_WEIGHTS))
        #: The same parameters as Python floats (one policy only): what one car's scalar path uses.
        self.scalars = tuple(float(x) for x in self.c) if w.ndim == 1 else None

    def act(
        self, y_err: np.ndarray, omega_err: np.ndarray, v_y: np.ndarray, v_err: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Steer and throttle in (-1, 1) for arrays of tracking errors (shape (B,))."""
        return follow_law(self.c, y_err, omega_err, v_y, v_err, np.tanh)

    def act_one(self, y_err: float, omega_err: float, v_y: float, v_err: float) -> tuple[float, float]:
        """Steer and throttle for one car, in Python floats (one policy only)."""
        if self.scalars is None:
            raise ValueError("act_one drives one car; this policy holds a batch")
        return follow_law(self.scalars, y_err, omega_err, v_y, v_err, math.tanh)

    def parameters(self) -> dict[str, float]:
        """The rescaled parameters by name (one policy only)."""
        if self.weights.ndim != 1:
            raise ValueError("parameters() describes one policy; this one holds a batch")
        return {name: float(v) for name, v in zip(PARAM_NAMES, rescale(self.weights))}


@dataclass
class FollowWeights:
    """Trained weights as stored on disk: the car they drive and how well."""

    weights: np.ndarray
    car: str
    value: float | None = None
    sim: str | None = None
    info: dict = field(default_factory=dict)

    def policy(self) -> FollowPolicy:
        return FollowPolicy(self.weights)


def save_weights(
    path: str | os.PathLike,
    weights: Any,
    car: str,
    value: float | None = None,
    sim: str | None = None,
    info: dict | None = None,
) -> Path:
    """Write weights as JSON, atomically (a crash never leaves half a file)."""
    w = np.asarray(weights, dtype=float).reshape(-1)
    FollowPolicy(w)  # validate
    data = {
        "format": FORMAT,
        "version": FORMAT_VERSION,
        "car": str(car),
        "weights": [float(x) for x in w],
        "parameters": FollowPolicy(w).parameters(),
        "value": None if value is None else float(value),
        "sim": sim,
        "info": info or {},
    }
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            # repr-exact floats: a loaded policy reproduces its evaluation bit for bit.
            json.dump(data, f, indent=2)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def load_weights(path: str | os.PathLike, car: str | None = None) -> FollowWeights:
    """Read weights saved by :func:`save_weights`; ``car`` checks they are for that car."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CheckpointError(f"{path}: error: Follow weights file not found") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"{path}: error: not a Follow weights file ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise CheckpointError(f"{path}: error: not a Follow weights file (format is not '{FORMAT}')")
    if data.get("version") != FORMAT_VERSION:
        raise CheckpointError(
            f"{path}: error: Follow weights format version {data.get('version')} "
            f"is not supported (expected {FORMAT_VERSION})"
        )
    raw = data.get("weights")
    if (
        not isinstance(raw, list)
        or len(raw) != N_WEIGHTS
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in raw)
    ):
        raise CheckpointError(f"{path}: error: 'weights' must be a list of {N_WEIGHTS} numbers")
    w = np.array(raw, dtype=float)
    if not np.all(np.isfinite(w)) or np.any(np.abs(w) > 1.0):
        raise CheckpointError(f"{path}: error: 'weights' must be finite and lie in [-1, 1]")
    stored_car = data.get("car")
    if not isinstance(stored_car, str) or not stored_car:
        raise CheckpointError(f"{path}: error: 'car' must name the car the weights were trained for")
    if car is not None and stored_car != car:
        raise CheckpointError(f"{path}: error: weights were trained for car '{stored_car}', not '{car}'")
    value = data.get("value")
    return FollowWeights(
        weights=w,
        car=stored_car,
        value=None if value is None else float(value),
        sim=data.get("sim"),
        info=data.get("info") or {},
    )


# -- the policy as a plugin -------------------------------------------------------------


@dataclass(frozen=True)
class FollowControllerSettings:
    """The option of the ``follow`` policy."""

    weights: Any = hrlkit.setting(None, "15 weights in [-1, 1] (a list, or none for all 0)", type="any")


class FollowController:
    """The registered ``follow`` policy: features (Y_err, Omega_err, V_y, V_err) -> (steer, throttle).

    ``weights``: 15 numbers (one policy), a (B, 15) array (one policy per
    column of a batch of feature columns), or None for the centre of the box
    (all weights 0). Called with x of shape (4,) it returns two floats' worth
    of 0-d arrays; with x of shape (4, B), two (B,) arrays.
    """

    n_weights = N_WEIGHTS
    bounds = (-1.0, 1.0)

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        """Takes the fields of :class:`FollowControllerSettings`, positionally or by name."""
        weights = FollowControllerSettings(*args, **kwargs).weights
        self.weights = np.zeros(N_WEIGHTS) if weights is None else np.asarray(weights, dtype=float)
        self.policy = FollowPolicy(self.weights)

    def __call__(self, x):
        x = np.asarray(x, dtype=float)
        if x.shape[0] != 4:
            raise ValueError(f"the follow policy takes 4 inputs (Y_err, Omega_err, V_y, V_err), got {x.shape[0]}")
        return self.policy.act(x[0], x[1], x[2], x[3])


def save_controller_weights(path, weights, value=None, simulator=None, info=None) -> Path:
    """How an optimiser saves trained Follow weights: :func:`save_weights`, car from the simulator."""
    facts = simulator.describe() if simulator is not None else {}
    return save_weights(
        path, weights, car=facts.get("car", "unknown"), value=value, sim=facts.get("physics"), info=info
    )
