"""Blocks of a zone: which tile of the zone renders a location and what its layers cover.

The area where a zone's locations lie (the zone less ``location_margin_m``), ``(x0, y0, x1,
y1)``, is cut into squares of ``side_m`` from its south-west corner (the last row and column
are narrower). A location is rendered from the block holding it,
a pure function of its position, so its views never depend on the shard, the worker or
which block was prepared first.

A block's fine (near) layer is what the renderer samples inside it: it covers the block
grown by the near-field reach on every side, so every point within ``near_half_m`` of a
location in the block lies in it (the same guarantee as ``World.rover_terrain`` for one
location; farther points fall to the far layer). Cast shadows are computed on a larger
*shading* window, grown towards the sun by the shadow reach, then cropped to the near
layer: shadows cast from up to that reach outside the layer are kept.

Placement: locations drawn uniformly over the whole zone would put every block of the zone
in every shard (each location paying for its own block at thesis scale). With blocks on, a
zone's locations are *stratified* by block instead: the blocks in serpentine order (row by
row, alternating direction, so consecutive blocks touch) share the zone's ids in proportion
to their area inside the location margin, and each location is uniform inside its block.
The density over the zone stays uniform; a shard covers a run of neighbouring blocks, so a
worker prepares each block about once and repairing a shard costs its own few blocks.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from planet_nn.errors import ConfigError

Bounds = tuple[float, float, float, float]  # (x_min, y_min, x_max, y_max) metres


def block_of(area: Bounds, side_m: float, x: float, y: float) -> tuple[int, int]:
    """(column, row) of the block holding (x, y): counted east and north from the area's corner."""
    x0, y0, x1, y1 = area
    nx, ny = block_counts(area, side_m)
    bx = min(max(int(math.floor((x - x0) / side_m)), 0), nx - 1)
    by = min(max(int(math.floor((y - y0) / side_m)), 0), ny - 1)
    return bx, by


def block_counts(zone: Bounds, side_m: float) -> tuple[int, int]:
    """Blocks per zone along x and y."""
    x0, y0, x1, y1 = zone
    return max(1, math.ceil((x1 - x0) / side_m - 1e-9)), max(1, math.ceil((y1 - y0) / side_m - 1e-9))


def block_bounds(zone: Bounds, side_m: float, block: tuple[int, int]) -> Bounds:
    """The part of the zone that block (column, row) covers."""
    x0, y0, x1, y1 = zone
    bx, by = block
    east, north = min(x1, x0 + (bx + 1) * side_m), min(y1, y0 + (by + 1) * side_m)
    return (x0 + bx * side_m, y0 + by * side_m, east, north)


def shadow_reach_m(relief_m: float, elevation_deg: float, cap_m: float) -> float:
    """Longest shadow terrain of ``relief_m`` casts under a sun ``elevation_deg`` high, at most ``cap_m``."""
    tan_el = math.tan(math.radians(elevation_deg))
    return min(cap_m, relief_m / tan_el) if tan_el > 0 else cap_m


def grown(b: Bounds, margin_m: float) -> Bounds:
    return (b[0] - margin_m, b[1] - margin_m, b[2] + margin_m, b[3] + margin_m)


def towards_sun(b: Bounds, reach_m: float, azimuth_deg: float) -> Bounds:
    """``b`` grown by ``reach_m`` along the direction the light comes from (where casters lie)."""
    az = math.radians(azimuth_deg)
    sx, sy = math.sin(az), math.cos(az)  # horizontal direction to the sun, x east, y north
    return (
        b[0] - reach_m * max(0.0, -sx),
        b[1] - reach_m * max(0.0, -sy),
        b[2] + reach_m * max(0.0, sx),
        b[3] + reach_m * max(0.0, sy),
    )


def clipped(b: Bounds, world: Bounds) -> Bounds:
    return (max(world[0], b[0]), max(world[1], b[1]), min(world[2], b[2]), min(world[3], b[3]))


def centred_square(b: Bounds, side_m: float) -> Bounds:
    """The square of ``side_m`` centred on ``b`` (callers check that it fits)."""
    cx, cy, h = (b[0] + b[2]) / 2, (b[1] + b[3]) / 2, side_m / 2
    return (cx - h, cy - h, cx + h, cy + h)


def visit_order(keys: list[tuple[int, int]], group: int = 1) -> list[int]:
    """Indices of ``keys`` grouped block by block, each block once, in the order the blocks
    first appear (locations in input order within a block); with ``group`` > 1, first by
    square of ``group`` x ``group`` blocks, also in order of first appearance.

    Stratified ids (see the module docstring) come block by block already, so a shard ends in
    the block its last id lies in: the block the next shard starts in.
    """
    first_block: dict[tuple[int, int], int] = {}
    first_square: dict[tuple[int, int], int] = {}
    for k, (bx, by) in enumerate(keys):
        first_block.setdefault((bx, by), k)
        first_square.setdefault((bx // group, by // group), k)

    def key(k: int) -> tuple[int, int, int]:
        bx, by = keys[k]
        return first_square[(bx // group, by // group)], first_block[(bx, by)], k

    return sorted(range(len(keys)), key=key)


def serpentine(nx: int, ny: int) -> list[tuple[int, int]]:
    """(column, row) of an nx x ny grid row by row, alternating direction, so neighbours touch."""
    return [(bx, by) for by in range(ny) for bx in (range(nx) if by % 2 == 0 else reversed(range(nx)))]


@functools.lru_cache(maxsize=16)
def placement_cells(area: Bounds, side_m: float, group: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(blocks (n, 4) of ``area`` in serpentine order, their cumulative area share (n,)).

    With ``group`` > 1 the blocks come square by square of ``group`` x ``group`` blocks (the
    squares in serpentine order, the blocks of each in serpentine order), so that the blocks
    sharing a far layer (``rover_blocks.far_side_m``) are consecutive."""
    if not (area[2] > area[0] and area[3] > area[1]):
        raise ConfigError(f"the location margin leaves no room in the zone (locations in {area})")
    nx, ny = block_counts(area, side_m)
    if group == 1:
        order = serpentine(nx, ny)
    else:
        order = []
        for gx, gy in serpentine(math.ceil(nx / group), math.ceil(ny / group)):
            cols, rows = min(group, nx - gx * group), min(group, ny - gy * group)
            order += [(gx * group + bx, gy * group + by) for bx, by in serpentine(cols, rows)]
    cells = [block_bounds(area, side_m, b) for b in order]
    rects = np.array(cells, dtype=np.float64)
    area = (rects[:, 2] - rects[:, 0]) * (rects[:, 3] - rects[:, 1])
    return rects, np.cumsum(area) / area.sum()


def placement_cell(area: Bounds, side_m: float, k: int, count: int, group: int = 1) -> Bounds:
    """The block of location ``k`` of the zone's ``count``: the one holding quantile (k + 0.5) / count
    (blocks ordered as :func:`placement_cells` with ``group``)."""
    rects, share = placement_cells(area, side_m, group)
    b = min(int(np.searchsorted(share, (k + 0.5) / count, side="right")), len(rects) - 1)
    return tuple(float(v) for v in rects[b])
