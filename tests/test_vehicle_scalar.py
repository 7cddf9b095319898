"""One car in Python floats (``NumpyVehicle.step_one``) is the vectorised car, and live driving is its fast path."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from conftest import DATA
from hrlkit.plugins.car.vehicle_numpy import NumpyVehicle
from hrlkit.plugins.city.drive import DRIVE, VX, YAW, CityDrive, X, Y


@pytest.mark.parametrize("car", ["race", "buggy"])
def test_one_car_in_floats_drives_as_the_vectorised_car(car):
    """1,200 random control steps (hard braking, full throttle, full lock, from rest and at speed): the same
    states to 1e-9 relative, every step, though each path integrates on from its own state."""
    rng = np.random.default_rng(1)
    v = NumpyVehicle(car, batch=1)
    v.reset(np.array([0.4]), np.array([[3.0, -2.0]]))
    state = tuple(float(getattr(v, k)[0]) for k in NumpyVehicle.STATE)
    fastest = 0.0
    for i in range(1200):
        steer = float(rng.uniform(-1, 1))
        throttle = 1.0 if i % 200 < 120 else float(rng.uniform(-1, 1))  # long pulls reach speed
        v.step(np.array([steer]), np.array([throttle]), 0.3)
        state = v.step_one(state, steer, throttle, 0.3)
        ref = np.array([getattr(v, k)[0] for k in NumpyVehicle.STATE])
        np.testing.assert_allclose(state, ref, rtol=1e-9, atol=1e-9)
        fastest = max(fastest, float(np.hypot(ref[3], ref[4])))
    assert fastest > 10.0  # the drive was not a crawl


def test_a_batch_of_cars_each_drives_as_one_car_alone():
    """Five cars with their own commands, some held still by ``active``: each row is its own car in floats,
    and arrays a caller kept from before a step keep their values (every step makes new ones)."""
    rng = np.random.default_rng(2)
    v = NumpyVehicle("race", batch=5)
    v.reset(rng.uniform(-3, 3, 5), rng.uniform(-50, 50, (5, 2)))
    states = [tuple(float(getattr(v, k)[i]) for k in NumpyVehicle.STATE) for i in range(5)]
    for _ in range(300):
        steer, throttle = rng.uniform(-1, 1, 5), np.where(rng.random(5) < 0.7, 1.0, rng.uniform(-1, 1, 5))
        active = rng.random(5) < 0.8
        kept = [getattr(v, k) for k in NumpyVehicle.STATE]
        copies = [a.copy() for a in kept]
        v.step(steer, throttle, 0.3, active=active)
        assert all(np.array_equal(a, c) for a, c in zip(kept, copies))
        states = [v.step_one(st, steer[j], throttle[j], 0.3) if active[j] else st for j, st in enumerate(states)]
        ref = np.array([[getattr(v, k)[j] for k in NumpyVehicle.STATE] for j in range(5)])
        np.testing.assert_allclose(np.array(states), ref, rtol=1e-9, atol=1e-9)
    assert float(np.max(v.speed)) > 10.0


def test_one_car_in_floats_leaves_the_batch_alone():
    v = NumpyVehicle("race", batch=3)
    before = [getattr(v, k).copy() for k in NumpyVehicle.STATE]
    v.step_one(tuple(0.0 for _ in NumpyVehicle.STATE), 0.2, 1.0, 0.3)
    assert all(np.array_equal(a, getattr(v, k)) for a, k in zip(before, NumpyVehicle.STATE))


def test_live_driving_is_the_default_and_atlas_is_named():
    live = CityDrive(DATA / "maps" / "ladder.yaml")
    assert not live.atlas and live.describe()["driving"] == "live"
    atlas = CityDrive(DATA / "maps" / "ladder.yaml", driving="atlas")
    assert atlas.describe()["driving"] == "atlas" and atlas.describe()["optimum_of"] == "this atlas (exact)"
    # Live driving's yardstick is the atlas's of the same car (the snap aside); none where noise makes it an
    # expectation nobody computed.
    assert live.optimal_return() == atlas.optimal_return() > 0
    start = (3, 1, 2)
    assert live.optimal_return_from(start) == atlas.optimal_return_from(start)
    assert live.sim_steps_precomputed == 0  # the twin drove the atlas, not the live simulator
    assert CityDrive(DATA / "maps" / "ladder.yaml", steer_noise=0.1).optimal_return() is None


def test_live_driving_integrates_every_step():
    """A live Drive step is the car's physics from its exact state: no recorded legs, no replay, no snap."""
    sim = CityDrive(DATA / "maps" / "ladder.yaml")
    sim.reset(np.random.default_rng(0), start=(1, 2, 3))
    car = NumpyVehicle(sim.car_name, batch=1)
    car.reset(np.array([sim._state[YAW]]), np.array([[sim._state[X], sim._state[Y]]]))
    for _ in range(20):
        s, r, done, _ = sim.step(DRIVE, (0.05, 1.0))
        car.step(np.array([0.05]), np.array([1.0]), sim.step_seconds)
    assert sim.sim_steps_precomputed == 0 and sim.legs[0] == []
    np.testing.assert_allclose([s[X], s[Y], s[YAW], s[VX]], [car.x[0], car.y[0], car.yaw[0], car.vx[0]], atol=1e-8)
    assert s[VX] > 10.0  # 6 s of full throttle


def test_grip_noise_with_pybullet_in_a_file_is_one_line_and_exit_2(tmp_path):
    from conftest import HIERARCHIES

    cmd = [sys.executable, "-m", "hrlkit.cli", "run", str(HIERARCHIES / "vancouver.yaml"), "--results-dir"]
    cmd += [str(tmp_path), "--set", "simulator.params.vehicle=pybullet", "--set", "simulator.params.driving=live"]
    proc = subprocess.run(cmd + ["--set", "simulator.params.grip_noise=0.1", "--quiet"], capture_output=True,
                          text=True, timeout=120)  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "grip_noise needs the numpy car" in lines[0], proc.stderr
    assert not any(tmp_path.iterdir())  # nothing written


def test_a_cars_motion_does_not_depend_on_its_batch():
    """The same car alone and as the third of 17: the same floats, bit for bit (no sum whose order depends on
    the batch's size, as a BLAS matrix product's does)."""
    rng = np.random.default_rng(4)
    alone, many = NumpyVehicle("race", batch=1), NumpyVehicle("race", batch=17)
    alone.reset(np.array([0.3]), np.array([[1.0, 2.0]]))
    many.reset(np.full(17, 0.3), np.tile([1.0, 2.0], (17, 1)))
    for _ in range(200):
        steer, throttle = rng.uniform(-1, 1, 17), rng.uniform(-1, 1, 17)
        many.step(steer, throttle, 0.3)
        alone.step(steer[2:3], throttle[2:3], 0.3)
    assert all(getattr(many, k)[2] == getattr(alone, k)[0] for k in NumpyVehicle.STATE)
