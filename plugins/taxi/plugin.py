"""The taxi world's hooks: Dietterich's 5x5 taxi."""

from __future__ import annotations

import hrlkit

from .taxi import Taxi, TaxiSettings


@hrlkit.hookimpl
def register_simulators():
    return [
        hrlkit.Component(
            "simulator",
            "taxi",
            Taxi,
            settings=TaxiSettings,
            doc="Dietterich's 5x5 Taxi with its rainy and fickle variants",
        )
    ]
