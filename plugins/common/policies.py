"""Generic parameterised policies."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import hrlkit
from hrlkit.errors import ConfigError


@dataclass(frozen=True)
class LinearTanhSettings:
    weights: list = hrlkit.setting(doc="W row by row, bias last in each row")
    outputs: int = hrlkit.setting(1, "number of outputs", low=1)


class LinearTanhPolicy:
    """a = tanh(W x + b): a small generic controller (rows of W per output)."""

    def __init__(self, **settings) -> None:
        s = LinearTanhSettings(**settings)
        w = np.asarray(s.weights, dtype=float)
        if w.size % s.outputs:
            raise ConfigError(f"{w.size} weights do not split into {s.outputs} outputs")
        self.W = w.reshape(s.outputs, -1)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.append(x, 1.0)
        if self.W.shape[1] != x.size:
            raise ConfigError(f"the policy has {self.W.shape[1] - 1} inputs per output, got {x.size - 1} features")
        return np.tanh(self.W @ x)
