"""The car world's hooks: the parking-lot simulator and the Follow policy."""

from __future__ import annotations

import hrlkit
from hrlkit import Component, hookimpl

from .follow import N_WEIGHTS, FollowController, FollowControllerSettings, save_controller_weights
from .parking_lot import ParkingLotSettings, ParkingLotSimulator


@hookimpl
def register_simulators():
    return [
        Component(
            "simulator",
            "parking_lot",
            ParkingLotSimulator,
            settings=ParkingLotSettings,
            doc="the parking-lot round trip of Follow training (thesis §3.2.1) on the numpy or pybullet car",
        )
    ]


@hrlkit.hookimpl
def register_policies():
    return [
        hrlkit.Component(
            "policy",
            "follow",
            FollowController,
            settings=FollowControllerSettings,
            doc="the thesis's 15-weight tanh tracking controller (Fig. 3.1): inputs "
            "[Y_err, Omega_err, V_y, V_err] -> (steer, throttle)",
            extra={
                "n_weights": N_WEIGHTS,
                "bounds": (-1.0, 1.0),
                "batched": True,
                "save_weights": save_controller_weights,
            },
        )
    ]
