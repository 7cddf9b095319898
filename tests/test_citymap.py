"""The map format: the Vancouver map's facts and every kind of map error."""

from __future__ import annotations

import math
import textwrap

import pytest

from hrlkit.errors import ConfigError
from hrlkit.plugins.city.citymap import MAPS_DIR, load_map, loads_map

VANCOUVER = MAPS_DIR / "vancouver.yaml"

# A valid 4-node square; the tests below break one thing at a time.
# Line numbers:        1               2          3       4..7 (nodes)
TINY = """\
format_version: 1
name: Tiny
nodes:
  - {id: 1, name: A, x: 0, y: 0}
  - {id: 2, name: B, x: 100, y: 0}
  - {id: 3, name: C, x: 100, y: 100}
  - {id: 4, name: D, x: 0, y: 100}
streets:
  - {name: Loop, oneway: false, nodes: [1, 2, 3, 4, 1]}
stands:
  - {node: 1, name: S1}
  - {node: 3, name: S3}
"""


def problems(tmp_path, text: str) -> list[tuple[int, int, str]]:
    """Load ``text`` as a map file; return its errors as (line, column, message)."""
    path = tmp_path / "broken.yaml"
    path.write_text(textwrap.dedent(text))
    with pytest.raises(ConfigError) as info:
        load_map(path)
    for d in info.value.diagnostics:
        assert d.location.file == str(path)
    assert str(path) in str(info.value)
    return [(d.location.line, d.location.column, d.message) for d in info.value.diagnostics]


# -- the Vancouver map ------------------------------------------------------------------
@pytest.fixture(scope="module")
def vancouver():
    return load_map(VANCOUVER)


def test_vancouver_map_has_the_thesis_size(vancouver):
    city = vancouver
    assert city.n_nodes == 61
    assert city.node_ids == list(range(1, 62))
    assert city.n_stands == 22
    assert len(set(city.stand_nodes)) == 22
    assert 26_000 <= city.total_length() <= 30_000
    assert city.n_oneway_edges() > 0


def test_vancouver_map_is_strongly_connected(vancouver):
    city = vancouver
    dist = city.shortest_paths().matrix
    assert all(math.isfinite(d) for d in dist.flat)


def test_vancouver_nodes_are_street_corners(vancouver):
    city = vancouver
    street_names = {s.name for s in city.streets}
    for node in city.nodes.values():
        a, b = node.name.split(" & ")
        assert a in street_names and b in street_names


def test_vancouver_one_way_streets_are_one_way(vancouver):
    city = vancouver
    by_name = {s.name: s for s in city.streets}
    for name in ("Seymour St", "Howe St", "Smithe St", "Nelson St"):
        street = by_name[name]
        assert street.oneway
        u, v = street.nodes[0], street.nodes[1]
        assert (u, v) in city.edges and (v, u) not in city.edges
    georgia = by_name["Georgia St"]
    u, v = georgia.nodes[:2]
    assert (u, v) in city.edges and (v, u) in city.edges


def test_a_bare_name_means_a_builtin_map():
    assert load_map("vancouver").n_nodes == 61


def test_edge_length_defaults_to_euclidean_and_can_be_given():
    city = loads_map(TINY + "edges:\n  - {from: 1, to: 3, length: 150}\n")
    assert city.length(1, 2) == 100
    assert city.length(2, 1) == 100
    assert city.length(1, 3) == 150
    assert city.total_length() == 8 * 100 + 150
    assert city.successors(1) == [2, 3, 4]
    assert city.shortest_paths().path(1, 3) == [1, 3]
    assert city.shortest_paths().path(3, 1) in ([3, 2, 1], [3, 4, 1])


def test_draw_writes_a_png_with_a_route(tmp_path):
    city = loads_map(TINY)
    out = city.draw(tmp_path / "tiny.png", route=[1, 2, 3])
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# -- errors, each with its line and column ---------------------------------------------
def test_unknown_key_is_reported_where_it_is_written(tmp_path):
    text = TINY.replace("{id: 2, name: B, x: 100, y: 0}", "{id: 2, name: B, x: 100, y: 0, lenght: 3}")
    [(line, col, msg)] = problems(tmp_path, text)
    assert (line, col) == (5, 36)
    assert "unknown key 'lenght' in a node" in msg


def test_unknown_top_level_key_suggests_the_right_one(tmp_path):
    # 'stand' is unknown and 'stands' is missing: two problems, reported together.
    [(line, col, msg), (line2, col2, msg2)] = problems(tmp_path, TINY.replace("stands:", "stand:"))
    assert (line, col) == (10, 1)
    assert "unknown key 'stand' in the map (did you mean 'stands'?)" in msg
    assert (line2, col2) == (1, 1)
    assert "missing the required key 'stands'" in msg2


def test_missing_required_key_and_bad_version(tmp_path):
    text = TINY.replace("format_version: 1", "format_version: 2").replace("name: Tiny\n", "")
    found = problems(tmp_path, text)
    assert (1, 17) in [(line, c) for line, c, _ in found]
    assert any("unsupported format_version 2" in m for _, _, m in found)
    assert any("missing the required key 'name'" in m for _, _, m in found)


def test_wrong_type_is_reported_at_the_value(tmp_path):
    [(line, col, msg)] = problems(tmp_path, TINY.replace("x: 100, y: 100", "x: far, y: 100"))
    assert (line, col) == (6, 25)
    assert "x of node 3 must be a finite number" in msg


def test_duplicate_node_id(tmp_path):
    found = problems(tmp_path, TINY.replace("{id: 4, name: D", "{id: 3, name: D"))
    line, col, msg = found[0]
    assert (line, col) == (7, 10)
    assert "duplicate node id 3 (first defined at line 6)" in msg
    # Node 4 is then missing: the street that lists it is reported too.
    assert any(line == 9 and "unknown node 4" in m for line, _, m in found)


def test_node_ids_must_run_without_gaps(tmp_path):
    text = TINY.replace("{id: 4, name: D", "{id: 7, name: D").replace("3, 4, 1]", "3, 7, 1]")
    [(line, col, msg)] = problems(tmp_path, text)
    assert (line, col) == (7, 10)
    assert "node id 7 is out of range" in msg and "1..4" in msg


def test_unknown_node_in_a_street(tmp_path):
    [(line, col, msg)] = problems(tmp_path, TINY.replace("[1, 2, 3, 4, 1]", "[1, 2, 3, 44, 1]"))
    assert (line, col) == (9, 50)
    assert "street 'Loop' lists unknown node 44" in msg


def test_unknown_node_in_an_edge(tmp_path):
    [(line, col, msg)] = problems(tmp_path, TINY + "edges:\n  - {from: 1, to: 9}\n")
    assert (line, col) == (14, 19)
    assert "edge 'to' names unknown node 9" in msg


def test_stand_that_is_not_a_node(tmp_path):
    [(line, col, msg)] = problems(tmp_path, TINY.replace("{node: 3, name: S3}", "{node: 30, name: S3}"))
    assert (line, col) == (12, 12)
    assert "stand 'S3' is at node 30, which is not a node" in msg


def test_two_stands_at_one_node(tmp_path):
    [(line, col, msg)] = problems(tmp_path, TINY.replace("{node: 3, name: S3}", "{node: 1, name: S3}"))
    assert (line, col) == (12, 12)
    assert "already has stand 'S1' (line 11)" in msg


def test_duplicate_edge(tmp_path):
    [(line, col, msg)] = problems(tmp_path, TINY + "edges:\n  - {from: 2, to: 3}\n")
    assert (line, col) == (14, 5)
    assert "duplicate edge 2 -> 3" in msg and "street 'Loop' at line 9" in msg


def test_zero_and_negative_lengths(tmp_path):
    text = TINY.replace("{id: 2, name: B, x: 100, y: 0}", "{id: 2, name: B, x: 0, y: 0}")
    text += "edges:\n  - {from: 1, to: 3, length: -5}\n"
    found = problems(tmp_path, text)
    assert [(line, c) for line, c, _ in found] == [(9, 41), (14, 30)]
    assert "edge 1 -> 2 of street 'Loop' has zero length" in found[0][2]
    assert "edge length must be positive (metres), got -5" in found[1][2]


def test_self_loop(tmp_path):
    [(line, col, msg)] = problems(tmp_path, TINY + "edges:\n  - {from: 2, to: 2, length: 10}\n")
    assert (line, col) == (14, 5)
    assert "goes from node 2 to itself" in msg


def test_not_strongly_connected_names_the_nodes(tmp_path):
    text = TINY.replace(
        "{name: Loop, oneway: false, nodes: [1, 2, 3, 4, 1]}",
        "{name: Loop, oneway: false, nodes: [1, 2, 3]}\n  - {name: Spur, oneway: true, nodes: [3, 4]}",
    )
    [(line, col, msg)] = problems(tmp_path, text)
    assert (line, col) == (7, 10)  # node 4, the first that cannot get back
    assert "not strongly connected" in msg
    assert "node 4 'D' cannot reach node 1 'A'" in msg


def test_unreachable_nodes_are_listed_together(tmp_path):
    text = TINY.replace(
        "{name: Loop, oneway: false, nodes: [1, 2, 3, 4, 1]}",
        "{name: Loop, oneway: false, nodes: [1, 2]}\n  - {name: Spur, oneway: true, nodes: [3, 4, 1]}",
    )
    [(line, col, msg)] = problems(tmp_path, text)
    assert (line, col) == (6, 10)
    assert "nodes 3 'C', 4 'D' cannot be reached from node 1 'A'" in msg


def test_all_problems_in_a_file_are_reported_together(tmp_path):
    text = """\
    format_version: 1
    name: Broken
    nodes:
      - id: 1
        name: A
        x: 0
        y: 0
      - id: 2
        name: B
        x: 100
        y: 0
        colour: red
      - {id: 2, name: C, x: 100, y: 100}
    streets:
      - name: Main
        oneway: maybe
        nodes: [1, 2, 5]
    edges:
      - {from: 2, to: 1, length: 0}
    stands:
      - {node: 1, name: Home}
      - {node: 8, name: Away}
    """
    found = problems(tmp_path, text)
    assert [(line, c) for line, c, _ in found] == [(12, 5), (13, 10), (16, 13), (17, 19), (19, 30), (22, 12)]
    messages = [m for _, _, m in found]
    assert "unknown key 'colour'" in messages[0]
    assert "duplicate node id 2" in messages[1]
    assert "'oneway' of street 'Main' must be true or false" in messages[2]
    assert "unknown node 5" in messages[3]
    assert "edge length must be positive" in messages[4]
    assert "stand 'Away' is at node 8" in messages[5]


def test_a_file_that_is_not_a_mapping(tmp_path):
    [(line, col, msg)] = problems(tmp_path, "- 1\n- 2\n")
    assert (line, col) == (1, 1)
    assert "a map file must be a mapping" in msg
