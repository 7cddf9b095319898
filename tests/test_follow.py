"""The Follow policy, the parking-lot scenario and its evaluation."""

import json
import math

import numpy as np
import pytest

from hrlkit.errors import CheckpointError
from hrlkit.plugins.car.follow import N_WEIGHTS, FollowPolicy, load_weights, rescale, save_weights
from hrlkit.plugins.car.parking_lot import (
    ARRIVE_RADIUS,
    MAX_STEP_COST,
    TARGET_SPEED,
    V_SCALE,
    Y_SCALE,
    ParkingLot,
    evaluate,
    evaluate_many,
    start_headings,
    step_cost,
)
from hrlkit.plugins.car.tracking import reached, tracking_errors, wrap_angle

# Weights found by a short differential-evolution run on the numpy model (see
# docs/vehicles.md, "Is a good policy findable?"), one set per car.
TRAINED = {
    "race": [
        0.5475717045,
        -0.7839060403,
        0.8353792785,
        -0.1690321708,
        0.0101209739,
        0.3590996376,
        0.9358833229,
        0.1245385081,
        -0.3329985064,
        -0.7687642110,
        0.4217887760,
        0.9865745261,
        -0.0144854443,
        0.3494121649,
        0.0473051559,
    ],
    "buggy": [
        0.1996775883,
        -0.3339661848,
        0.2545529646,
        -0.1179525960,
        -0.3292871352,
        0.2494257069,
        0.6118714582,
        -0.8996164712,
        0.4963793112,
        0.9643008829,
        -0.7375106311,
        -0.1989631865,
        0.2426170666,
        0.7200495072,
        0.4232586385,
    ],
}


def test_wrap_angle_maps_to_minus_pi_exclusive_pi_inclusive():
    a = np.array([0.0, math.pi, -math.pi, 3 * math.pi, -0.5, 2 * math.pi + 0.25])
    assert np.allclose(wrap_angle(a), [0.0, math.pi, math.pi, math.pi, -0.5, 0.25])


def test_tracking_errors_are_in_trajectory_coordinates():
    # A line from (10, 0) to (10, 100) (heading north); a car at (8, 30) heading north-east.
    start, end = np.array([[10.0, 0.0]]), np.array([[10.0, 100.0]])
    s, y_err, omega, v_err, v_y, length = tracking_errors(
        np.array([8.0]),
        np.array([30.0]),
        np.array([math.pi / 4]),
        np.array([10.0]),
        np.array([0.5]),
        start,
        end,
        TARGET_SPEED,
    )
    assert s[0] == pytest.approx(30) and length[0] == pytest.approx(100)
    assert y_err[0] == pytest.approx(2.0)  # 2 m to the left of the line
    assert omega[0] == pytest.approx(-math.pi / 4)  # pointing 45 degrees right of it
    assert v_err[0] == pytest.approx(10 - TARGET_SPEED) and v_y[0] == 0.5


def test_waypoint_is_reached_near_the_line_at_or_past_its_end():
    s, y = np.array([150.0, 196.0, 230.0, 199.0]), np.array([0.0, 4.0, -1.0, 7.0])
    assert list(reached(s, y, 200.0, ARRIVE_RADIUS)) == [False, True, True, False]


def test_step_cost_is_eq_4_1_with_bounded_normalised_errors():
    assert step_cost(0.0, 0.0, 0.0, 0.0, 0.0) == 0.0
    assert step_cost(Y_SCALE, 0.0, 0.0, 0.0, 0.0) == pytest.approx(math.tanh(1.0) ** 2)
    assert step_cost(0.0, -V_SCALE, 0.0, 0.0, 0.0) == pytest.approx(0.95 * math.tanh(1.0) ** 2)
    assert Y_SCALE == 0.5 and V_SCALE == pytest.approx(0.1 * TARGET_SPEED)  # the goal's tolerances
    assert step_cost(0.0, 0.0, 0.0, 1.0, -1.0) == pytest.approx(1.0)  # 0.5 a'a
    assert step_cost(1e6, -1e6, math.pi, 1.0, 1.0) == pytest.approx(MAX_STEP_COST, rel=1e-3)


def test_start_headings_are_evenly_spaced():
    h = start_headings(10)
    assert h[0] == 0 and np.allclose(np.diff(h), 2 * math.pi / 10) and h[5] == pytest.approx(math.pi)


def test_policy_outputs_are_in_range_and_mirror_symmetric():
    rng = np.random.default_rng(3)
    w = rng.uniform(-1, 1, N_WEIGHTS)
    w[8] = 0.0  # no steering bias
    pol = FollowPolicy(w)
    y, om, vy, ve = (rng.normal(0, 3, 50) for _ in range(4))
    s1, t1 = pol.act(y, om, vy, ve)
    s2, t2 = pol.act(-y, -om, -vy, ve)
    assert np.all(np.abs(s1) < 1) and np.all(np.abs(t1) < 1)
    assert np.allclose(s1, -s2) and np.allclose(t1, t2)  # mirrored errors, mirrored steering


def test_rescaling_matches_the_documented_formula():
    p = rescale(np.array([-1, -1, 1, 0, 1, 0, -1, 0, 1, 0, 1, 1, -1, 1, -1.0]))
    assert p[0] == 0 and p[1] == pytest.approx(0.02 * 10**-1.5)
    assert p[2] == pytest.approx(3) and p[3] == pytest.approx(1) and p[4] == pytest.approx(math.pi / 2)
    assert p[6] == -1.5 and p[8] == pytest.approx(0.02) and p[9] == pytest.approx(1.5)
    assert p[10] == pytest.approx(0.3 * 10**1.5) and p[11] == 3 and p[12] == pytest.approx(3 * 10**-1.5)
    assert p[13] == pytest.approx(math.pi) and p[14] == -0.5


def test_policy_can_brake_when_facing_backwards_and_steers_toward_the_line():
    w = np.zeros(N_WEIGHTS)
    w[11] = -1.0  # A5 = -3: brake when |Omega| > Theta = pi/2
    pol = FollowPolicy(w)
    zero = np.zeros(1)
    steer, _ = pol.act(np.array([3.0]), zero, zero, zero)
    assert steer[0] < 0  # left of the line: steer right
    steer, _ = pol.act(zero, np.array([0.3]), zero, zero)
    assert steer[0] < 0  # pointing left of it: steer right
    _, t_ahead = pol.act(zero, zero, zero, zero)
    _, t_back = pol.act(zero, np.array([math.pi - 0.1]), zero, zero)
    _, t_slow = pol.act(zero, zero, zero, np.array([-10.0]))
    assert abs(t_ahead[0]) < 1e-3 and t_back[0] < -0.9 and t_slow[0] > 0.5


def test_policy_rejects_wrong_weights():
    with pytest.raises(ValueError, match="15 weights"):
        FollowPolicy(np.zeros(14))
    with pytest.raises(ValueError, match="lie in"):
        FollowPolicy(np.full(15, 1.5))


@pytest.mark.parametrize("car", ["race", "buggy"])
def test_trained_policy_completes_every_round_trip_on_the_numpy_model(car):
    r = evaluate(TRAINED[car], car)
    assert r.completed_round_trips == 10 and r.meets_goal(), r.summary()
    assert r.mean_abs_y_err < 0.5 and abs(r.mean_speed_on_straights - TARGET_SPEED) < 0.1 * TARGET_SPEED
    # Trajectories go out to the waypoint and back to the start.
    for tr in r.trajectories:
        assert tr[:, 1].max() > 195 and abs(tr[-1, 1]) < 10 and abs(tr[-1, 2]) < 10


def test_one_set_of_weights_does_not_serve_both_cars():
    both = np.array([TRAINED["race"], TRAINED["buggy"]])
    on_race, on_buggy = evaluate_many(both, "race"), evaluate_many(both, "buggy")
    # Each car's own weights are clearly better on it (values are negative: 1.2x the cost) ...
    assert on_race[1].value < 1.2 * on_race[0].value and on_buggy[0].value < 1.2 * on_buggy[1].value
    # ... and the buggy's weights do not drive the race car well enough.
    assert on_race[0].meets_goal() and on_buggy[1].meets_goal() and not on_race[1].meets_goal()


def test_a_random_policy_fails_and_scores_worse():
    w = np.random.default_rng(7).uniform(-1, 1, N_WEIGHTS)
    r = evaluate(w, "race", record=False)
    good = evaluate(TRAINED["race"], "race", record=False)
    assert r.completed_round_trips < 10 and r.value < good.value


def test_saved_policy_reproduces_its_evaluation_exactly(tmp_path):
    r = evaluate(TRAINED["race"], "race", record=False)
    path = save_weights(tmp_path / "follow_race.json", TRAINED["race"], car="race", value=r.value, sim="numpy")
    loaded = load_weights(path, car="race")
    assert loaded.car == "race" and loaded.value == r.value
    again = evaluate(loaded.weights, loaded.car, record=False)
    assert again.value == r.value and again.sim_steps == r.sim_steps
    assert np.array_equal(loaded.weights, np.asarray(TRAINED["race"]))


def test_loading_bad_weight_files_names_the_file(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(CheckpointError, match="bad.json"):
        load_weights(bad)
    short = tmp_path / "short.json"
    short.write_text(json.dumps({"format": "hrlkit.follow-weights", "version": 1, "car": "race", "weights": [0.1]}))
    with pytest.raises(CheckpointError, match="15 numbers"):
        load_weights(short)
    good = save_weights(tmp_path / "w.json", np.zeros(15), car="buggy")
    with pytest.raises(CheckpointError, match="trained for car 'buggy', not 'race'"):
        load_weights(good, car="race")
    with pytest.raises(CheckpointError, match="not found"):
        load_weights(tmp_path / "missing.json")


def test_evaluate_many_equals_separate_evaluations():
    W = np.array([TRAINED["buggy"], np.random.default_rng(1).uniform(-1, 1, N_WEIGHTS)])
    batch = evaluate_many(W, "buggy")
    for w, b in zip(W, batch):
        one = evaluate(w, "buggy", record=False)
        assert b.value == pytest.approx(one.value, rel=1e-12)
        assert b.completed_round_trips == one.completed_round_trips and b.sim_steps == one.sim_steps
        assert b.mean_abs_y_err == pytest.approx(one.mean_abs_y_err, nan_ok=True)


def test_cars_that_do_not_finish_score_below_one_that_does():
    from hrlkit.plugins.car.vehicle_numpy import NumpyVehicle

    lot = ParkingLot()
    good = lot.run(FollowPolicy(TRAINED["race"]), NumpyVehicle("race", batch=1), np.zeros(1))
    # No feedback, only the small steering trim: the car drives off on a wide arc and never returns.
    circling = np.zeros(N_WEIGHTS)
    circling[8], circling[14] = 1.0, 1.0
    circling[0] = circling[2] = circling[4] = circling[9] = -1.0  # no feedback at all
    # No throttle at all: the car never leaves the start.
    parked = np.zeros(N_WEIGHTS)
    parked[9], parked[14] = -1.0, -1.0
    worst = -MAX_STEP_COST * (lot.max_steps + (3 * lot.leg_length + lot.lost_distance) / (TARGET_SPEED * 0.25))
    for w in (circling, parked):
        out = lot.run(FollowPolicy(w), NumpyVehicle("race", batch=2), np.array([0.0, 1.0]))
        assert not out["completed"].any()
        assert np.all(out["values"] < good["values"][0]) and np.all(out["values"] >= worst)
    # The more of the trip a car did, the less it loses: a parked car loses the most.
    parked_out = lot.run(FollowPolicy(parked), NumpyVehicle("race", batch=1), np.zeros(1))
    assert parked_out["values"][0] < -MAX_STEP_COST * 2 * lot.leg_length / (TARGET_SPEED * 0.25)


def test_pybullet_evaluation_is_the_same_in_one_or_two_processes():
    pytest.importorskip("pybullet")
    scenario = {"leg_length": 40.0, "max_time": 15.0}
    one = evaluate(TRAINED["buggy"], "buggy", sim="pybullet", episodes=2, workers=1, scenario=scenario)
    two = evaluate(TRAINED["buggy"], "buggy", sim="pybullet", episodes=2, workers=2, scenario=scenario)
    assert one.value == two.value and np.array_equal(one.episode_values, two.episode_values)
    assert one.sim_steps == two.sim_steps > 0
