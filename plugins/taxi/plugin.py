"""The taxi world's hooks: Dietterich's 5x5 taxi."""
from __future__ import annotations

import hrlkit

from .taxi import Taxi

@hrlkit.hookimpl
def register_simulators():
    return [hrlkit.Component("simulator", "taxi", Taxi, params=[
        hrlkit.Param("rainy", "bool", False, "moves slip sideways with probability 0.2 (Dietterich's stochastic taxi)"),
        hrlkit.Param("fickle", "bool", False, "the passenger may change destination once after pickup"),
        hrlkit.Param("max_steps", "int", 200, "steps after which an episode is cut", low=1),
        hrlkit.Param("continuing", "bool", False, "a delivery brings a new passenger (at another stand than "
                     "the one just served) instead of ending the episode"),
    ], doc="Dietterich's 5x5 Taxi with its rainy and fickle variants")]

