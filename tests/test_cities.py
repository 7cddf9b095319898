"""Generated cities: valid maps of any scale, and the unchanged Vancouver hierarchies working on them."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import HIERARCHIES
from hrlkit.job import train_run
from hrlkit.loader import load_hierarchy
from hrlkit.plugins.city import city_document, generate_city, load_map, write_city

MATRIX = [
    # blocks, block lengths (m), one-way share, stands, seed
    ((2, 2), (60.0, 60.0), 1.0, 3, 0),
    ((3, 3), (100.0, 140.0), 0.5, 6, 6),
    ((4, 3), (300.0, 400.0), 0.5, 6, 4),
    ((9, 9), (60.0, 100.0), 0.5, 10, 5),
    ((10, 8), (80.0, 80.0), 1.0, 12, 7),
]


@pytest.mark.parametrize("blocks,lengths,oneway,stands,seed", MATRIX)
def test_a_generated_city_is_a_valid_strongly_connected_grid(blocks, lengths, oneway, stands, seed):
    city = generate_city(blocks, lengths, oneway, stands, seed)  # load_map's checks: connectivity included
    cols, rows = blocks
    assert city.n_nodes == (cols + 1) * (rows + 1) and city.n_stands == stands
    assert len({n.name for n in city.nodes.values()}) == city.n_nodes
    assert len(set(city.stand_nodes)) == stands
    lengths_m = [e.length for e in city.edges.values()]
    assert lengths[0] - 0.1 <= min(lengths_m) and max(lengths_m) <= lengths[1] + 0.1
    # Every intersection reaches every other (the validator refuses a map where one does not).
    paths = city.shortest_paths()
    assert np.isfinite(paths.matrix).all()
    inner_streets = [s for s in city.streets if s.name not in _edge_streets(blocks)]
    if oneway == 1.0:
        assert inner_streets and all(s.oneway for s in inner_streets)
    assert not any(s.oneway for s in city.streets if s.name in _edge_streets(blocks))


def _edge_streets(blocks):
    cols, rows = blocks
    from hrlkit.plugins.city.generate import _letters, _ordinal

    return {f"{_letters(0)} St", f"{_letters(rows)} St", f"{_ordinal(1)} Ave", f"{_ordinal(cols + 1)} Ave"}


def test_the_same_seed_gives_the_same_city_and_another_seed_another():
    a = city_document((5, 4), (80.0, 120.0), 0.5, 6, 1)
    assert a == city_document((5, 4), (80.0, 120.0), 0.5, 6, 1)
    assert a != city_document((5, 4), (80.0, 120.0), 0.5, 6, 2)


def test_map_generate_writes_a_file_and_refuses_bad_arguments_in_one_line(capsys, tmp_path):
    from hrlkit.cli import main

    out = tmp_path / "grid.yaml"
    rc = main(["map", "generate", "--blocks", "4x3", "--block-length", "70..90", "--stands", "5", "--out", str(out)])
    assert rc == 0 and "median_street_m" in capsys.readouterr().out
    assert load_map(out).n_nodes == 20
    before = out.read_text()
    for args, piece in [
        (["--out", str(out)], "exists"),  # nothing already on disk is changed
        (["--blocks", "4by3", "--out", str(tmp_path / "b.yaml")], "--blocks must look like AxB"),
        (["--block-length", "90..70", "--out", str(tmp_path / "c.yaml")], "0 < LO <= HI"),
        (["--stands", "99", "--out", str(tmp_path / "d.yaml")], "stands must be between 2 and"),
        ([], "needs --out"),
    ]:
        rc = main(["map", "generate", *args])
        err = capsys.readouterr().err
        assert rc == 2 and piece in err and len(err.strip().splitlines()) == 1, err
    assert out.read_text() == before and not (tmp_path / "b.yaml").exists()


def test_vnav_kernel_widths_follow_the_map_and_metres_override(tmp_path):
    small, large = tmp_path / "small.yaml", tmp_path / "large.yaml"
    write_city(small, blocks=(3, 3), block_length=(60.0, 60.0), oneway_fraction=0.0, stands=4, seed=0)
    write_city(large, blocks=(3, 3), block_length=(300.0, 300.0), oneway_fraction=0.0, stands=4, seed=0)
    widths = {}
    for name, path in (("small", small), ("large", large)):
        nav = load_hierarchy(HIERARCHIES / "vancouver_hop.yaml", [f"simulator.params.map_file={path}"])
        learner = nav.nodes["Navigate"].learner
        widths[name] = (learner.ls0, learner.ls1)
    assert widths == {"small": (60.0, 30.0), "large": (300.0, 150.0)}  # 1 -> 0.5 streets
    vancouver = load_hierarchy(HIERARCHIES / "vancouver_hop.yaml").nodes["Navigate"].learner
    assert (vancouver.ls0, vancouver.ls1) == (145.0, 72.5)  # its median street is 145 m
    fixed = (
        load_hierarchy(
            HIERARCHIES / "vancouver_hop.yaml",
            [f"simulator.params.map_file={large}", "tasks.Navigate.learner.params.lengthscale=200"],
        )
        .nodes["Navigate"]
        .learner
    )
    assert (fixed.ls0, fixed.ls1) == (200.0, 150.0)


def test_vnav_predicts_no_value_below_the_floor_it_stores(tmp_path):
    """A pair never visited, extrapolated below every stored value, made a parent prefer an invalid Pickup."""
    path = tmp_path / "grid.yaml"
    write_city(path, blocks=(6, 5), block_length=(80.0, 80.0), oneway_fraction=1.0, stands=6, seed=3)
    # Vancouver's old width in metres on 80 m blocks: the GP carries a trend on past the data.
    over = [f"simulator.params.map_file={path}", "tasks.Navigate.learner.params.lengthscale=300"]
    nav = load_hierarchy(HIERARCHIES / "vancouver_hop.yaml", over)
    learner = nav.nodes["Navigate"].learner
    t = nav.simulator.stand_nodes[-1]
    for k, c in enumerate(range(1, 6)):  # a row of intersections, ever further from the target
        learner._write(c, t, -200.0 * (k + 1))
    learner.flush()
    n = nav.simulator.n_nodes
    raw = learner.gp.predict(np.array([learner._x(c, t) for c in range(1, n + 1)]), return_var=False)
    assert raw.min() < learner.floor - 100.0  # the raw GP goes far below the floor (-1319 at node 7)
    values = [learner.V(c, t) for c in range(1, n + 1)]
    assert min(values) == learner.floor and max(values) <= 0.0


def test_the_drive_taxi_keeps_its_node_circles_apart_on_short_streets(tmp_path):
    path = tmp_path / "tiny.yaml"
    write_city(path, blocks=(2, 2), block_length=(30.0, 30.0), oneway_fraction=0.0, stands=3, seed=0)
    sim = load_hierarchy(HIERARCHIES / "vancouver.yaml", [f"simulator.params.map_file={path}"]).simulator
    assert sim.node_radius == pytest.approx(13.5) and sim.arrive_radius == 5.0  # 45 % of 30 m; 5 m fits
    vancouver = load_hierarchy(HIERARCHIES / "vancouver.yaml").simulator
    assert (vancouver.node_radius, vancouver.arrive_radius) == (25.0, 5.0)


@pytest.mark.parametrize(
    "file,blocks,lengths,oneway,stands,seed",
    [
        ("vancouver_hop.yaml", (3, 3), (100.0, 140.0), 0.5, 6, 6),
        ("vancouver_hop.yaml", (4, 3), (300.0, 400.0), 0.5, 6, 4),
        ("vancouver_hop.yaml", (6, 5), (60.0, 70.0), 1.0, 8, 2),
        ("vancouver.yaml", (3, 3), (100.0, 140.0), 0.5, 6, 6),  # the driving taxi: ~8 s on a small city
    ],
)
def test_the_unchanged_hierarchies_learn_a_generated_city(tmp_path, file, blocks, lengths, oneway, stands, seed):
    """`hrlkit experiment cities` runs the whole matrix (docs/results.md); a few cities here."""
    path = tmp_path / "city.yaml"
    write_city(path, blocks=blocks, block_length=lengths, oneway_fraction=oneway, stands=stands, seed=seed)
    s = train_run(HIERARCHIES / file, [f"simulator.params.map_file={path}"], results_dir=None)["summary"]
    assert s["final_eval_return"] >= 0.95 * s["optimal_return_of_eval"], s
    assert s["warnings"] == []


def test_experiments_take_a_map_and_derive_their_hop_budget_from_it(tmp_path):
    from hrlkit.errors import RunError
    from hrlkit.plugins.experiments import vancouver, vancouver_hop

    path = tmp_path / "city.yaml"
    write_city(path, blocks=(4, 3), block_length=(300.0, 300.0), oneway_fraction=0.0, stands=4, seed=0)
    world = vancouver.world_overrides(str(path))
    assert world == [f"simulator.params.map_file={path.resolve()}"]
    assert vancouver.hops_per_hour() == 360  # Vancouver: 167 m streets at 60 km/h
    assert vancouver.hops_per_hour(vancouver.HOP_FILE, world) == 200  # 300 m streets: 18 s each
    arms, _ = vancouver.arms(True, {"rar_shared_gain"}, sim="hop", world=world)
    assert all(world[0] in a.overrides and "training.steps=400" in a.overrides for a in arms)  # 2 h at 200/h
    assert all(world[0] in a.overrides for a in vancouver_hop.arms(True, ["MAXQ-Q"], world))
    with pytest.raises(RunError, match="--map: no map file"):
        vancouver.world_overrides(str(tmp_path / "missing.yaml"))
