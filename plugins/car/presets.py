"""Car presets: the physical parameters of a car, read from a YAML file.

Both vehicle simulators (``vehicle_numpy`` and ``vehicle_pybullet``) are built
from the same :class:`CarPreset`, so one file describes one car everywhere.
A preset file has the sections and keys of :data:`SCHEMA`, all in SI units
(angles in degrees where the key says ``_deg``)::

    name: race
    description: High-powered rear-drive race car, stiff suspension.
    chassis:     {mass: 1150, yaw_inertia: 1700, ...}
    engine:      {power: 290000, max_drive_force: 11000, drive: rear}
    brakes:      {max_force: 16000, front_share: 0.62}
    tyres:       {radius: 0.32, friction: 1.25, cornering_stiffness: 17, ...}
    suspension:  {stiffness: 90000, damping: 7000, anti_roll_front: 35000, ...}
    aero:        {drag_area: 0.70}
    steering:    {max_angle_deg: 30, rate_deg_s: 240}

``load_preset("race")`` finds ``hierarchies/cars/race.yaml``; a path to any
file works too, so a designer adds a car by writing a file. Every problem in a
file (unknown or missing keys, wrong types, impossible values) is reported at
once, each with its file, line and column, as one :class:`hrlkit.ConfigError`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import hrlkit
from hrlkit.errors import ConfigError, Diagnostic, Location, allowed, did_you_mean
from hrlkit.yamlio import load_marked, where

#: Folder of the built-in presets (``hierarchies/cars`` in the source tree).
PRESET_DIR = hrlkit.SHIPPED / "cars"

# A key's check: "pos" > 0, "nonneg" >= 0, "frac" in [0, 1], "drive" a layout name.
_DRIVES = ("rear", "front", "all")

#: section -> key -> (CarPreset field, check, unit and meaning).
SCHEMA: dict[str, dict[str, tuple[str, str, str]]] = {
    "chassis": {
        "mass": ("mass", "pos", "kg, whole car including wheels"),
        "yaw_inertia": ("yaw_inertia", "pos", "kg m^2 about the vertical axis through the CG"),
        "roll_inertia": ("roll_inertia", "pos", "kg m^2 of the sprung mass about the longitudinal axis through the CG"),
        "pitch_inertia": ("pitch_inertia", "pos", "kg m^2 of the sprung mass about the lateral axis through the CG"),
        "wheelbase": ("wheelbase", "pos", "m, front axle to rear axle"),
        "cg_to_front": ("cg_to_front", "pos", "m, CG to front axle (less than the wheelbase)"),
        "cg_height": ("cg_height", "pos", "m above the ground at rest"),
        "track": ("track", "pos", "m, left to right wheel centres"),
        "length": ("length", "pos", "m, body length (pybullet box, drawings)"),
        "width": ("width", "pos", "m, body width"),
        "height": ("height", "pos", "m, body box height"),
    },
    "engine": {
        "power": ("power", "pos", "W, peak power at the wheels"),
        "max_drive_force": ("max_drive_force", "pos", "N, largest tractive force (first-gear torque / wheel radius)"),
        "drive": ("drive", "drive", "driven wheels: rear, front or all"),
    },
    "brakes": {
        "max_force": ("brake_force", "pos", "N, total braking force at full brake (throttle -1)"),
        "front_share": ("brake_front_share", "frac", "fraction of the braking force on the front axle"),
    },
    "tyres": {
        "radius": ("wheel_radius", "pos", "m, rolling radius"),
        "wheel_mass": ("wheel_mass", "pos", "kg of unsprung mass per corner (wheel, hub, brake)"),
        "friction": ("friction", "pos", "peak friction coefficient mu against the ground"),
        "cornering_stiffness": ("cornering_stiffness", "pos", "1/rad, tyre cornering stiffness per newton of load"),
        "load_sensitivity": ("load_sensitivity", "frac", "drop of mu per unit of load above the static load"),
        "rolling_resistance": ("rolling_resistance", "nonneg", "rolling-resistance coefficient (force / weight)"),
    },
    "suspension": {
        "stiffness": ("spring_stiffness", "pos", "N/m of the spring at each wheel"),
        "damping": ("spring_damping", "pos", "N s/m of the damper at each wheel"),
        "anti_roll_front": (
            "anti_roll_front",
            "nonneg",
            "N/m, front anti-roll bar (force per metre of left-right travel difference)",
        ),
        "anti_roll_rear": ("anti_roll_rear", "nonneg", "N/m, rear anti-roll bar"),
        "travel": ("suspension_travel", "pos", "m of travel either side of the static position"),
    },
    "aero": {
        "drag_area": ("drag_area", "nonneg", "m^2, drag coefficient times frontal area (Cd A)"),
    },
    "steering": {
        "max_angle_deg": ("max_steer_deg", "pos", "degrees of road-wheel angle at steer = +-1"),
        "rate_deg_s": ("steer_rate_deg_s", "pos", "degrees per second the road wheels can turn (steering response)"),
    },
}

_TOP_KEYS = ("name", "description", *SCHEMA)


@dataclass(frozen=True)
class CarPreset:
    """The physical parameters of one car (SI units; see :data:`SCHEMA`)."""

    name: str
    description: str
    mass: float
    yaw_inertia: float
    roll_inertia: float
    pitch_inertia: float
    wheelbase: float
    cg_to_front: float
    cg_height: float
    track: float
    length: float
    width: float
    height: float
    power: float
    max_drive_force: float
    drive: str
    brake_force: float
    brake_front_share: float
    wheel_radius: float
    wheel_mass: float
    friction: float
    cornering_stiffness: float
    load_sensitivity: float
    rolling_resistance: float
    spring_stiffness: float
    spring_damping: float
    anti_roll_front: float
    anti_roll_rear: float
    suspension_travel: float
    drag_area: float
    max_steer_deg: float
    steer_rate_deg_s: float
    source: str = "<built in>"

    @property
    def cg_to_rear(self) -> float:
        return self.wheelbase - self.cg_to_front

    @property
    def max_steer(self) -> float:
        """Road-wheel angle at steer = +-1, in radians."""
        return math.radians(self.max_steer_deg)

    @property
    def steer_rate(self) -> float:
        """Steering rate limit, in radians per second."""
        return math.radians(self.steer_rate_deg_s)

    @property
    def drive_front_share(self) -> float:
        """Fraction of the tractive force sent to the front axle."""
        return {"rear": 0.0, "front": 1.0, "all": 0.5}[self.drive]

    def to_dict(self) -> dict[str, Any]:
        """The preset as nested plain data in the file's layout."""
        out: dict[str, Any] = {"name": self.name, "description": self.description}
        for section, keys in SCHEMA.items():
            out[section] = {key: getattr(self, spec[0]) for key, spec in keys.items()}
        return out


def find_preset(name_or_path: str | os.PathLike, search: tuple[Path, ...] = (PRESET_DIR,)) -> Path:
    """The file of a preset given by name (``race``) or by path."""
    text = str(name_or_path)
    path = Path(text)
    if path.suffix in (".yaml", ".yml") or os.sep in text or "/" in text:
        return path
    for folder in search:
        candidate = folder / f"{text}.yaml"
        if candidate.exists():
            return candidate
    names = sorted({p.stem for folder in search if folder.is_dir() for p in folder.glob("*.yaml")})
    raise ConfigError(Diagnostic(None, f"no car preset named '{text}'{did_you_mean(text, names)}; {allowed(names)}"))


def load_preset(name_or_path: str | os.PathLike | CarPreset, search: tuple[Path, ...] = (PRESET_DIR,)) -> CarPreset:
    """Load and validate a preset by name or path (a CarPreset passes through)."""
    if isinstance(name_or_path, CarPreset):
        return name_or_path
    path = find_preset(name_or_path, search)
    return preset_from_data(load_marked(path), str(path))


def _check_number(value: Any, check: str) -> str | None:
    """Why ``value`` is not acceptable for ``check``, or None."""
    if check == "drive":
        if value not in _DRIVES:
            return f"must be one of {', '.join(_DRIVES)}, got '{value}'{did_you_mean(value, _DRIVES)}"
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"must be a number, got {type(value).__name__} '{value}'"
    if not math.isfinite(value):
        return f"must be finite, got {value}"
    if check == "pos" and value <= 0:
        return f"must be positive, got {value}"
    if check == "nonneg" and value < 0:
        return f"must be zero or positive, got {value}"
    if check == "frac" and not 0 <= value <= 1:
        return f"must be between 0 and 1, got {value}"
    return None


def preset_from_data(data: Any, file: str = "<string>") -> CarPreset:
    """Validate parsed preset data (marked or plain) and build a CarPreset."""
    problems: list[Diagnostic] = []

    def loc(container: Any, key: Any = None, value: bool = False) -> Location:
        return where(container, key, value) or Location(file)

    if not isinstance(data, dict):
        raise ConfigError(
            Diagnostic(
                where(data) or Location(file, 1, 1),
                f"a car preset must be a mapping of sections ({', '.join(_TOP_KEYS)})",
            )
        )
    values: dict[str, Any] = {"source": file}
    for key in data:
        if key not in _TOP_KEYS:
            problems.append(
                Diagnostic(loc(data, key), f"unknown key '{key}'{did_you_mean(key, _TOP_KEYS)}; {allowed(_TOP_KEYS)}")
            )
    for key in ("name", "description"):
        if key not in data:
            if key == "name":
                problems.append(Diagnostic(loc(data), "missing key 'name'"))
            values[key] = ""
        elif not isinstance(data[key], str) or (key == "name" and not data[key].strip()):
            problems.append(Diagnostic(loc(data, key, True), f"'{key}' must be a non-empty string"))
        else:
            values[key] = data[key]
    for section, keys in SCHEMA.items():
        block = data.get(section)
        if block is None:
            problems.append(Diagnostic(loc(data), f"missing section '{section}' (keys: {', '.join(keys)})"))
            continue
        if not isinstance(block, dict):
            problems.append(Diagnostic(loc(data, section, True), f"section '{section}' must be a mapping"))
            continue
        for key in block:
            if key not in keys:
                problems.append(
                    Diagnostic(
                        loc(block, key),
                        f"unknown key '{key}' in section '{section}'{did_you_mean(key, keys)}; {allowed(keys)}",
                    )
                )
        for key, (field, check, unit) in keys.items():
            if key not in block:
                problems.append(Diagnostic(loc(block), f"section '{section}' is missing key '{key}' ({unit})"))
                continue
            why = _check_number(block[key], check)
            if why:
                problems.append(Diagnostic(loc(block, key, True), f"{section}.{key} {why}"))
            else:
                values[field] = block[key] if check == "drive" else float(block[key])
    # Relations between keys, checked only when both sides are valid.
    if "cg_to_front" in values and "wheelbase" in values and values["cg_to_front"] >= values["wheelbase"]:
        problems.append(
            Diagnostic(
                loc(data.get("chassis"), "cg_to_front", True),
                f"chassis.cg_to_front ({values['cg_to_front']}) must be less than "
                f"the wheelbase ({values['wheelbase']})",
            )
        )
    if "wheel_mass" in values and "mass" in values and 4 * values["wheel_mass"] >= 0.5 * values["mass"]:
        problems.append(
            Diagnostic(
                loc(data.get("tyres"), "wheel_mass", True),
                f"tyres.wheel_mass ({values['wheel_mass']}) x 4 must be under half the mass",
            )
        )
    if "max_steer_deg" in values and values["max_steer_deg"] >= 60:
        problems.append(
            Diagnostic(
                loc(data.get("steering"), "max_angle_deg", True),
                f"steering.max_angle_deg must be under 60, got {values['max_steer_deg']}",
            )
        )
    if "wheel_radius" in values and "cg_height" in values and values["wheel_radius"] >= values["cg_height"] + 0.5:
        problems.append(
            Diagnostic(loc(data.get("tyres"), "radius", True), "tyres.radius is implausibly large for the CG height")
        )
    if problems:
        raise ConfigError(problems)
    names = {f.name for f in fields(CarPreset)}
    return CarPreset(**{k: v for k, v in values.items() if k in names})
