"""Generated grid cities: valid, strongly connected maps of any size and scale.

``generate_city`` lays out an N x M grid of blocks ((N + 1) x (M + 1)
intersections) with every block's side drawn uniformly from a length range,
makes a share of the inner streets one-way (each direction equally likely)
and puts the taxi stands on distinct random intersections. The streets
around the edge of the grid stay two-way, which keeps the city strongly
connected whatever the one-way streets do: every intersection lies on a
street whose ends are on the edge, so it can be left along that street and
reached along it from the other end. ``hrlkit map generate`` writes one as a
map file (docs/maps.md), for tests and for designers trying a hierarchy on
a city it was not made for.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hrlkit.yamlio import dump

from .citymap import FORMAT_VERSION, CityMap, loads_map


def _ordinal(k: int) -> str:
    suffix = "th" if 10 <= k % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(k % 10, "th")
    return f"{k}{suffix}"


def _letters(k: int) -> str:
    """A, B, ..., Z, AA, AB, ...: the name of the k-th (0-based) east-west street."""
    out = ""
    k += 1
    while k:
        k, r = divmod(k - 1, 26)
        out = chr(ord("A") + r) + out
    return out


def city_document(
    blocks: tuple[int, int],
    block_length: tuple[float, float],
    oneway_fraction: float,
    stands: int,
    seed: int,
    name: str | None = None,
) -> dict:
    """The map file's content as a dict (see :func:`generate_city`)."""
    cols, rows = blocks
    lo, hi = block_length
    if cols < 1 or rows < 1:
        raise ValueError(f"blocks must be at least 1x1, got {cols}x{rows}")
    if not 0.0 < lo <= hi:
        raise ValueError(f"block lengths must satisfy 0 < LO <= HI, got {lo}..{hi}")
    if not 0.0 <= oneway_fraction <= 1.0:
        raise ValueError(f"the one-way fraction must be in [0, 1], got {oneway_fraction}")
    n_nodes = (cols + 1) * (rows + 1)
    if not 2 <= stands <= n_nodes:
        raise ValueError(f"stands must be between 2 and the {n_nodes} intersections, got {stands}")
    rng = np.random.default_rng(seed)
    xs = np.concatenate([[0.0], np.cumsum(rng.uniform(lo, hi, cols))]).round(1)
    ys = np.concatenate([[0.0], np.cumsum(rng.uniform(lo, hi, rows))]).round(1)
    ew = [f"{_letters(j)} St" for j in range(rows + 1)]  # east-west streets, south to north
    ns = [f"{_ordinal(i + 1)} Ave" for i in range(cols + 1)]  # north-south avenues, west to east

    def node_id(i: int, j: int) -> int:
        return j * (cols + 1) + i + 1

    nodes = [
        {"id": node_id(i, j), "name": f"{ew[j]} & {ns[i]}", "x": float(xs[i]), "y": float(ys[j])}
        for j in range(rows + 1)
        for i in range(cols + 1)
    ]
    streets = []
    for j in range(rows + 1):
        ids = [node_id(i, j) for i in range(cols + 1)]
        streets.append(_street(ew[j], ids, j in (0, rows), oneway_fraction, rng))
    for i in range(cols + 1):
        ids = [node_id(i, j) for j in range(rows + 1)]
        streets.append(_street(ns[i], ids, i in (0, cols), oneway_fraction, rng))
    chosen = sorted(int(k) for k in rng.choice(n_nodes, size=stands, replace=False) + 1)
    by_id = {n["id"]: n["name"] for n in nodes}
    return {
        "format_version": FORMAT_VERSION,
        "name": name or f"grid {cols}x{rows} seed {seed}",
        "units": "m",
        "description": (
            f"A generated grid city: {cols}x{rows} blocks of {lo:g}..{hi:g} m, {oneway_fraction:.0%} of the inner "
            f"streets one-way, {stands} stands, seed {seed} (hrlkit map generate)."
        ),
        "nodes": nodes,
        "streets": streets,
        "stands": [{"node": k, "name": f"Stand {s + 1} ({by_id[k]})"} for s, k in enumerate(chosen)],
    }


def _street(name: str, ids: list[int], edge: bool, oneway_fraction: float, rng: np.random.Generator) -> dict:
    """A street along ``ids``: two-way on the edge of the grid, else one-way with the given chance."""
    oneway = not edge and bool(rng.random() < oneway_fraction)
    if oneway and rng.random() < 0.5:
        ids = ids[::-1]
    return {"name": name, "oneway": oneway, "nodes": ids}


def generate_city(
    blocks: tuple[int, int] = (6, 5),
    block_length: tuple[float, float] = (80.0, 120.0),
    oneway_fraction: float = 0.5,
    stands: int = 8,
    seed: int = 0,
    name: str | None = None,
) -> CityMap:
    """A validated grid city (see the module docstring); the same arguments give the same city."""
    doc = city_document(blocks, block_length, oneway_fraction, stands, seed, name)
    return loads_map(dump(doc), f"<generated {doc['name']}>")


def write_city(path: str | Path, **kwargs: object) -> CityMap:
    """Generate a city (the arguments of :func:`generate_city`) and write it as a map file."""
    doc = city_document(**kwargs)  # type: ignore[arg-type]
    text = f"# {doc['description']}\n" + dump(doc)
    city = loads_map(text, str(path))  # checked before anything is written
    Path(path).write_text(text)
    return city
