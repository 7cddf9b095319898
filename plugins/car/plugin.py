"""The car world's hooks: the parking-lot simulator and the Follow policy."""
from __future__ import annotations

from hrlkit import Component, Param, hookimpl
import hrlkit

from .follow import N_WEIGHTS, FollowController, save_controller_weights
from .parking_lot import CONTROL_STEP, EPISODES, LEG_LENGTH, MAX_TIME, ParkingLotSimulator


@hookimpl
def register_simulators():
    P = Param
    return [Component("simulator", "parking_lot", ParkingLotSimulator, [
        P("car", "str", "race", "a car preset: a name under hierarchies/cars/ (race, buggy) or a YAML path"),
        P("physics", "str", "numpy", "the vehicle model: numpy (fast bicycle model) or pybullet",
          choices=("numpy", "pybullet")),
        P("episodes", "int", EPISODES, "evaluation episodes (evenly spaced starting headings)", low=1),
        P("leg_length", "float", LEG_LENGTH, "m from the start to the waypoint", low=20.0),
        P("target_speed_kmh", "float", 60.0, "target speed (km/h)", low=1.0),
        P("control_step", "float", CONTROL_STEP, "seconds per Drive step", low=0.01, high=1.0),
        P("max_time", "float", MAX_TIME, "seconds before an episode fails", low=1.0),
        P("substep", "float", None, "physics substep (s); default: the model's own", low=1e-4),
    ], doc="the parking-lot round trip of Follow training (thesis §3.2.1) on the numpy or pybullet car")]


@hrlkit.hookimpl
def register_policies():
    return [hrlkit.Component("policy", "follow", FollowController,
                      [hrlkit.Param("weights", "any", None, "15 weights in [-1, 1] (a list, or none for all 0)")],
                      doc="the thesis's 15-weight tanh tracking controller (Fig. 3.1): inputs "
                          "[Y_err, Omega_err, V_y, V_err] -> (steer, throttle)",
                      extra={"n_weights": N_WEIGHTS, "bounds": (-1.0, 1.0), "batched": True,
                             "save_weights": save_controller_weights})]

