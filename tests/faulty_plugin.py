"""A test-only plugin: the 5x5 Taxi with a meter, broken on purpose at one step of one episode.

``faulty_taxi`` behaves exactly like ``taxi`` (same generator draws, same
rewards) and adds a float variable ``meter`` (steps driven this episode, in
km). At primitive step ``fault_step`` of training-or-evaluation episode
``fault_episode`` (counting resets from 1) it returns, depending on ``fault``:
a NaN reward, an infinite reward, an exploded meter (1e300) or a NaN meter.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import hrlkit
from hrlkit.plugins.taxi import Taxi, TaxiSettings


@dataclass(frozen=True)
class FaultSettings:
    """What breaks, and when."""

    fault: str = hrlkit.setting(
        "nan_reward", "what breaks", choices=("nan_reward", "inf_reward", "explode", "nan_state")
    )
    fault_episode: int = hrlkit.setting(0, "the episode (counting resets from 1) that breaks; 0: none")
    fault_step: int = hrlkit.setting(1, "the primitive step of that episode that breaks", low=1)


@dataclass(frozen=True)
class FaultyTaxiSettings(TaxiSettings, FaultSettings):
    """The taxi's settings and the fault's; the fault's come first (a dataclass lists the last base's first)."""


class FaultyTaxi(Taxi):
    def __init__(self, *args: Any, **kwargs: Any) -> None:
        s = FaultyTaxiSettings(*args, **kwargs)
        super().__init__(**{f.name: getattr(s, f.name) for f in dataclasses.fields(TaxiSettings)})
        self.settings = s
        self.fault, self.fault_episode, self.fault_step = s.fault, s.fault_episode, s.fault_step
        self.variables = tuple(self.variables) + (hrlkit.Variable("meter", "float", doc="km driven"),)
        self.deterministic = False  # the meter never repeats, and the fault depends on a counter
        self.resets = 0
        self.steps = 0

    def reset(self, rng, start=None):
        self.resets += 1
        self.steps = 0
        return super().reset(rng, start[:4] if start is not None else None) + (0.0,)

    def step(self, action, args=None):
        s2, r, done, secs = super().step(action, args)
        self.steps += 1
        meter = 0.1 * self.steps
        if self.resets == self.fault_episode and self.steps == self.fault_step:
            if self.fault == "nan_reward":
                r = float("nan")
            elif self.fault == "inf_reward":
                r = float("-inf")
            elif self.fault == "explode":
                meter = 1e300
            elif self.fault == "nan_state":
                meter = float("nan")
        return s2 + (meter,), r, done, secs


@hrlkit.hookimpl
def register_simulators():
    return [
        hrlkit.Component(
            "simulator",
            "faulty_taxi",
            FaultyTaxi,
            settings=FaultyTaxiSettings,
            doc="the 5x5 Taxi with a meter, broken on purpose (tests)",
        )
    ]
