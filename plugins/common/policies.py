"""Generic parameterised policies."""
from __future__ import annotations

import numpy as np

from hrlkit.errors import ConfigError


class LinearTanhPolicy:
    """a = tanh(W x + b): a small generic controller (rows of W per output)."""

    def __init__(self, weights, outputs=1):
        w = np.asarray(weights, dtype=float)
        if w.size % outputs:
            raise ConfigError(f"{w.size} weights do not split into {outputs} outputs")
        self.W = w.reshape(outputs, -1)

    def __call__(self, x):
        x = np.append(x, 1.0)
        if self.W.shape[1] != x.size:
            raise ConfigError(f"the policy has {self.W.shape[1] - 1} inputs per output, got {x.size - 1} features")
        return np.tanh(self.W @ x)
