"""The city world's hooks: the taxi on a city map (hop and drive modes), Follow on a street, adjacent nodes."""

from __future__ import annotations

from pathlib import Path

import hrlkit
from hrlkit import Component, hookimpl

from .citymap import load_map
from .drive import CityDrive, CityDriveSettings, FollowEdge, FollowEdgeSettings
from .generate import write_city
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
    parser.add_argument(
        "file", help="a map YAML file (or the name of a shipped map, e.g. vancouver); or 'generate' to make a city"
    )
    parser.add_argument("--out", help="the PNG to write (default: ./<map name>.png); with generate, the map file")
    gen = parser.add_argument_group("generate (hrlkit map generate --out FILE ...)")
    gen.add_argument("--blocks", default="6x5", help="blocks east-west x north-south (default 6x5)")
    gen.add_argument("--block-length", default="80..120", help="LO..HI: each block side in metres (default 80..120)")
    gen.add_argument("--oneway-fraction", type=float, default=0.5, help="share of inner streets one-way (0.5)")
    gen.add_argument("--stands", type=int, default=8, help="taxi stands on distinct intersections (default 8)")
    gen.add_argument("--seed", type=int, default=0, help="the same seed gives the same city (default 0)")


def _pair(text: str, sep: str, what: str, kind: type) -> tuple:
    parts = text.split(sep)
    try:
        if len(parts) != 2:
            raise ValueError
        return kind(parts[0]), kind(parts[1])
    except ValueError:
        raise hrlkit.RunError(f"{what} must look like A{sep}B, got '{text}'") from None


def map_command(args) -> int:
    """``hrlkit map FILE``: check a city map (every problem, one line each) and draw it; or generate one."""
    if args.file == "generate":
        return _generate(args)
    city = load_map(args.file)
    facts = city.facts()
    out = Path(args.out) if args.out else Path(f"{city.name}.png")
    city.draw(out)
    for key, value in facts.items():
        print(f"  {key:24s} {value}")
    print(f"drawn: {out}")
    return 0


def _generate(args) -> int:
    if not args.out:
        raise hrlkit.RunError("hrlkit map generate needs --out FILE (the map file to write)")
    out = Path(args.out)
    if out.exists():
        raise hrlkit.RunError(f"{out} exists; hrlkit map generate does not overwrite files")
    blocks = _pair(args.blocks, "x", "--blocks", int)
    lengths = _pair(args.block_length, "..", "--block-length", float)
    try:
        city = write_city(
            out,
            blocks=blocks,
            block_length=lengths,
            oneway_fraction=args.oneway_fraction,
            stands=args.stands,
            seed=args.seed,
        )
    except ValueError as exc:
        raise hrlkit.RunError(f"hrlkit map generate: {exc}") from None
    for key, value in city.facts().items():
        print(f"  {key:24s} {value}")
    print(f"  {'median_street_m':24s} {city.median_street_length():g}")
    print(f"written: {out}")
    return 0


@hookimpl
def register_commands():
    return [hrlkit.Command("map", "check a city map file and draw it as a PNG", map_arguments, map_command)]
