"""The Gymnasium world's hooks: any Gymnasium environment as a simulator."""

from __future__ import annotations

import hrlkit

from .adapter import GymnasiumSettings, GymnasiumSimulator


@hrlkit.hookimpl
def register_simulators():
    return [
        hrlkit.Component(
            "simulator",
            "gymnasium",
            GymnasiumSimulator,
            settings=GymnasiumSettings,
            doc="wraps any Gymnasium env with a Discrete action space",
        )
    ]
