"""The numpy bicycle model behaves like a car, and car presets are validated."""

import math

import numpy as np
import pytest

from hrlkit.errors import ConfigError
from hrlkit.plugins.car.presets import SCHEMA, load_preset, preset_from_data
from hrlkit.plugins.car.vehicle_numpy import BRAKE_LIMIT, G, NumpyVehicle
from hrlkit.yamlio import loads_marked

V60 = 60 / 3.6


def drive_straight(v: NumpyVehicle, throttle: float, seconds: float, dt: float = 0.25) -> list[float]:
    speeds = []
    for _ in range(int(round(seconds / dt))):
        v.step(np.zeros(v.batch), np.full(v.batch, throttle), dt)
        speeds.append(float(v.vx[0]))
    return speeds


def accelerate_to(v: NumpyVehicle, speed: float) -> None:
    while v.vx[0] < speed:
        v.step(np.zeros(v.batch), np.ones(v.batch), 0.05)


@pytest.mark.parametrize("car", ["race", "buggy"])
def test_coasting_car_slows_by_drag_and_rolling_resistance_only(car):
    v = NumpyVehicle(car, batch=1)
    p = v.car
    accelerate_to(v, 25.0)
    v0, x0 = float(v.vx[0]), float(v.x[0])
    T = 10.0
    drive_straight(v, 0.0, T)
    # m dv/dt = -(1/2 rho CdA v^2 + Crr m g): v(t) = sqrt(c/k) tan(atan(v0 sqrt(k/c)) - sqrt(k c) t)
    k = 0.5 * 1.225 * p.drag_area / p.mass
    c = p.rolling_resistance * G
    expected = math.sqrt(c / k) * math.tan(math.atan(v0 * math.sqrt(k / c)) - math.sqrt(k * c) * T)
    assert float(v.vx[0]) == pytest.approx(expected, rel=2e-3)
    # Nothing else happens: no sideways motion, no yaw, the car rolls straight on.
    assert abs(v.y[0]) < 1e-9 and abs(v.vy[0]) < 1e-9 and abs(v.yaw_rate[0]) < 1e-9
    assert v.x[0] > x0


@pytest.mark.parametrize("car", ["race", "buggy"])
def test_full_brake_stops_the_car_in_a_plausible_distance_and_holds_it(car):
    v = NumpyVehicle(car, batch=1)
    p = v.car
    accelerate_to(v, V60)
    v0, x0 = float(v.vx[0]), float(v.x[0])
    t = 0.0
    while v.vx[0] > 0 and t < 10:
        v.step(np.zeros(1), -np.ones(1), 0.05)
        t += 0.05
    distance = float(v.x[0] - x0)
    assert v.vx[0] == 0.0 and t < 5.0
    best = v0**2 / (2 * p.friction * G)  # no car out-brakes its tyres' friction
    limit = min(p.brake_force / p.mass, BRAKE_LIMIT * p.friction * G)
    assert best < distance < 1.5 * v0**2 / (2 * limit)
    x_stop = float(v.x[0])
    drive_straight(v, -1.0, 3.0)  # brakes hold a stopped car; they never push it back
    assert v.x[0] == x_stop and v.vx[0] == 0.0


def test_engine_power_limits_the_energy_delivered():
    v = NumpyVehicle("buggy", batch=1)
    p = v.car
    accelerate_to(v, 15.0)
    e0, x0 = 0.5 * p.mass * float(v.vx[0]) ** 2, float(v.x[0])
    T = 10.0
    speeds = drive_straight(v, 1.0, T, dt=0.05)
    e1 = 0.5 * p.mass * float(v.vx[0]) ** 2
    # Losses are at least rolling resistance over the distance; add the smallest drag.
    distance = float(v.x[0] - x0)
    losses = (p.rolling_resistance * p.mass * G + 0.5 * 1.225 * p.drag_area * 15**2) * distance
    assert e1 - e0 + losses <= p.power * T * 1.01
    assert speeds[-1] > 15.0


def test_presets_differ_in_acceleration_top_speed_roll_and_steering_response():
    stats = {}
    for car in ("race", "buggy"):
        v = NumpyVehicle(car, batch=1)
        t = 0.0
        while v.vx[0] < 100 / 3.6:
            v.step(np.zeros(1), np.ones(1), 0.05)
            t += 0.05
        top = drive_straight(v, 1.0, 60.0)[-1]
        # Steady turn at 15 m/s, then a step of steer from straight running.
        v.reset(np.zeros(1), np.zeros((1, 2)))
        accelerate_to(v, 15.0)
        for _ in range(60):
            v.step(np.full(1, 0.15), np.clip((15 - v.vx) * 0.5, -1, 1), 0.25)
        roll = abs(float(v.roll[0]))
        v.reset(np.zeros(1), np.zeros((1, 2)))
        accelerate_to(v, 10.0)
        hold = lambda v=v: np.clip((10 - v.vx) * 0.5, -1, 1)  # noqa: E731
        v.step(np.full(1, 0.4), hold(), 0.25)
        first = float(v.yaw_rate[0])
        for _ in range(12):
            v.step(np.full(1, 0.4), hold(), 0.25)
        stats[car] = dict(t100=t, top=top, roll=roll, response=first / float(v.yaw_rate[0]))
    race, buggy = stats["race"], stats["buggy"]
    assert race["t100"] < 0.6 * buggy["t100"]
    assert race["top"] > 1.5 * buggy["top"]
    assert buggy["roll"] > 5 * race["roll"]
    assert race["response"] > 0.8 and buggy["response"] < 0.7 * race["response"], stats


def test_cars_in_a_batch_are_independent_and_rotation_invariant():
    headings = np.array([0.0, 1.0, -2.0, math.pi])
    v = NumpyVehicle("race", batch=4)
    v.reset(headings, np.zeros((4, 2)))
    for k in range(30):
        v.step(np.full(4, 0.2 * math.sin(k / 5)), np.full(4, 0.6), 0.25)
    # Each car's path is car 0's path rotated by its heading.
    r = np.hypot(v.x, v.y)
    bearing = np.arctan2(v.y, v.x) - headings
    assert np.allclose(r, r[0], rtol=1e-9)
    assert np.allclose(np.cos(bearing), math.cos(bearing[0])) and np.allclose(np.sin(bearing), math.sin(bearing[0]))
    assert np.allclose(v.vx, v.vx[0]) and np.allclose(v.yaw - headings, v.yaw[0] - headings[0])


def test_inactive_cars_are_frozen():
    v = NumpyVehicle("buggy", batch=2)
    v.step(np.zeros(2), np.ones(2), 1.0)
    x = v.x.copy()
    v.step(np.zeros(2), np.ones(2), 1.0, active=np.array([True, False]))
    assert v.x[0] > x[0] and v.x[1] == x[1]


def test_a_stopped_car_with_full_lock_does_not_creep():
    v = NumpyVehicle("race", batch=1)
    for _ in range(20):
        v.step(np.ones(1), np.zeros(1), 0.25)
    assert v.x[0] == 0 and v.y[0] == 0 and v.yaw[0] == 0


def test_full_lock_at_walking_pace_turns_on_the_kinematic_radius():
    v = NumpyVehicle("buggy", batch=1)
    accelerate_to(v, 2.0)
    for _ in range(20):
        v.step(np.ones(1), np.zeros(1) + 0.05, 0.25)
    radius = float(v.vx[0] / v.yaw_rate[0])
    assert radius == pytest.approx(v.car.wheelbase / math.tan(v.car.max_steer), rel=0.05)


# -- presets -------------------------------------------------------------------


def test_builtin_presets_load():
    race, buggy = load_preset("race"), load_preset("buggy")
    assert race.power > 4 * buggy.power and race.spring_stiffness > 5 * buggy.spring_stiffness
    assert race.to_dict()["engine"]["drive"] == "rear"


def preset_text(**changes) -> str:
    data = load_preset("race").to_dict()
    for dotted, value in changes.items():
        section, key = dotted.split("__")
        if value is None:
            del data[section][key]
        else:
            data[section][key] = value
    import yaml

    return yaml.safe_dump(data, sort_keys=False)


def test_preset_errors_are_reported_together_with_lines():
    text = preset_text(chassis__mass=-5, tyres__friction="grippy", engine__drive="rwd") + "aero2: {}\n"
    text = text.replace("stiffness: 90000", "stifness: 90000")
    with pytest.raises(ConfigError) as err:
        preset_from_data(loads_marked(text, "mycar.yaml"), "mycar.yaml")
    msgs = [str(d) for d in err.value.diagnostics]
    joined = "\n".join(msgs)
    assert "chassis.mass must be positive, got -5" in joined
    assert "tyres.friction must be a number" in joined
    assert "engine.drive must be one of rear, front, all, got 'rwd'" in joined
    assert "unknown key 'stifness' in section 'suspension' (did you mean 'stiffness'?)" in joined
    assert "unknown key 'aero2'" in joined and "(did you mean 'aero'?)" in joined
    assert "missing key 'stiffness'" in joined
    assert all(m.startswith("mycar.yaml:") for m in msgs)
    line = next(m for m in msgs if "chassis.mass" in m)
    mass_line = 1 + text.splitlines().index(next(s for s in text.splitlines() if "mass: -5" in s))
    assert line.startswith(f"mycar.yaml:{mass_line}:")


def test_preset_rejects_impossible_geometry(tmp_path):
    path = tmp_path / "odd.yaml"
    path.write_text(preset_text(chassis__cg_to_front=3.0, tyres__wheel_mass=400))
    with pytest.raises(ConfigError) as err:
        load_preset(path)
    text = str(err.value)
    assert "must be less than the wheelbase" in text and "under half the mass" in text


def test_unknown_preset_name_suggests_the_closest():
    with pytest.raises(ConfigError, match="did you mean 'buggy'"):
        load_preset("bugy")


def test_a_designer_adds_a_car_by_writing_a_file(tmp_path):
    path = tmp_path / "van.yaml"
    path.write_text(preset_text(chassis__mass=2200, engine__power=90000).replace("name: race", "name: van"))
    van = load_preset(path)
    assert van.name == "van" and van.mass == 2200
    v = NumpyVehicle(van, batch=1)
    drive_straight(v, 1.0, 5.0)
    assert 0 < v.vx[0] < NumpyVehicle("race", batch=1).car.power


def test_schema_covers_every_preset_field():
    from dataclasses import fields

    from hrlkit.plugins.car.presets import CarPreset

    covered = {spec[0] for keys in SCHEMA.values() for spec in keys.values()}
    assert covered == {f.name for f in fields(CarPreset)} - {"name", "description", "source"}
