"""The car world: car presets, the numpy and pybullet vehicles, tracking errors, the Follow law, the parking lot.

What other worlds (the city's driving taxi) and users may import is listed in
``__all__``; everything else in this package is its own business.
"""

from .follow import N_WEIGHTS, FollowPolicy, FollowWeights, follow_law, load_weights, rescale, save_weights
from .parking_lot import (
    LEG_LENGTH,
    TRAJECTORY_COLUMNS,
    EvalResult,
    ParkingLot,
    ParkingLotSimulator,
    evaluate,
    evaluate_many,
    make_pool,
    make_simulator,
)
from .presets import PRESET_DIR, CarPreset, load_preset
from .tracking import ARRAY, SCALAR, line_errors, reached, tracking_errors, wrap_angle
from .vehicle_numpy import NumpyVehicle
from .vehicle_pybullet import PybulletVehicle

__all__ = [
    "N_WEIGHTS",
    "FollowPolicy",
    "FollowWeights",
    "follow_law",
    "load_weights",
    "rescale",
    "save_weights",
    "ARRAY",
    "SCALAR",
    "line_errors",
    "reached",
    "tracking_errors",
    "wrap_angle",
    "LEG_LENGTH",
    "TRAJECTORY_COLUMNS",
    "EvalResult",
    "ParkingLot",
    "ParkingLotSimulator",
    "evaluate",
    "evaluate_many",
    "make_pool",
    "make_simulator",
    "CarPreset",
    "PRESET_DIR",
    "load_preset",
    "NumpyVehicle",
    "PybulletVehicle",
]
