"""The city world's hooks: the taxi on a city map (hop and drive modes), Follow on a street, adjacent nodes."""

from __future__ import annotations

from pathlib import Path

import hrlkit
from hrlkit import Component, hookimpl

from .citymap import load_map
from .drive import CityDrive, CityDriveSettings, FollowEdge, FollowEdgeSettings
from .hop import AdjacentNodesSettings, CityHop, CityHopSettings, adjacent_nodes_domain


def _hop() -> list:
    return [
        Component(
            "simulator",
            "city_hop",
            CityHop,
            settings=CityHopSettings,
            doc="the thesis's taxi on a city map, one intersection per Hop (Table 2.1)",
        )
    ]


@hookimpl
def register_domains():
    return [
        Component(
            "domain",
            "adjacent_nodes",
            adjacent_nodes_domain,
            settings=AdjacentNodesSettings,
            doc="the nodes one edge away on the city map",
        )
    ]


@hookimpl
def register_simulators():
    return _hop() + [
        Component(
            "simulator",
            "city_drive",
            CityDrive,
            settings=CityDriveSettings,
            doc="the thesis's taxi with continuous vehicle dynamics on a city map (Fig. 2.3 right)",
        )
    ]


@hookimpl
def register_tasks():
    return [
        Component(
            "task",
            "follow_edge",
            FollowEdge,
            settings=FollowEdgeSettings,
            doc="Follow(WP): the trained 15-weight tracking controller on the street to WP (Fig. 3.1)",
        )
    ]


def map_arguments(parser) -> None:
    parser.add_argument("file", help="a map YAML file (or the name of a shipped map, e.g. vancouver)")
    parser.add_argument("--out", help="the PNG to write (default: ./<map name>.png)")


def map_command(args) -> int:
    """``hrlkit map FILE``: check a city map (every problem, one line each) and draw it."""
    city = load_map(args.file)
    facts = city.facts()
    out = Path(args.out) if args.out else Path(f"{city.name}.png")
    city.draw(out)
    for key, value in facts.items():
        print(f"  {key:24s} {value}")
    print(f"drawn: {out}")
    return 0


@hookimpl
def register_commands():
    return [hrlkit.Command("map", "check a city map file and draw it as a PNG", map_arguments, map_command)]
