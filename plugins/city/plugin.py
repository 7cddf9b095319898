"""The city world's hooks: the taxi on a city map (hop and drive modes), Follow on a street, adjacent nodes."""
from __future__ import annotations

from pathlib import Path

import hrlkit
from hrlkit import Component, Param, hookimpl

from .citymap import load_map

from .drive import DEFAULT_WEIGHTS, CityDrive, FollowEdge
from .hop import CityHop, adjacent_nodes_domain
from .taxi_on_map import DEFAULT_MAP


def _hop() -> list:
    return [Component("simulator", "city_hop", CityHop, params=[
        Param("map_file", "path", str(DEFAULT_MAP), "the map (YAML), relative to the hierarchy file"),
        Param("speed_kmh", "float", 60.0, "driving speed", low=1.0),
        Param("step_seconds", "float", 0.3, "control step (s)", low=0.01),
        Param("step_reward", "float", -0.75, "reward per control step of driving"),
        Param("brake_decel", "float", 7.0, "braking deceleration when parking (m/s^2)", low=0.1),
        Param("pickup_reward", "float", 0.0, "reward of a valid pickup"),
        Param("dropoff_reward", "float", 1500.0, "reward of a valid drop-off"),
        Param("invalid_reward", "float", -2500.0, "reward of an invalid pickup or drop-off"),
        Param("continuing", "bool", False, "a delivery brings a new passenger instead of ending the episode"),
        Param("max_steps", "int", 1000, "primitive steps after which an episode is cut", low=1),
    ], doc="the thesis's taxi on a city map, one intersection per Hop (Table 2.1)")]


@hookimpl
def register_domains():
    return [Component("domain", "adjacent_nodes", adjacent_nodes_domain,
                      [Param("of", "str", "TaxiLoc", "the state variable holding the current node")],
                      doc="the nodes one edge away on the city map")]


@hookimpl
def register_simulators():
    return _hop() + [Component("simulator", "city_drive", CityDrive, params=[
        Param("map_file", "path", str(DEFAULT_MAP), "the map (YAML), relative to the hierarchy file"),
        Param("car", "str", "race", "car preset (hierarchies/cars/NAME.yaml or a path)"),
        Param("vehicle", "str", "numpy", "vehicle simulator: numpy (fast) or pybullet (live physics only)",
              choices=("numpy", "pybullet")),
        Param("follow_weights", "path", str(DEFAULT_WEIGHTS), "trained Follow weights (JSON) the recorded legs "
              "are driven with"),
        Param("speed_kmh", "float", 60.0, "target speed", low=1.0),
        Param("step_seconds", "float", 0.3, "control step (s)", low=0.01),
        Param("step_reward", "float", -0.75, "reward per Drive step"),
        Param("pickup_reward", "float", 0.0, "reward of a valid pickup"),
        Param("dropoff_reward", "float", 1500.0, "reward of a valid drop-off"),
        Param("invalid_reward", "float", -2500.0, "reward of an invalid pickup or drop-off"),
        Param("arrive_radius", "float", 5.0, "a node is reached within this distance of the street's line and end "
              "(m)", low=0.1),
        Param("node_radius", "float", 25.0, "a car stopped this close to the node it reached is parked there (m)",
              low=0.1),
        Param("leg_timeout", "float", 90.0, "a recorded street must be driven within this time (s)", low=1.0),
        Param("substep", "float", 0.025, "integration substep of the numpy car (s)", low=0.001),
        Param("canonical", "bool", True, "canonical intersection states and replayed legs (numpy car)"),
        Param("continuing", "bool", False, "a delivery brings a new passenger instead of ending the episode"),
        Param("max_steps", "int", 6000, "primitive steps after which an episode is cut", low=1),
    ], doc="the thesis's taxi with continuous vehicle dynamics on a city map (Fig. 2.3 right)")]


@hookimpl
def register_tasks():
    return [Component("task", "follow_edge", FollowEdge, params=[
        Param("weights", "path", None, "Follow weights (JSON); default: the simulator's follow_weights"),
        Param("child", "int", 0, "which child is Drive", low=0),
        Param("waypoint", "str", "WP", "the task parameter holding the adjacent node to drive to"),
    ], doc="Follow(WP): the trained 15-weight tracking controller on the street to WP (Fig. 3.1)")]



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
