"""The pybullet car drives like a car: 60 km/h, brakes, suspension, determinism."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

pytest.importorskip("pybullet")

from hrlkit.plugins.car.presets import load_preset  # noqa: E402
from hrlkit.plugins.car.vehicle_pybullet import PybulletVehicle, car_urdf  # noqa: E402

V60 = 60 / 3.6


@pytest.fixture(scope="module")
def race():
    v = PybulletVehicle("race", batch=1)
    yield v
    v.close()


def test_urdf_has_suspension_steering_and_wheels_with_real_mass():
    preset = load_preset("buggy")
    root = ET.fromstring(car_urdf(preset))
    kinds = [j.get("type") for j in root.iter("joint")]
    assert kinds.count("prismatic") == 4 and kinds.count("revolute") == 2 and kinds.count("continuous") == 4
    mass = sum(float(m.get("value")) for m in root.iter("mass"))
    assert mass == pytest.approx(preset.mass)
    spheres = [s for s in root.iter("sphere")]
    assert len(spheres) == 4 and float(spheres[0].get("radius")) == preset.wheel_radius


def test_car_rests_on_its_suspension_with_the_preset_friction(race):
    race.reset(np.zeros(1), np.zeros((1, 2)))
    assert race.friction() == [pytest.approx(race.car.friction)]
    assert race.z[0] == pytest.approx(race.car.cg_height, abs=0.01)
    assert abs(race.vx[0]) < 0.01


@pytest.mark.parametrize("car", ["race", "buggy"])
def test_pybullet_car_reaches_60_kmh_and_stops_under_full_brake(car):
    v = PybulletVehicle(car, batch=1)
    try:
        t = 0.0
        while v.vx[0] < V60 and t < 12:
            v.step(np.zeros(1), np.ones(1), 0.25)
            t += 0.25
        assert v.vx[0] >= V60 and t < 8.0
        assert abs(v.y[0]) < 0.5 and abs(v.yaw[0]) < 0.02  # straight on flat ground
        v0, x0 = float(v.vx[0]), float(v.x[0])
        while v.vx[0] > 0.05 and t < 20:
            v.step(np.zeros(1), -np.ones(1), 0.25)
            t += 0.25
        distance = float(v.x[0] - x0)
        assert v.vx[0] < 0.05
        assert v0**2 / (2 * v.car.friction * 9.81) < distance < 3 * v0**2 / (2 * v.car.friction * 9.81)
    finally:
        v.close()


def test_steering_turns_the_car_left_and_it_leans_out(race):
    race.reset(np.zeros(1), np.zeros((1, 2)))
    for _ in range(12):
        race.step(np.zeros(1), np.full(1, 0.6), 0.25)
    for _ in range(8):
        race.step(np.full(1, 0.3), np.zeros(1), 0.25)
    assert race.yaw_rate[0] > 0.2 and race.y[0] > 1.0


def test_same_actions_give_the_same_motion_and_cars_do_not_interact():
    actions = [(0.3 * math.sin(k / 3), 0.8 if k < 12 else -0.3) for k in range(24)]
    one = PybulletVehicle("buggy", batch=1)
    two = PybulletVehicle("buggy", batch=2)
    try:
        two.reset(np.array([0.0, 1.5]), np.array([[0.0, 0.0], [0.0, 0.0]]))
        for s, t in actions:
            one.step(np.array([s]), np.array([t]), 0.25)
            two.step(np.array([s, -0.5]), np.array([t, 1.0]), 0.25)
        # car 0 of the pair sees a different neighbour but moves exactly like the lone car
        assert (one.x[0], one.y[0], one.yaw[0], one.vx[0]) == (two.x[0], two.y[0], two.yaw[0], two.vx[0])
        first = (float(one.x[0]), float(one.y[0]))
        one.reset(np.zeros(1), np.zeros((1, 2)))
        for s, t in actions:
            one.step(np.array([s]), np.array([t]), 0.25)
        assert (float(one.x[0]), float(one.y[0])) == first
    finally:
        one.close()
        two.close()


def test_ten_cars_at_once_each_drive_along_their_heading():
    headings = np.linspace(0, 2 * math.pi, 10, endpoint=False)
    v = PybulletVehicle("race", batch=10)
    try:
        v.reset(headings, np.zeros((10, 2)))
        for _ in range(8):
            v.step(np.zeros(10), np.full(10, 0.5), 0.25)
        bearing = np.arctan2(v.y, v.x)
        assert np.all(np.hypot(v.x, v.y) > 5)
        assert np.allclose(np.cos(bearing - headings), 1.0, atol=1e-3)
        assert np.allclose(v.vx, v.vx[0], rtol=1e-3)  # the same car whichever way it faces
    finally:
        v.close()


def test_a_pybullet_run_keeps_stdout_clean_for_json(tmp_path):
    # pybullet's C code prints "argv[0]=" on every connection; `hrlkit run --json` must print JSON alone.
    import json
    import subprocess
    import sys

    from conftest import HIERARCHIES

    out = subprocess.run(
        [sys.executable, "-c", "import sys; from hrlkit.cli import main; sys.exit(main())", "run"]
        + [str(HIERARCHIES / "follow_race.yaml"), "--json", "--quiet", "--no-check"]
        + ["--results-dir", str(tmp_path), "--set", "simulator.params.physics=pybullet"]
        + ["--set", "simulator.params.episodes=1", "--set", "tasks.Follow.learner.params.max_evals=1"]
        + ["--set", "tasks.Follow.learner.params.n_init=1", "--set", "tasks.Follow.learner.params.save_weights=null"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "argv" not in out.stdout and json.loads(out.stdout)["episodes"] == 1


def test_a_restored_pybullet_car_drives_on_as_the_car_it_was():
    """Restored by pose, velocities and road-wheel angle (reset's ``motion``), a car at over 12 m/s in a turn
    drives the next 1.5 s within 5 cm and 5 cm/s of the car it was restored from."""
    v = PybulletVehicle("race", batch=1)
    try:
        v.reset(np.zeros(1), np.zeros((1, 2)))
        for _ in range(10):
            v.step(np.array([0.1]), np.array([1.0]), 0.3)
        assert v.speed[0] > 12.0
        w = PybulletVehicle("race", batch=1)
        try:
            motion = np.array([[v.vx[0], v.vy[0], v.yaw_rate[0], v.steer_angle[0]]])
            w.reset(v.yaw, np.array([[v.x[0], v.y[0]]]), motion=motion)
            for _ in range(5):
                for car in (v, w):
                    car.step(np.array([-0.05]), np.array([0.5]), 0.3)
                assert math.hypot(v.x[0] - w.x[0], v.y[0] - w.y[0]) < 0.05 and abs(v.vx[0] - w.vx[0]) < 0.05
        finally:
            w.close()
    finally:
        v.close()


def test_one_world_of_many_cars_drives_as_a_world_per_car():
    """``world="shared"`` (one client, many bodies that pass through each other, one stepSimulation) gives
    the cars of ``world="own"``: the same to 1e-9 when all drive, within 1 cm when some are held still."""
    rng = np.random.default_rng(3)
    B = 3
    cmds = [(rng.uniform(-0.3, 0.3, B), rng.uniform(-0.2, 1.0, B)) for _ in range(20)]
    for masked in (False, True):
        got = {}
        for world in ("own", "shared"):
            v = PybulletVehicle("race", batch=B, world=world)
            try:
                v.reset(np.zeros(B), np.column_stack([np.zeros(B), 2.0 * np.arange(B)]))  # overlapping as they go
                for k, (steer, throttle) in enumerate(cmds):
                    active = np.array([True, k % 3 != 0, True]) if masked else None
                    v.step(steer, throttle, 0.3, active=active)
                got[world] = np.array([v.x, v.y, v.vx])
            finally:
                v.close()
        assert np.max(np.abs(got["own"] - got["shared"])) <= (0.01 if masked else 1e-9), masked
        assert np.max(got["own"][2]) > 5.0
