"""A city with several taxis: the oracle, one car per intersection, determinism, and what sharing buys."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import HIERARCHIES
from hrlkit.errors import ConfigError
from hrlkit.plugins.city import CityHop, generate_city, write_city
from hrlkit.plugins.fleet import City, Fleet, FleetSettings, Oracle

HOP = HIERARCHIES / "vancouver_hop.yaml"
VANCOUVER = HIERARCHIES / "vancouver.yaml"


def _oracle_episode(sim: CityHop, oracle: Oracle, start: tuple) -> tuple[float, float]:
    s, ret, seconds = sim.reset(np.random.default_rng(0), start), 0.0, 0.0
    for _ in range(sim.max_steps):
        a, args = oracle.act(s)
        s, r, done, sec = sim.step(a, args)
        ret, seconds = ret + r, seconds + sec
        if done:
            return ret, seconds
    raise AssertionError(f"the oracle did not deliver from {start}")


@pytest.mark.parametrize("seed", [0, 1])
def test_the_oracle_alone_is_the_exact_optimum_and_its_mean_trip_is_exact(seed):
    sim = CityHop(generate_city(blocks=(3, 3), stands=4, seed=seed))
    oracle = Oracle(sim)
    starts = list(sim.all_start_states())
    assert len(starts) == 16 * 4 * 3
    seconds = []
    for start in starts:
        ret, sec = _oracle_episode(sim, oracle, start)
        assert ret == pytest.approx(sim.optimal_return_from(start), abs=1e-9), start
        seconds.append(sec)
    assert oracle.mean_trip_steps() * sim.step_seconds == pytest.approx(np.mean(seconds), rel=1e-12)


def test_the_fleet_never_puts_two_cars_in_one_place():
    """Eight oracle taxis on a 9-intersection city: they queue, and no intersection ever holds two."""
    sim = CityHop(generate_city(blocks=(2, 2), stands=3, seed=4))
    oracle = Oracle(sim)
    city = City(sim, [(oracle, None)] * 8, passengers_per_hour=400.0, seed=0, record=True)
    try:
        city.run(1.0)
        report = city.report()
    finally:
        city.close()
    held: dict[int, int] = {}
    where: dict[int, int | None] = {}
    for _, taxi, node, change in city.trace:
        held[node] = held.get(node, 0) + change
        assert held[node] in (0, 1), f"intersection {node} held {held[node]} times"
        if change > 0:
            assert where.get(taxi) is None, f"taxi {taxi} entered {node} without leaving {where[taxi]}"
            where[taxi] = node
        else:
            assert where[taxi] == node
            where[taxi] = None
    assert report["delivered"] > 20 and report["hours_waited_at_intersections"] > 0.01, report
    delivered = [p for p in city.passengers if p.delivered is not None]
    assert all(p.arrived <= p.picked < p.delivered for p in delivered)


def test_a_fleet_run_is_a_function_of_its_seeds():
    def run(seed):
        fleet = Fleet(HOP, settings=FleetSettings(taxis=4), seed=0)
        try:
            fleet.train(0.05)
            return fleet.evaluate(0.2, seed), fleet.evaluate_oracle(0.2, seed)
        finally:
            fleet.close()

    assert run(7) == run(7)
    assert run(7)[1] != run(8)[1]


@pytest.fixture(scope="module")
def fleets():
    """Eight taxis on the Vancouver map after 0.05 fleet-hours, learning together and each alone."""
    out = {}
    for share in ("all", "none"):
        fleet = Fleet(HOP, settings=FleetSettings(taxis=8, share=share), seed=0)
        fleet.train(0.05)
        out[share] = fleet
    yield out
    for fleet in out.values():
        fleet.close()


def test_shared_learners_are_one_set_for_the_fleet(fleets):
    shared, alone = fleets["all"], fleets["none"]
    assert all(shared.hierarchy_of(i) is shared.hierarchy_of(0) for i in range(8))
    assert len({id(alone.hierarchy_of(i).nodes["Navigate"].learner) for i in range(8)}) == 8


def test_a_shared_fleet_learns_from_every_taxi_and_interleaved_calls_do_not_mix(fleets):
    """After 0.05 fleet-hours the shared fleet delivers ≥ 90 % of the oracle's; the independent one does not.

    Training on after that keeps the shared fleet there: with V_Nav's route of one taxi's call mixed into
    another's (no per-taxi call memory), the shared fleet fell to about half the oracle's deliveries.
    """
    shared, alone = fleets["all"], fleets["none"]
    oracle = shared.evaluate_oracle(0.5, 100)["deliveries_per_hour"]
    assert oracle == alone.evaluate_oracle(0.5, 100)["deliveries_per_hour"]
    assert shared.evaluate(0.5, 100)["deliveries_per_hour"] >= 0.9 * oracle
    assert alone.evaluate(0.5, 100)["deliveries_per_hour"] < 0.9 * oracle
    shared.train(0.25 - shared.fleet_hours)
    assert shared.evaluate(0.5, 100)["deliveries_per_hour"] >= 0.9 * oracle


def test_what_a_fleet_cannot_run_is_refused_in_one_line(tmp_path):
    with pytest.raises(ConfigError, match="does not declare call_memory") as exc:
        Fleet(HOP, ["defaults.learner=rar_shared_gain", "tasks.Navigate.learner=rar_shared_gain"])
    assert "\n" not in str(exc.value)
    with pytest.raises(ConfigError, match="a fleet drives taxis on a city map"):
        Fleet(HIERARCHIES / "taxi5x5.yaml")
    small = tmp_path / "small.yaml"
    write_city(small, blocks=(1, 1), block_length=(80.0, 120.0), oneway_fraction=0.0, stands=2, seed=0)  # 4 nodes
    with pytest.raises(ConfigError, match="5 taxis do not fit on a map of 4 intersections"):
        Fleet(HOP, [f"simulator.params.map_file={small}"], FleetSettings(taxis=5))


def test_a_fleet_is_drawn_as_an_animation(fleets, tmp_path):
    from PIL import Image

    out = tmp_path / "fleet.gif"
    drawn = fleets["all"].animate(out, 0.01, seed=3, frame_seconds=6.0)
    assert drawn["frames"] == 6
    with Image.open(out) as gif:
        assert gif.n_frames == 6 and gif.size[0] > 500 and gif.size[1] > 500
    assert out.stat().st_size > 20_000


def test_sharing_a_task_shares_what_it_calls_and_its_changes_reach_every_taxi():
    fleet = Fleet(HOP, settings=FleetSettings(taxis=3, share="Navigate"), seed=0)
    try:
        assert fleet.shared_tasks == ["Hop", "Navigate"]
        hs = [fleet.hierarchy_of(i) for i in range(3)]
        for task, copies in (("Navigate", 1), ("Hop", 1), ("Get", 3), ("Put", 3), ("Root", 3)):
            assert len({id(h.nodes[task].learner) for h in hs}) == copies, task
        # V_Nav's values changed: what each taxi's own Get computed from them is stale, in every taxi.
        before = [h.nodes["Get"].learner.subtree_epoch for h in hs]
        hs[0].nodes["Navigate"].learner.changed()
        assert all(h.nodes["Get"].learner.subtree_epoch > b for h, b in zip(hs, before))
        alone = Fleet(HOP, settings=FleetSettings(taxis=2, share="none"), seed=0)
        try:
            with pytest.raises(ConfigError, match="cannot be shared without task 'Navigate' below it"):
                hs[0].nodes["Put"].learner.serve_also(alone.hierarchy_of(1))
        finally:
            alone.close()
    finally:
        fleet.close()
    with pytest.raises(ConfigError, match=r"share: Navigat names no task \(did you mean 'Navigate'\?\)"):
        Fleet(HOP, settings=FleetSettings(taxis=2, share="Navigat"))


def test_the_fleet_command_learns_reports_and_draws(cli, tmp_path):
    out = tmp_path / "f.gif"
    args = ["fleet", "vancouver_hop", "--taxis", "4", "--hours", "0.1", "--eval-every", "0.05", "--eval-hours", "0.2"]
    res = cli(*args, "--out", str(out), "--json")
    assert res.returncode == 0, res.stderr
    body = json.loads(res.stdout)
    assert [r["fleet_hours"] for r in body["evaluations"]] == [0.05, 0.1]
    assert body["evaluations"][-1]["of_oracle"] > 0.5 and body["animation"]["frames"] > 10 and out.stat().st_size > 0
    for bad, says in (
        (["--taxis", "20"], "error: --taxis: a fleet has 1 to 16 taxis, got 20"),
        (["--out", str(out)], f"error: --out {out} exists; hrlkit fleet does not overwrite files"),
    ):
        res = cli("fleet", "vancouver_hop", *bad)
        assert res.returncode == 2 and says in res.stderr and res.stderr.count("\n") == 1, (bad, res.stderr)


def test_a_fleet_run_folder_reproduces_its_evaluation_and_replays(tmp_path, capsys):
    """The folder alone rebuilds the fleet as it was evaluated; hrlkit replay draws it; nothing is overwritten."""
    from PIL import Image

    from hrlkit.cli import main
    from hrlkit.plugins.fleet.runs import load_fleet
    from hrlkit.runs import unpack

    run = tmp_path / "run"
    args = ["fleet", "vancouver_hop", "--taxis", "3", "--share", "Navigate", "--hours", "0.05", "--eval-every",
            "0.05", "--eval-hours", "0.2", "--seed", "2", "--json"]  # fmt: skip
    assert main(args + ["--run-dir", str(run)]) == 0
    row = json.loads(capsys.readouterr().out)["evaluations"][-1]
    policies = unpack(run / "policy.pkl")["policies"]
    assert "Navigate" in policies[0]["learners"] and all("Navigate" not in p["learners"] for p in policies[1:])
    fleet, _ = load_fleet(run)
    try:  # the same greedy fleet on the same stream: the same deliveries, to the passenger
        again = fleet.evaluate(0.2, 1002)
        assert (again["delivered"], again["mean_wait_s"]) == (row["delivered"], row["mean_wait_s"])
    finally:
        fleet.close()
    gif = tmp_path / "fleet.gif"
    assert main(["replay", str(run), "--out", str(gif)]) == 0
    said = capsys.readouterr().out
    with Image.open(gif) as img:  # Pillow merges frames where nothing moved, adding up their durations
        shown = 0
        for k in range(img.n_frames):
            img.seek(k)
            shown += img.info["duration"]
        assert img.size[0] > 500 and img.size[1] > 500
    frames = shown // 100  # 10 frames a second
    assert f"wrote {gif}: {frames} frames of 3 taxis for 0.1 city hours" in said and frames >= 60
    # What would lose work, or read the wrong policy, ends in one line.
    other = tmp_path / "notes"
    other.mkdir()
    (other / "mine.txt").write_text("keep")
    for argv, says in (
        (args + ["--run-dir", str(run)], "holds a run already: choose another folder, or --force"),
        (args + ["--run-dir", str(other)], "exists and is not an hrlkit run folder"),
        (["evaluate", str(run)], "is a run of `hrlkit fleet`, not of `hrlkit run`"),
    ):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err
        assert says in err and err.count("\n") == 1, err
    assert (other / "mine.txt").read_text() == "keep" and sorted(p.name for p in other.iterdir()) == ["mine.txt"]
    info = json.loads((run / "run.json").read_text())
    (run / "run.json").write_text(json.dumps({k: v for k, v in info.items() if k != "fleet"}))
    assert main(["replay", str(run), "--out", str(tmp_path / "again.gif")]) == 2
    assert "its 'fleet' entry (taxis, share, load, seed) is missing or damaged" in capsys.readouterr().err
    (run / "run.json").write_text(json.dumps(info))
    config = run / "config.yaml"
    config.write_text(config.read_text().replace("seed: 2", "seed: 3"))
    assert main(["replay", str(run), "--out", str(tmp_path / "again.gif")]) == 2
    assert "has been edited since run 'run' was trained" in capsys.readouterr().err


def _drive_fleet(tmp_path, taxis: int, **settings):
    """A fleet on car physics on a generated 9-intersection city (2x2 blocks): crowded on purpose."""
    city = tmp_path / "nine.yaml"
    write_city(city, blocks=(2, 2), block_length=(120.0, 160.0), oneway_fraction=0.0, stands=4, seed=1)
    return Fleet(VANCOUVER, [f"simulator.params.map_file={city}"], FleetSettings(taxis=taxis, **settings), seed=0)


def test_a_fleet_on_car_physics_keeps_one_car_to_a_circle_and_its_lane_clear(tmp_path):
    """Eight cars on nine intersections for 0.1 h: never two in one intersection's circle, never two of a lane
    nearer than 5 m; no gridlock (passengers are delivered in each half); the same seeds, the same run."""
    from hrlkit.plugins.fleet.driving import DriveCity, DriveOracle

    fleet = _drive_fleet(tmp_path, 8)
    try:
        assert fleet.physics and not fleet.sim.atlas  # the file's atlas gives way to live driving
        reports = []
        for _ in range(2):
            drivers = [(DriveOracle(fleet.sim), None) for _ in range(8)]
            city = DriveCity(fleet.sim, drivers, fleet.passengers_per_hour, 7, fleet.oracle.paths.matrix, record=True)
            try:
                city.run(0.05)
                first = city.report()["delivered"]
                city.run(0.05)
                reports.append(city.report())
            finally:
                city.close()
            assert first > 0 and reports[-1]["delivered"] > first
            for xy, inside, lanes in city.trace:
                assert np.bincount(inside[inside > 0]).max(initial=0) <= 1
                for i in range(8):
                    for j in range(i + 1, 8):
                        if lanes[i] is not None and lanes[i] == lanes[j]:
                            assert np.hypot(*(xy[i] - xy[j])) >= 5.0, (lanes[i], xy[i], xy[j])
        assert reports[0] == reports[1]
    finally:
        fleet.close()


def test_a_shared_fleet_on_car_physics_learns_from_every_taxi():
    """Eight live cars on the Vancouver map: after 0.05 fleet-hours the shared V_Nav fleet delivers 80 % of
    the oracle's passengers per hour or more; eight taxis learning alone deliver less than half of it."""
    fleets = {s: Fleet(VANCOUVER, settings=FleetSettings(taxis=8, share=s), seed=0) for s in ("all", "none")}
    try:
        oracle = fleets["all"].evaluate_oracle(0.25, 1000)["deliveries_per_hour"]
        got = {}
        for share, fleet in fleets.items():
            fleet.train(0.05)
            got[share] = fleet.evaluate(0.25, 1000)["deliveries_per_hour"]
        assert got["all"] >= 0.8 * oracle and got["none"] < 0.5 * oracle, (got, oracle)
    finally:
        for fleet in fleets.values():
            fleet.close()
