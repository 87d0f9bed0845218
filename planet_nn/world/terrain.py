"""The procedural lunar world: height and albedo at any window and resolution.

Height = regional relief (value-noise fBm) + regolith micro-relief (fBm, only octaves the
grid can hold) + craters + rocks. Every term is a function of world coordinates only, so
any window at a given resolution has the same values as the same pixels of a larger one
and tiles stitch seamlessly. Features too small for a grid are left out of it (craters
under 2.5 px, rocks under 2 px, noise octaves under 2 px): the orbital image cannot resolve
what the rover's near field shows.

Rover terrain: each layer (near, far) is cut from fixed tiles of the world's pixel lattice
at that layer's resolution; tiles are generated once and kept in an LRU cache, so repeated
calls around a zone cost a tile assembly, not a terrain evaluation.
"""

from __future__ import annotations

import collections
import math

import numpy as np
import torch
from tqdm import tqdm

from planet_nn.base.mapgeo import MapGeo
from planet_nn.base.raster import Raster, RasterStack
from planet_nn.errors import InputError
from planet_nn.world.config import WorldConfig
from planet_nn.world.craters import CraterArrays, ProfileTable, craters_near
from planet_nn.world.noise import fbm_grid
from planet_nn.world.rocks import RockArrays, rock_profile, rocks_near
from planet_nn.world.zones import Zone, make_zones

_SALT_RELIEF, _SALT_MICRO, _SALT_ALBEDO = 11, 12, 13
_STAMP_CHUNK = 1 << 21  # elements per stamping batch (memory bound)
_BIG_PATCH_PX = 64  # features with wider patches are stamped one by one on their bounding box


class World:
    """A seeded lunar world of ``cfg.size_m`` squared: x east in [0, size], y north in [0, size]."""

    has_orbital_image = False  # True: orbital_image(geo) gives the map (a real orthoimage)

    def __init__(self, cfg: WorldConfig) -> None:
        self.cfg = cfg
        self.seed = int(cfg.seed)
        self.bounds = (0.0, 0.0, float(cfg.size_m), float(cfg.size_m))
        self.zones: dict[str, Zone] = make_zones(cfg.zones)
        self._tiles: collections.OrderedDict = collections.OrderedDict()
        self._crater_table = ProfileTable(cfg.craters)

    # ------------------------------------------------------------------ windows

    def check_inside(self, bounds: tuple[float, float, float, float]) -> None:
        """InputError unless ``bounds`` (x_min, y_min, x_max, y_max) lies in the world."""
        x0, y0, x1, y1 = bounds
        W = self.cfg.size_m
        eps = 1e-6 * max(1.0, W)
        if x0 < -eps or y0 < -eps or x1 > W + eps or y1 > W + eps:
            raise InputError(
                f"window x in [{x0:.2f}, {x1:.2f}], y in [{y0:.2f}, {y1:.2f}] m leaves the world "
                f"[0, {W:g}] x [0, {W:g}] m; ask for a window inside it"
            )

    def raster(self, geo: MapGeo, device: str | torch.device = "cpu", progress: bool = False) -> Raster:
        """Height and albedo of ``geo``'s pixels; generated in tiles of ``cfg.tile_px``."""
        self.check_inside(geo.bounds)
        H, W, tp = geo.height_px, geo.width_px, self.cfg.tile_px
        height = torch.empty(H, W, dtype=torch.float32)
        albedo = torch.empty(H, W, dtype=torch.float32)
        tiles = [(i, j) for i in range(0, H, tp) for j in range(0, W, tp)]
        for i, j in tqdm(tiles, desc="terrain tiles", disable=not progress or len(tiles) < 2, leave=False):
            sub = geo.sub(i, j, min(tp, H - i), min(tp, W - j))
            h, a = self.evaluate(sub)
            height[i : i + sub.height_px, j : j + sub.width_px] = h
            albedo[i : i + sub.height_px, j : j + sub.width_px] = a
        return Raster(height.to(device), albedo.to(device), geo)

    def evaluate(self, geo: MapGeo) -> tuple[torch.Tensor, torch.Tensor]:
        """(height_m, albedo), each (H, W) float32 on the CPU, for one window (no bounds check)."""
        cfg, res = self.cfg, geo.res_m
        x = geo.x_min_m + (torch.arange(geo.width_px, dtype=torch.float64) + 0.5) * res  # (W,)
        y = geo.y_max_m - (torch.arange(geo.height_px, dtype=torch.float64) + 0.5) * res  # (H,)
        min_wl = 2.0 * res
        height = self.relief_height(x, y, min_wl)
        height += fbm_grid(x, y, cfg.micro, self.seed, _SALT_MICRO, min_wl)
        alb_rel = self.relative_albedo(x, y, min_wl)
        bright = torch.zeros_like(height)

        b = geo.bounds
        craters = craters_near(b, cfg.craters, self.seed, self.crater_min_d(res), cfg.craters.ejecta_extent)
        _stamp(
            height,
            bright,
            geo,
            craters.x,
            craters.y,
            craters.D / 2 * cfg.craters.ejecta_extent,
            lambda xn, i: self._crater_table(xn, _col(craters.D, i), _col(craters.freshness, i)),
            craters.D / 2,
        )
        rocks = self.rocks_in(b, res, craters)
        _stamp(
            height,
            bright,
            geo,
            rocks.x,
            rocks.y,
            rocks.D / 2,
            lambda xn, i: rock_profile(xn, _col(rocks.D, i), cfg.rocks),
            rocks.D / 2,
        )
        albedo = (cfg.albedo.base * alb_rel * (1.0 + bright)).clamp(0.005, 1.0)
        return height, albedo.to(torch.float32)

    def relative_albedo(self, x: torch.Tensor, y: torch.Tensor, min_wl: float) -> torch.Tensor:
        """The ground's albedo relative to ``albedo.base`` (H, W) on the grid of ``x`` (W,),
        ``y`` (H,) metres, before craters and rocks brighten it: 1 + ``albedo.variation`` x
        value-noise fBm of wavelengths up to ``albedo.wavelength_m`` (a DTM world may take its
        orthoimage's instead)."""
        cfg = self.cfg
        noise = type(cfg.relief)(
            amplitude_m=1.0, wavelength_max_m=cfg.albedo.wavelength_m, wavelength_min_m=2.0, hurst=0.5
        )
        return 1.0 + cfg.albedo.variation * fbm_grid(x, y, noise, self.seed, _SALT_ALBEDO, min_wl) / 1.6

    def relief_height(self, x: torch.Tensor, y: torch.Tensor, min_wl: float) -> torch.Tensor:
        """The regional relief (H, W) float32 on the grid of ``x`` (W,) and ``y`` (H,) metres:
        value-noise fBm with octaves of at least ``min_wl`` (a DTM world samples its DTM)."""
        return fbm_grid(x, y, self.cfg.relief, self.seed, _SALT_RELIEF, min_wl)

    def keep_out(self, x: float, y: float) -> bool:
        """True where no rover may stand (a DTM world's pit); the procedural Moon has no such place."""
        return False

    def crater_min_d(self, res_m: float) -> float:
        """Smallest crater drawn on a grid of ``res_m``: 2.5 px, and never below d_min_fine_m."""
        return max(self.cfg.craters.d_min_fine_m, 2.5 * res_m)

    def craters_in(self, bounds: tuple[float, float, float, float], res_m: float) -> CraterArrays:
        """Craters a grid of ``res_m`` shows whose reach touches ``bounds``."""
        c = self.cfg.craters
        return craters_near(bounds, c, self.seed, self.crater_min_d(res_m), c.ejecta_extent)

    def rocks_in(
        self, bounds: tuple[float, float, float, float], res_m: float, craters: CraterArrays | None = None
    ) -> RockArrays:
        """Rocks at least 2 px wide on a grid of ``res_m`` touching ``bounds``."""
        if craters is None:
            craters = self.craters_in(bounds, res_m)
        d_lo = max(self.cfg.rocks.d_min_m, 2.0 * res_m)
        return rocks_near(bounds, self.cfg.rocks, self.seed, d_lo, craters)

    # ------------------------------------------------------------------ rover layers

    def rover_terrain(self, x_m: float, y_m: float, device: str | torch.device = "cpu") -> RasterStack:
        """Near-field and far-field rasters around a rover at (x_m, y_m), finest first.

        Near: at least ``rover.near_half_m`` around the rover at ``rover.near_res_m``; far: out
        to ``rover.far_half_m`` at ``rover.far_res_m``; both clamped to the world.
        """
        W = self.cfg.size_m
        if not (0.0 <= x_m <= W and 0.0 <= y_m <= W):
            raise InputError(
                f"rover position ({x_m:.2f}, {y_m:.2f}) m is outside the world [0, {W:g}] m squared"
            )
        rc = self.cfg.rover
        near = self._layer(x_m, y_m, rc.near_half_m, rc.near_res_m, rc.tile_m)
        far = self._layer(x_m, y_m, rc.far_half_m, rc.far_res_m, 8 * rc.tile_m)
        return RasterStack([near.to(device), far.to(device)])

    def prefetch_rover_tiles(self, bounds: tuple[float, float, float, float], progress: bool = True) -> int:
        """Generate the near-field tiles rover_terrain needs anywhere in ``bounds`` (e.g. a zone).

        After this, rover_terrain calls inside ``bounds`` are tile assemblies (a few ms) as long
        as the tiles fit the cache (``rover.cache_tiles``). Returns the number of tiles.
        """
        self.check_inside(bounds)
        rc, W = self.cfg.rover, self.cfg.size_m
        res = rc.near_res_m
        n_world = int(math.floor(W / res + 1e-6))
        tp = max(16, int(round(rc.tile_m / res)))
        x0, y0, x1, y1 = bounds
        j0, j1 = (
            max(0, int((x0 - rc.near_half_m) / res)),
            min(n_world, int(math.ceil((x1 + rc.near_half_m) / res))),
        )
        i0 = max(0, int((W - (y1 + rc.near_half_m)) / res))
        i1 = min(n_world, int(math.ceil((W - (y0 - rc.near_half_m)) / res)))
        keys = [
            (ti, tj)
            for ti in range(i0 // tp, (i1 - 1) // tp + 1)
            for tj in range(j0 // tp, (j1 - 1) // tp + 1)
        ]
        for ti, tj in tqdm(keys, desc="rover tiles", disable=not progress, leave=False):
            self._tile(res, tp, ti, tj, n_world)
        return len(keys)

    def _layer(self, x: float, y: float, half: float, res: float, tile_m: float) -> Raster:
        n_world = int(math.floor(self.cfg.size_m / res + 1e-6))  # world pixels per side at res
        tp = max(16, int(round(tile_m / res)))
        j0 = max(0, int(math.floor((x - half) / res)))
        j1 = min(n_world, int(math.ceil((x + half) / res)))
        i0 = max(0, int(math.floor((self.cfg.size_m - (y + half)) / res)))
        i1 = min(n_world, int(math.ceil((self.cfg.size_m - (y - half)) / res)))
        height = torch.empty(i1 - i0, j1 - j0, dtype=torch.float32)
        albedo = torch.empty_like(height)
        for ti in range(i0 // tp, (i1 - 1) // tp + 1):
            for tj in range(j0 // tp, (j1 - 1) // tp + 1):
                th, ta = self._tile(res, tp, ti, tj, n_world)
                a0, b0 = max(i0, ti * tp), max(j0, tj * tp)
                a1, b1 = min(i1, ti * tp + th.shape[0]), min(j1, tj * tp + th.shape[1])
                height[a0 - i0 : a1 - i0, b0 - j0 : b1 - j0] = th[
                    a0 - ti * tp : a1 - ti * tp, b0 - tj * tp : b1 - tj * tp
                ]
                albedo[a0 - i0 : a1 - i0, b0 - j0 : b1 - j0] = ta[
                    a0 - ti * tp : a1 - ti * tp, b0 - tj * tp : b1 - tj * tp
                ]
        geo = MapGeo(
            x_min_m=j0 * res,
            y_max_m=self.cfg.size_m - i0 * res,
            res_m=res,
            width_px=j1 - j0,
            height_px=i1 - i0,
        )
        return Raster(height, albedo, geo)

    def _tile(self, res: float, tp: int, ti: int, tj: int, n_world: int) -> tuple[torch.Tensor, torch.Tensor]:
        key = (res, tp, ti, tj)
        if key in self._tiles:
            self._tiles.move_to_end(key)
            return self._tiles[key]
        geo = MapGeo(
            x_min_m=tj * tp * res,
            y_max_m=self.cfg.size_m - ti * tp * res,
            res_m=res,
            width_px=min(tp, n_world - tj * tp),
            height_px=min(tp, n_world - ti * tp),
        )
        value = self.evaluate(geo)
        self._tiles[key] = value
        # Two layers share the cache; keep cache_tiles of each.
        while len(self._tiles) > 2 * self.cfg.rover.cache_tiles:
            self._tiles.popitem(last=False)
        return value

    def max_relief_m(self) -> float:
        """A bound on height differences that can cast shadows (sizes the orbital tile halo)."""
        c = self.cfg
        return (
            2.0 * (c.relief.amplitude_m + c.micro.amplitude_m)
            + (c.craters.depth_ratio_fresh + 0.1) * c.craters.d_max_m
        )


def _col(values: np.ndarray, idx: torch.Tensor) -> torch.Tensor:
    """Per-feature values for a batch ``idx`` as a (N, 1, 1) float32 tensor."""
    return torch.from_numpy(values).to(torch.float32)[idx][:, None, None]


def _stamp(height, bright, geo: MapGeo, cx, cy, reach_m, profile, radius_m) -> None:
    """Add features to ``height`` and ``bright`` (H, W) in place.

    ``cx``, ``cy``, ``reach_m``, ``radius_m``: (N,) numpy arrays, metres. ``profile(xn, idx)``
    returns (height, albedo change) for normalised radii ``xn`` (n, P, P) of features ``idx``.
    Features are grouped by patch size so each group is one batched evaluation.
    """
    if len(cx) == 0:
        return
    res, H, W = geo.res_m, geo.height_px, geo.width_px
    half_px = np.ceil(reach_m / res).astype(np.int64) + 1
    # Bucket the patch half-sizes to powers of two: few distinct batch shapes.
    bucket = np.ceil(np.sqrt(2.0) ** np.ceil(2 * np.log2(np.maximum(half_px, 1)))).astype(np.int64)
    ic_all = np.floor((geo.y_max_m - cy) / res).astype(np.int64)
    jc_all = np.floor((cx - geo.x_min_m) / res).astype(np.int64)
    # Flat copies with one spare element at index H * W: patch pixels outside the window are
    # added there and dropped, instead of being masked out (boolean selection costs 5x the
    # additions). The window's pixels receive the same additions in the same order.
    trash = H * W
    h_flat = torch.cat([height.reshape(-1), height.new_zeros(1)])
    b_flat = torch.cat([bright.reshape(-1), bright.new_zeros(1)])
    h_win, b_win = h_flat[:trash].view(H, W), b_flat[:trash].view(H, W)
    for hp in np.unique(bucket):
        sel_all = np.nonzero(bucket == hp)[0]
        P = int(2 * hp + 1)
        if P > _BIG_PATCH_PX:
            _stamp_boxes(h_win, b_win, geo, cx, cy, reach_m, radius_m, profile, sel_all)
            continue
        step = max(1, _STAMP_CHUNK // (P * P))
        off = torch.arange(-hp, hp + 1, dtype=torch.int64)
        for s in range(0, len(sel_all), step):
            sel = torch.from_numpy(sel_all[s : s + step])
            ii = torch.from_numpy(ic_all)[sel][:, None, None] + off[None, :, None]  # (n, P, 1)
            jj = torch.from_numpy(jc_all)[sel][:, None, None] + off[None, None, :]  # (n, 1, P)
            # Offsets in float64 on the small axes, then float32 on the (n, P, P) grid.
            inv_r = (1.0 / torch.from_numpy(radius_m)[sel][:, None, None]).to(torch.float32)
            dx = geo.x_min_m + (jj.to(torch.float64) + 0.5) * res - torch.from_numpy(cx)[sel][:, None, None]
            dy = geo.y_max_m - (ii.to(torch.float64) + 0.5) * res - torch.from_numpy(cy)[sel][:, None, None]
            dx, dy = dx.to(torch.float32) * inv_r, dy.to(torch.float32) * inv_r
            xn = torch.sqrt(dx * dx + dy * dy)  # (n, P, P)
            dh, da = profile(xn, sel)
            valid = ((ii >= 0) & (ii < H)) & ((jj >= 0) & (jj < W))  # (n, P, P)
            flat = torch.where(valid, ii * W + jj, trash).reshape(-1)
            h_flat.index_add_(0, flat, dh.expand_as(valid).reshape(-1))
            b_flat.index_add_(0, flat, da.expand_as(valid).reshape(-1))
    height.copy_(h_win)
    bright.copy_(b_win)


def _stamp_boxes(
    height, bright, geo: MapGeo, cx, cy, reach_m, radius_m, profile, sel_all: np.ndarray
) -> None:
    """Large features one at a time, each on its bounding box clipped to the window."""
    res, H, W = geo.res_m, geo.height_px, geo.width_px
    for k in sel_all:
        j0 = max(0, int(math.floor((cx[k] - reach_m[k] - geo.x_min_m) / res)))
        j1 = min(W, int(math.ceil((cx[k] + reach_m[k] - geo.x_min_m) / res)) + 1)
        i0 = max(0, int(math.floor((geo.y_max_m - cy[k] - reach_m[k]) / res)))
        i1 = min(H, int(math.ceil((geo.y_max_m - cy[k] + reach_m[k]) / res)) + 1)
        if j1 <= j0 or i1 <= i0:
            continue
        inv_r = 1.0 / float(radius_m[k])
        dx = (
            (geo.x_min_m + (torch.arange(j0, j1, dtype=torch.float64) + 0.5) * res - float(cx[k])) * inv_r
        ).float()
        dy = (
            (geo.y_max_m - (torch.arange(i0, i1, dtype=torch.float64) + 0.5) * res - float(cy[k])) * inv_r
        ).float()
        xn = torch.sqrt(dx[None, :] ** 2 + dy[:, None] ** 2)[None]  # (1, h, w)
        dh, da = profile(xn, torch.tensor([int(k)]))
        height[i0:i1, j0:j1] += dh[0]
        bright[i0:i1, j0:j1] += da[0]
