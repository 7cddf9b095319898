"""A run folder's config.yaml is the resolved configuration: loading it builds the same hierarchy (issue 15, item 1)."""

from __future__ import annotations

import pytest

from conftest import HIERARCHIES
from hrlkit.artifact import fingerprint, stored_config
from hrlkit.loader import load_hierarchy
from hrlkit.yamlio import load_marked


@pytest.mark.parametrize("name", sorted(p.name for p in HIERARCHIES.glob("*.yaml")))
def test_the_resolved_configuration_of_every_shipped_hierarchy_builds_the_same_hierarchy(tmp_path, name):
    h = load_hierarchy(HIERARCHIES / name)
    text, stored = stored_config(h, tmp_path)
    (tmp_path / "config.yaml").write_text(text)
    again = load_hierarchy(tmp_path / "config.yaml")
    assert fingerprint(again) == fingerprint(h)
    assert again.resolved["training"] == h.resolved["training"]
    for key_path in h.file_params:  # every file it reads is kept, and config.yaml points at the copy
        kept = load_marked(tmp_path / "config.yaml")
        for k in key_path:
            kept = kept[k]
        assert kept in stored and (tmp_path / kept).is_file()
    # Every learner is written out with all its parameters: nothing is left to a default of this hrlkit.
    for task, spec in again.resolved["tasks"].items():
        node = again.nodes[task]
        if node.learner_name:
            assert spec["learner"] == {"name": node.learner_name, "params": node.learner_params}


def test_the_fingerprint_follows_a_file_by_content_not_by_path(tmp_path):
    city = (HIERARCHIES / "maps" / "vancouver.yaml").read_text()
    (tmp_path / "a.yaml").write_text(city)
    (tmp_path / "b.yaml").write_text(city)
    hop = HIERARCHIES / "vancouver_hop.yaml"
    a = load_hierarchy(hop, [f"simulator.params.map_file={tmp_path / 'a.yaml'}"])
    b = load_hierarchy(hop, [f"simulator.params.map_file={tmp_path / 'b.yaml'}"])
    assert fingerprint(a) == fingerprint(b) == fingerprint(load_hierarchy(hop))
    (tmp_path / "b.yaml").write_text(city.replace("name:", "name: x", 1) if "name:" in city else city + "\n#\n")
    assert fingerprint(load_hierarchy(hop, [f"simulator.params.map_file={tmp_path / 'b.yaml'}"])) != fingerprint(a)
    # The training budget is not what was trained: --resume may raise it.
    assert fingerprint(load_hierarchy(hop, ["training.episodes=999"])) == fingerprint(a)
    assert fingerprint(load_hierarchy(hop, ["training.eval_seed=1"])) != fingerprint(a)
