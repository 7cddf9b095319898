"""The continuous city taxi: the car drives the streets with the trained Follow, parks, and learns routes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import DATA, HIERARCHIES
from hrlkit.errors import ConfigError
from hrlkit.job import train_run
from hrlkit.loader import load_hierarchy
from hrlkit.plugins.city.drive import DRIVE, LAST, PICKUP, STOPPED, TAXI, VX, CityDrive, FollowEdge, X, Y

LADDER = DATA / "maps" / "ladder.yaml"


class _Node:
    params = ("WP",)
    name = "Follow"
    children = [None]


class _Ctx:
    def __init__(self, sim):
        self.simulator, self.base_dir = sim, HIERARCHIES


def drive_to(sim, follow, wp, limit=200):
    """Run Follow(wp) from the current state until TaxiLoc == wp; return (steps, states)."""
    s, states = sim._state, []
    for step in range(1, limit + 1):
        _, args = follow.act(s, (wp,), None)
        s, r, done, secs = sim.step(DRIVE, args)
        assert r == -0.75 and secs == pytest.approx(0.3)
        states.append(s)
        if s[TAXI] == wp:
            return step, states
    raise AssertionError(f"Follow({wp}) did not reach node {wp} in {limit} control steps")


@pytest.mark.parametrize("driving", ["live", "atlas"])
def test_follow_drives_from_a_node_to_the_adjacent_node(driving):
    sim = CityDrive(LADDER, driving=driving)
    follow = FollowEdge(_Node(), _Ctx(sim))
    s = sim.reset(np.random.default_rng(0), start=(1, 2, 3))
    assert s[TAXI] == 1 and s[STOPPED]
    steps, states = drive_to(sim, follow, 2)  # 150 m east, from rest
    # Between the nodes TaxiLoc is 0; at the end the car is at node 2, on the line, at about 60 km/h.
    assert all(x[TAXI] == 0 for x in states[:-1]) and states[-1][LAST] == 2
    end = states[-1]
    assert math.hypot(end[X] - 150.0, end[Y]) <= 5.0
    assert 15.0 < end[VX] < 18.5
    # 150 m from rest at 60 km/h: 9 s cruising plus the start, in 0.3 s steps.
    assert 30 <= steps <= 45
    # The next street, a right-angle turn north (2 -> 6 is one-way the other way: 2's rungs lead to 3 or 1).
    steps2, states2 = drive_to(sim, follow, 3)
    assert math.hypot(states2[-1][X] - 300.0, states2[-1][Y]) <= 5.0
    assert steps2 < steps  # already moving


def test_replayed_legs_match_the_live_physics():
    follow_live = CityDrive(LADDER, driving="live")
    replay = CityDrive(LADDER, driving="atlas")
    f_live, f_rep = FollowEdge(_Node(), _Ctx(follow_live)), FollowEdge(_Node(), _Ctx(replay))
    for sim in (follow_live, replay):
        sim.reset(np.random.default_rng(0), start=(1, 2, 3))
    a, sa = drive_to(follow_live, f_live, 2)
    b, sb = drive_to(replay, f_rep, 2)
    assert a == b  # the first street from rest is the same physics
    # Before the snap at node 2 the recorded states are the live ones (same model, same actions).
    assert np.allclose(np.array(sa[:-1])[:, X:], np.array(sb[:-1])[:, X:], atol=1e-6)
    assert replay._candidates is not None and replay.sim_steps_precomputed > 0


def test_park_brakes_to_a_stop_at_the_node():
    sim = CityDrive(LADDER, driving="atlas")
    follow = FollowEdge(_Node(), _Ctx(sim))
    sim.reset(np.random.default_rng(0), start=(1, 2, 3))
    drive_to(sim, follow, 2)
    s = sim._state
    assert not s[STOPPED]
    # Pickup while moving is invalid: nothing changes.
    s2, r, done, _ = sim.step(PICKUP)
    assert r == -2500 and s2[1] == s[1]
    steps = 0
    while not s[STOPPED]:
        s, r, done, _ = sim.step(DRIVE, (0.0, -1.0))
        steps += 1
        assert steps < 20
    # From 60 km/h at ~11 m/s^2 (ABS-limited): about 1.5 s, a few metres past the node, parked at it.
    assert 3 <= steps <= 10
    assert s[VX] == 0.0 and s[TAXI] == 2
    assert math.hypot(s[X] - 150.0, s[Y]) <= sim.node_radius


def test_pickup_and_dropoff_deliver_the_passenger():
    sim = CityDrive(LADDER, driving="atlas")
    follow = FollowEdge(_Node(), _Ctx(sim))
    sim.reset(np.random.default_rng(0), start=(1, 1, 3))  # passenger at stand 1 (node 1), dest stand 3
    s, r, done, _ = sim.step(PICKUP)
    assert r == 0.0 and s[1] == 0 and not done
    drive_to(sim, follow, 2)
    drive_to(sim, follow, 3)
    while not sim._state[STOPPED]:
        sim.step(DRIVE, (0.0, -1.0))
    s, r, done, _ = sim.step(2)
    assert r == 1500.0 and done and s[1] == s[2] == 3


def test_the_optimum_is_the_fastest_delivery():
    sim = CityDrive(LADDER, driving="atlas")
    assert sim.legs[0] == []  # the atlas is driven on first use, not when the file is validated
    sim.prepare()
    # From node 1 with the passenger there: pick up at once, drive 1 -> 2 -> 3, park, drop off.
    legs = {(leg.waypoint): leg.steps for leg in sim.legs[0]}  # start(1)
    first = legs[2]
    arrived_12 = sim.n_nodes + sim.edge_index[(1, 2)]
    second = next(leg.steps for leg in sim.legs[arrived_12] if leg.waypoint == 3)
    park = next(leg.steps for leg in sim.legs[sim.n_nodes + sim.edge_index[(2, 3)]] if leg.waypoint == 0)
    expected = 1500.0 - 0.75 * (first + second + park)
    assert sim.optimal_return_from((1, 1, 3)) == pytest.approx(expected)
    assert len(sim.start_states()) == 8 * 3 * 2
    assert sim.optimal_return() == pytest.approx(np.mean([sim.optimal_return_from(s) for s in sim.start_states()]))


def test_bad_weights_file_is_a_config_error(tmp_path):
    bad = tmp_path / "w.json"
    bad.write_text("{}")
    with pytest.raises(ConfigError, match="not a Follow weights file"):
        CityDrive(LADDER, follow_weights=bad)


def test_the_hierarchy_learns_optimal_deliveries_on_a_small_map():
    h = load_hierarchy(
        HIERARCHIES / "vancouver.yaml",
        [
            f"simulator.params.map_file={LADDER}",
            "training.episodes=400",
            "training.eval_every_steps=5000",
            "training.eval_episodes=0",
            "training.stop_at_optimal=true",
            "training.optimal_tolerance=0.5",
            "tasks.Navigate.learner.params.lengthscale=200",
            "tasks.Navigate.learner.params.lengthscale_end=100",
            "tasks.Navigate.learner.params.anneal_episodes=50",
        ],
    )
    res = train_run(h.path, [], results_dir=None, hierarchy=h)
    s = res["summary"]
    # Every one of the 48 starts delivered by the fastest route (exact evaluation).
    assert s["final_eval_return"] == pytest.approx(s["optimal_return"], abs=0.5)


def test_main_job_cli_writes_a_run_folder_with_a_route_on_the_map(cli, tmp_path):
    proc = cli(
        "run",
        str(HIERARCHIES / "vancouver.yaml"),
        "--results-dir",
        str(tmp_path),
        "--run-id",
        "smoke",
        "--set",
        f"simulator.params.map_file={LADDER}",
        "--set",
        "training.episodes=15",
        "--set",
        "training.eval_every_steps=0",
        "--set",
        "training.eval_episodes=5",
    )
    assert proc.returncode == 0, proc.stderr
    run = tmp_path / "smoke"
    for name in (
        "config.yaml",
        "metrics.csv",
        "summary.json",
        "policy.pkl",
        "plots/learning_curve.png",
        "plots/route.png",
    ):
        assert (run / name).exists(), name


def test_a_bad_simulator_option_is_a_one_line_error(cli):
    proc = cli("validate", str(HIERARCHIES / "vancouver.yaml"), "--set", "simulator.params.vehicle=torcs")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "vehicle" in lines[0] and "numpy, pybullet" in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_the_pybullet_car_drives_the_same_streets_by_one_option():
    pytest.importorskip("pybullet")
    sim = CityDrive(LADDER, vehicle="pybullet")
    follow = FollowEdge(_Node(), _Ctx(sim))
    sim.reset(np.random.default_rng(0), start=(1, 2, 3))
    steps, states = drive_to(sim, follow, 2)
    assert 30 <= steps <= 45 and math.hypot(states[-1][X] - 150.0, states[-1][Y]) <= 5.0
    drive_to(sim, follow, 3)
    s = sim._state
    for _ in range(20):
        if s[STOPPED]:
            break
        s, *_ = sim.step(DRIVE, (0.0, -1.0))
    assert s[STOPPED] and s[TAXI] == 3
    twin = sim._yardstick()  # its yardstick: the atlas the pybullet car drives itself (built when first asked)
    assert twin is not None and twin.atlas and twin.vehicle_kind == "pybullet" and not twin._prepared


def test_the_pybullet_atlas_is_the_pybullet_cars_own_yardstick(tmp_path):
    """On a generated city the pybullet car's atlas (its legs driven by pybullet from restored canonical
    states) has an exact optimum within 1 % of the numpy car's, and live pybullet driving reports it."""
    pytest.importorskip("pybullet")
    from hrlkit.plugins.city import write_city

    city = tmp_path / "tiny.yaml"
    write_city(city, blocks=(1, 1), block_length=(90.0, 110.0), oneway_fraction=0.0, stands=2, seed=0)
    numpy_atlas = CityDrive(city, driving="atlas")
    pybullet_atlas = CityDrive(city, vehicle="pybullet", driving="atlas")
    ours, theirs = pybullet_atlas.optimal_return(), numpy_atlas.optimal_return()
    assert ours is not None and theirs is not None and abs(ours - theirs) <= 0.01 * abs(theirs)
    assert max(pos for pos, _, _ in pybullet_atlas.snaps) <= 6.0  # the snap: at most about a step's travel
    # Follow's commands are the recorded ones: a street is replayed to its canonical arrival, pybullet idle.
    follow = FollowEdge(_Node(), _Ctx(pybullet_atlas))
    pybullet_atlas.reset(np.random.default_rng(0), start=(1, 2, 1))
    w = pybullet_atlas.adjacent(1)[0]
    drive_to(pybullet_atlas, follow, w)
    assert pybullet_atlas._k == pybullet_atlas.n_nodes + pybullet_atlas.edge_index[(1, w)]
    assert not pybullet_atlas._restored
    # Another command leaves the legs: the pybullet car is restored where they left it and drives on live.
    s, *_ = pybullet_atlas.step(DRIVE, (0.3, 0.2))
    assert pybullet_atlas._restored and s[VX] > 10.0


def test_replay_draws_a_greedy_episode_of_a_run_folder(tmp_path, capsys):
    from PIL import Image

    from hrlkit.cli import main
    from hrlkit.replay import record_episode

    file = HIERARCHIES / "vancouver_hop.yaml"
    args = ["run", str(file), "--results-dir", str(tmp_path), "--quiet", "--no-check"]
    assert main(args + ["--set", "training.episodes=30", "--set", "training.eval_every_steps=0"]) == 0
    run_dir = tmp_path / "vancouver_hop-seed0"
    out = tmp_path / "episode.gif"
    assert main(["replay", str(run_dir), "--out", str(out), "--episode", "2"]) == 0
    said = capsys.readouterr().out.strip().splitlines()[-1]
    from hrlkit.job import load_policy_into, load_run_hierarchy
    from hrlkit.runs import RunFolder

    folder = RunFolder(run_dir)
    h = load_run_hierarchy(folder)
    load_policy_into(h, folder.load_policy(), str(folder.root / "policy.pkl"))
    frames = record_episode(h, 2)
    # One frame a step and one at the end; the caption is the call stack, Root first; the return is the episode's.
    assert said == f"wrote {out}: {len(frames)} frames of a {len(frames) - 1}-step episode, return {frames[-1][3]:.2f}"
    assert all(f[2].startswith("Root > ") for f in frames[:-1]) and frames[-1][2] == "(episode over)"
    assert Image.open(out).n_frames == len(frames)
    for bad, message in (
        (["--out", str(tmp_path / "x.png")], "write a .gif or an .mp4"),
        (["--out", str(tmp_path / "no" / "x.gif")], "no folder"),
        (["--out", str(out), "--episode", "0"], "at least 1"),
    ):
        assert main(["replay", str(run_dir)] + bad) == 2
        assert message in capsys.readouterr().err


def test_a_greedy_loop_of_live_driving_is_found_by_its_discrete_state():
    """Live, the car's floats never repeat: a greedy run that drives round in circles is still recognised
    (same intersection, passenger and call stack) and the rest of the episode charged at the loop's rate —
    within 0.5 % of driving all 6,000 steps, and at a fraction of the simulation."""
    from hrlkit.executor import Executor

    h = load_hierarchy(
        HIERARCHIES / "vancouver.yaml",
        [f"simulator.params.map_file={LADDER}", "simulator.params.driving=live", "tasks.Navigate.learner=maxq_q"],
    )
    h.simulator.prepare()

    def shuttle(s, p, actions, rng, greedy):  # 1 <-> 2 for ever; elsewhere the lowest-numbered neighbour
        here = s[TAXI]
        wps = [a.params[0] for a in actions]
        want = {1: 2, 2: 1}.get(here, min(wps))
        return wps.index(want) if want in wps else 0

    def navigate_first(s, p, actions, rng, greedy):
        names = [a.node.name for a in actions]
        return names.index("Navigate") if "Navigate" in names else names.index("Park") if "Park" in names else 0

    h.nodes["Navigate"].learner.choose = shuttle
    for task in ("Get", "Put"):
        h.nodes[task].learner.choose = navigate_first
    steps = []
    real_step = h.simulator.step

    def counted(*args):
        steps.append(1)
        return real_step(*args)

    h.simulator.step = counted
    fast, full = Executor(h), Executor(h)
    full._discrete = None  # drive every step
    looped = 0
    for k in range(6):
        steps.clear()
        a = fast.run_episode(np.random.default_rng(k), learn=False)
        simulated = len(steps)
        steps.clear()
        b = full.run_episode(np.random.default_rng(k), learn=False)
        assert (a.steps, a.terminated) == (b.steps, b.terminated)
        assert a.ret == pytest.approx(b.ret, rel=5e-3) and a.sim_seconds == pytest.approx(b.sim_seconds, rel=5e-3)
        if not b.terminated:
            looped += 1
            assert b.steps == 6000 and simulated < 1000 and len(steps) == 6000
    assert looped >= 3
