"""A world on a real DTM + orthoimage (``WorldConfig.terrain``), for instance the LROC NAC
Tranquillitatis pit in ``../shared/realdata/lroc_tranquillitatis_pit``.

Height = the DTM (the regional relief of the procedural Moon is replaced) + the procedural
sub-DTM detail of :class:`planet_nn.world.terrain.World`: regolith micro-relief (``micro``),
craters (``craters``) and rocks (``rocks``), seeded, each drawn only on grids fine enough to
hold it (craters >= 2.5 px, rocks and noise octaves >= 2 px). On the DTM's own grid the
detail the world config allows vanishes and the twin world sees the DTM itself. Albedo is
procedural as on the virtual Moon (the orthoimage has its sun baked in), or with
``terrain.albedo: ortho`` the orthoimage over the DTM's shading under the world's (fitted)
sun: ``ortho_relative_albedo``. The orbital map is
the orthoimage resampled onto the requested grid; no sun or sensor model applies to it.

The DTM is read as follows (north up, row 0 the northern edge, pixels edge to edge over
``footprint_m``; world x east in [0, footprint], y north in [0, footprint]):

- values -> metres: ``value / dtype max * dem_range_m``;
- no-data (``nodata_value``): connected regions of at least ``_HOLE_MIN_PX`` pixels are kept as
  holes at the no-data value's height (the source set the pit interior to 0, i.e. 0 m,
  80-120 m below the surroundings: roughly the pit's real depth); smaller ones (stray
  pixels) are filled from the valid pixels around them;
- the 8-bit terraces are smoothed by a Gaussian of ``smooth_sigma_m`` over valid pixels only
  (normalised convolution: the pit floor never bleeds into the rim);
- resampled bicubically, clamped to the range of the 2 x 2 DTM pixels around each point,
  so the pit's cliff does not ring.

Rover locations keep ``keep_out_m`` away from no-data pixels (:meth:`DtmWorld.keep_out`).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from planet_nn.base.mapgeo import MapGeo
from planet_nn.config import resolve_path
from planet_nn.errors import InputError
from planet_nn.world.config import TerrainSource, WorldConfig
from planet_nn.world.terrain import World
from planet_nn.world.zones import Zone

_HOLE_MIN_PX = 16  # no-data regions smaller than this are filled, larger ones stay holes


@dataclasses.dataclass
class DtmProducts:
    """A real DTM and orthoimage of one footprint, read and prepared."""

    height_m: np.ndarray  # (Hd, Wd) float32 metres, smoothed, holes at the no-data height
    nodata: np.ndarray  # (Hd, Wd) bool: True in the holes kept (the pit)
    dem_geo: MapGeo  # the DTM's grid
    ortho: np.ndarray  # (Ho, Wo) uint8 orthoimage
    ortho_geo: MapGeo  # its grid


def _read_image(path: Path, what: str) -> np.ndarray:
    import cv2

    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise InputError(f"cannot read the {what} {path}; give a PNG/TIFF file")
    if image.ndim != 2 or not np.issubdtype(image.dtype, np.integer):
        raise InputError(
            f"{what} {path} must be a single-channel integer image, got {image.shape} {image.dtype}"
        )
    return image


def prepare_dtm(raw: np.ndarray, src: TerrainSource) -> tuple[np.ndarray, np.ndarray, float]:
    """(height_m (H, W) float32, hole mask (H, W) bool, pixel size m) of a raw DTM image."""
    import cv2

    if raw.shape[0] != raw.shape[1]:
        raise InputError(f"the DTM must be square (it covers a square footprint), got {raw.shape}")
    res_m = float(src.footprint_m) / raw.shape[1]
    height = raw.astype(np.float32) * np.float32(src.dem_range_m / float(np.iinfo(raw.dtype).max))
    nodata = raw == src.nodata_value
    if nodata.all():
        raise InputError("the DTM holds no valid pixel (all no-data)")
    count, labels, stats, _ = cv2.connectedComponentsWithStats(nodata.astype(np.uint8), connectivity=8)
    small = np.isin(labels, [k for k in range(1, count) if stats[k, cv2.CC_STAT_AREA] < _HOLE_MIN_PX])
    holes = nodata & ~small
    valid = (~nodata).astype(np.float32)
    sigma_px = src.smooth_sigma_m / res_m
    # Normalised convolution: the mean of the valid neighbours (also fills the small gaps).
    blur = max(sigma_px, 1.0)
    num = cv2.GaussianBlur(height * valid, (0, 0), blur, borderType=cv2.BORDER_REFLECT)
    den = cv2.GaussianBlur(valid, (0, 0), blur, borderType=cv2.BORDER_REFLECT)
    smooth = np.where(den > 1e-3, num / np.maximum(den, 1e-3), height)
    if sigma_px <= 0:
        smooth = np.where(small, smooth, height)
    out = np.where(holes, height, smooth).astype(np.float32)
    return out, holes, res_m


def read_products(src: TerrainSource) -> DtmProducts:
    """Read and prepare the DTM and orthoimage a :class:`TerrainSource` names."""
    raw = _read_image(resolve_path(src.dem, "terrain.dem"), "DTM")
    height, holes, res_m = prepare_dtm(raw, src)
    ortho = _read_image(resolve_path(src.ortho, "terrain.ortho"), "orthoimage")
    if ortho.dtype != np.uint8 or ortho.shape[0] != ortho.shape[1]:
        raise InputError(f"the orthoimage must be a square 8-bit grey image, got {ortho.shape} {ortho.dtype}")
    fp = float(src.footprint_m)
    dem_geo = MapGeo(0.0, fp, res_m, raw.shape[1], raw.shape[0])
    ortho_geo = MapGeo(0.0, fp, fp / ortho.shape[1], ortho.shape[1], ortho.shape[0])
    return DtmProducts(height, holes, dem_geo, ortho, ortho_geo)


def _sample_grid(geo: MapGeo, x: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """(grid (1, H, W, 2) for ``F.grid_sample`` over ``geo``, yy, xx (H, W) metres) of the grid
    of ``x`` (W,), ``y`` (H,) metres."""
    yy, xx = torch.meshgrid(y, x, indexing="ij")
    gx = (2.0 * (xx - geo.x_min_m) / (geo.width_px * geo.res_m) - 1.0).float()
    gy = (2.0 * (geo.y_max_m - yy) / (geo.height_px * geo.res_m) - 1.0).float()
    return torch.stack([gx, gy], dim=-1)[None], yy, xx


def sample_clamped_bicubic(dem: torch.Tensor, geo: MapGeo, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Bicubic sample of a (Hd, Wd) grid on the grid of ``x`` (W,), ``y`` (H,) metres, clamped
    to the min / max of the 2 x 2 pixels around each point (no overshoot at cliffs). (H, W)."""
    grid, yy, xx = _sample_grid(geo, x, y)
    field = dem[None, None]
    cubic = F.grid_sample(field, grid, mode="bicubic", padding_mode="border", align_corners=False)[0, 0]
    # the 2 x 2 neighbourhood of each point: pixel-centre coordinates, floor and floor + 1
    fi = ((geo.y_max_m - yy) / geo.res_m - 0.5).clamp(0, geo.height_px - 1)
    fj = ((xx - geo.x_min_m) / geo.res_m - 0.5).clamp(0, geo.width_px - 1)
    i0, j0 = fi.floor().long(), fj.floor().long()
    i1, j1 = (i0 + 1).clamp(max=geo.height_px - 1), (j0 + 1).clamp(max=geo.width_px - 1)
    corners = torch.stack([dem[i0, j0], dem[i0, j1], dem[i1, j0], dem[i1, j1]])
    return torch.minimum(torch.maximum(cubic, corners.min(0).values), corners.max(0).values).contiguous()


def sample_bilinear(field: torch.Tensor, geo: MapGeo, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Bilinear sample of a (Hg, Wg) grid on the grid of ``x`` (W,), ``y`` (H,) metres, the
    border value beyond the edge. (H, W) float32."""
    grid = _sample_grid(geo, x, y)[0]
    out = F.grid_sample(
        field[None, None].float(), grid, mode="bilinear", padding_mode="border", align_corners=False
    )
    return out[0, 0].contiguous()


# relative albedo kept within: mare albedo varies by tens of percent, fresh ejecta up to 2x;
# beyond it is the orthoimage's noise over dim shading or the DTM's smoothing at the pit's rim
ORTHO_ALBEDO_RANGE = (0.5, 2.0)


def ortho_relative_albedo(world: DtmWorld) -> np.ndarray:
    """The orthoimage's albedo relative to its median, (Ho, Wo) float32 on the orthoimage grid.

    The orthoimage divided by the DTM's shading under the world's sun (``sun``, the
    orthoimage's own, estimated) and photometric law on the orthoimage's grid (the DTM sampled
    as the world samples it; no cast shadows: the fitted sun is high), over the median of the
    valid pixels, clipped to ``ORTHO_ALBEDO_RANGE``; 1 in the holes and where the DTM is
    unlit. What the 2 m DTM does not carry (metre-scale craters, ejecta) stays in it, so the
    rover sees the orthoimage's texture under its own light.
    """
    from planet_nn.base.photometry import reflectance, surface_normals

    p, cfg = world.products, world.cfg
    # shaded on the DTM's own grid, then sampled bilinearly: normals of the DTM sampled finer
    # ripple with its pixels, which would print a grid into the albedo
    n = surface_normals(world._dem, p.dem_geo.res_m)
    sun = torch.tensor(cfg.sun.direction(), dtype=torch.float32)
    cos_i = (n * sun[:, None, None]).sum(0)
    phase = math.pi / 2 - math.radians(cfg.sun.elevation_deg)  # a nadir view
    geo = p.ortho_geo
    x = geo.x_min_m + (torch.arange(geo.width_px, dtype=torch.float64) + 0.5) * geo.res_m
    y = geo.y_max_m - (torch.arange(geo.height_px, dtype=torch.float64) + 0.5) * geo.res_m
    shade = sample_bilinear(reflectance(cos_i, n[2], phase, cfg.photometry), p.dem_geo, x, y).numpy()
    holes = sample_bilinear(torch.from_numpy(p.nodata.astype(np.float32)), p.dem_geo, x, y).numpy() > 0.0
    valid = ~holes & (p.ortho > 0) & (shade > 0.05 * float(shade.max()))
    ratio = np.ones(shade.shape, np.float64)
    ratio[valid] = p.ortho[valid].astype(np.float64) / shade[valid]
    rel = np.clip(ratio / np.median(ratio[valid]), *ORTHO_ALBEDO_RANGE)
    rel[~valid] = 1.0
    return rel.astype(np.float32)


class DtmWorld(World):
    """A :class:`World` whose regional relief is a real DTM and whose orbital map is a real
    orthoimage; one zone, ``test``, of ``terrain.test_zone_m`` centred in the footprint."""

    has_orbital_image = True

    def __init__(self, cfg: WorldConfig) -> None:
        if cfg.terrain is None:
            raise InputError("a DtmWorld needs a world config with terrain: {dem, ortho, ...}")
        super().__init__(cfg)
        src = cfg.terrain
        self.products = read_products(src)
        self._dem = torch.from_numpy(self.products.height_m)
        side, centre = src.test_zone_m, src.footprint_m / 2
        self.zones = {"test": Zone("test", centre - side / 2, centre - side / 2, side)}
        self._keep_out_px = self._keep_out_distance()
        self._ortho_albedo = torch.from_numpy(ortho_relative_albedo(self)) if src.albedo == "ortho" else None

    def relative_albedo(self, x: torch.Tensor, y: torch.Tensor, min_wl: float) -> torch.Tensor:
        """``terrain.albedo: ortho``: the orthoimage's relative albedo (``ortho_relative_albedo``)
        sampled bilinearly on the grid of ``x`` (W,), ``y`` (H,) metres; else the virtual
        Moon's noise."""
        if self._ortho_albedo is None:
            return super().relative_albedo(x, y, min_wl)
        return sample_bilinear(self._ortho_albedo, self.products.ortho_geo, x, y)

    def relief_height(self, x: torch.Tensor, y: torch.Tensor, min_wl: float) -> torch.Tensor:
        """The DTM on the grid of ``x`` (W,), ``y`` (H,) metres (clamped bicubic), (H, W) float32."""
        return sample_clamped_bicubic(self._dem, self.products.dem_geo, x, y)

    def max_relief_m(self) -> float:
        """The DTM's range (the pit included) plus what the sub-DTM detail can add."""
        c, h = self.cfg, self.products.height_m
        detail = 2.0 * c.micro.amplitude_m + (c.craters.depth_ratio_fresh + 0.1) * c.craters.d_max_m
        return float(h.max() - h.min()) + detail

    def orbital_image(self, geo: MapGeo) -> np.ndarray:
        """The orthoimage resampled bilinearly onto ``geo``, (H, W) uint8 (its own sun, no sensor model)."""
        from planet_nn.base.pixels import resample_onto

        self.check_inside(geo.bounds)
        return resample_onto(self.products.ortho, self.products.ortho_geo, geo)

    def _keep_out_distance(self) -> np.ndarray:
        """Distance (metres) of every DTM pixel to the nearest hole pixel (inf without holes)."""
        import cv2

        holes = self.products.nodata
        if not holes.any():
            return np.full(holes.shape, np.inf, np.float32)
        dist = cv2.distanceTransform((~holes).astype(np.uint8), cv2.DIST_L2, 5)
        return dist * np.float32(self.products.dem_geo.res_m)

    def keep_out(self, x: float, y: float) -> bool:
        """True where a rover may not stand: within ``terrain.keep_out_m`` of a hole (the pit)."""
        geo = self.products.dem_geo
        i, j = geo.xy_to_ij(x, y)
        i = int(np.clip(round(float(i)), 0, geo.height_px - 1))
        j = int(np.clip(round(float(j)), 0, geo.width_px - 1))
        # one DTM pixel of slack: the distance is measured between pixel centres
        return bool(self._keep_out_px[i, j] < self.cfg.terrain.keep_out_m + geo.res_m)


# ----------------------------------------------------------------------------- the orthoimage's sun


def estimate_sun(
    world: DtmWorld,
    elevations_deg: np.ndarray | None = None,
    azimuths_deg: np.ndarray | None = None,
) -> dict:
    """The sun that best explains the orthoimage's shading of the DTM.

    The orthoimage is block-averaged onto the DTM grid; the DTM is shaded by the world's
    photometric law (no albedo, no cast shadows: a high sun), and the Pearson correlation of
    the two over the valid pixels (holes and a ``keep_out_m`` ring excluded) is maximised on
    a grid of elevations and azimuths. Returns {"elevation_deg", "azimuth_deg",
    "correlation", "pixels", "second_best": {...} (the best 90 deg or more away in azimuth: how
    well the azimuth is determined), "best_by_elevation": {el: correlation} (how well the
    elevation is: barely, since shading by gentle slopes is nearly linear in them)}.
    """
    from planet_nn.base.photometry import reflectance, surface_normals
    from planet_nn.base.sun import SunConfig

    p = world.products
    els = np.arange(4.0, 89.0, 2.0) if elevations_deg is None else np.asarray(elevations_deg)
    azs = np.arange(0.0, 360.0, 5.0) if azimuths_deg is None else np.asarray(azimuths_deg)
    import cv2

    small = cv2.resize(p.ortho, (p.dem_geo.width_px, p.dem_geo.height_px), interpolation=cv2.INTER_AREA)
    ortho = small.astype(np.float64)
    use = (world._keep_out_px > world.cfg.terrain.keep_out_m + 2 * p.dem_geo.res_m) & (small > 0)
    use[:2], use[-2:], use[:, :2], use[:, -2:] = False, False, False, False
    n = surface_normals(torch.from_numpy(p.height_m), p.dem_geo.res_m)
    o = ortho[use] - ortho[use].mean()
    results = []
    for el in els:
        for az in azs:
            sun = SunConfig(float(el), float(az))
            s = torch.tensor(sun.direction(), dtype=torch.float32)
            cos_i = (n * s[:, None, None]).sum(0)
            phase = math.pi / 2 - math.radians(el)
            r = reflectance(cos_i, n[2], phase, world.cfg.photometry).numpy().astype(np.float64)[use]
            r = r - r.mean()
            corr = float((o * r).sum() / math.sqrt((o * o).sum() * (r * r).sum() + 1e-30))
            results.append((corr, float(el), float(az)))
    best = max(results)
    by_elevation = {f"{el:g}": round(max(r[0] for r in results if r[1] == el), 4) for el in els}
    other = max((r for r in results if abs(((r[2] - best[2] + 180.0) % 360.0) - 180.0) >= 90.0), default=best)
    return {
        "elevation_deg": best[1],
        "azimuth_deg": best[2],
        "correlation": round(best[0], 4),
        "pixels": int(use.sum()),
        "second_best": {
            "elevation_deg": other[1],
            "azimuth_deg": other[2],
            "correlation": round(other[0], 4),
        },
        "best_by_elevation": by_elevation,
    }


def main(argv: list[str] | None = None) -> int:
    """``python -m planet_nn.world.dtm WORLD.yaml``: print the orthoimage's estimated sun as JSON."""
    import argparse
    import json

    from planet_nn.config import load_config

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("config", help="world YAML with a terrain: section")
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args(argv)
    cfg = load_config(WorldConfig, args.config, args.overrides)
    print(json.dumps(estimate_sun(DtmWorld(cfg)), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
