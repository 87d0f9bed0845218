"""Rover views of a heightfield by the column sweep of docs/design.md, batched over locations.

Method (exact for a level camera, then tilted by a homography):

1. A *level* camera with the rig's centre and azimuth covers the whole tilted field of view.
   Each of its image columns is a vertical plane through the camera centre, i.e. the terrain
   profile along one ground ray. Heights are sampled front to back at camera depths growing
   geometrically from ``near_m`` to ``far_m`` (minus the planet's curvature drop), projected
   to level-image rows, and the running minimum of rows along the ray (``torch.cummin``)
   keeps what is hidden hidden. For every image row, ``torch.searchsorted`` finds the first
   sample that reaches it; the ray/terrain crossing is interpolated linearly between that
   sample and the one before (exact for piecewise-planar profiles). Rows that no sample
   reaches are sky (black).
2. The level inverse depth (linear in the image row on a plane, so bilinear warping keeps it
   exact there) is warped to each tilted view by the homography ``K_view R_tilt K_level^-1``,
   fixed by the rig, so its ``grid_sample`` grid is computed once (what kornia's
   ``warp_perspective`` does, without rebuilding the grid per call: 7x faster here).
3. From each view pixel's ray and depth, the world point it sees is found; albedo, surface
   normal and cast-shadow factor are sampled there from per-layer fields computed once
   (:func:`prepare_terrain`), and shaded with the lunar-Lambert law of ``photometry``.
   Twin worlds (``shading_baked``) show their texture as it is.
4. Lens distortion of a calibrated rig and the random camera artefacts come last.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from typing import Any

import torch
import torch.nn.functional as F

from planet_nn.base.camera import Rig, pixel_grid, tilt_rotation
from planet_nn.base.photometry import cast_shadow, reflectance, surface_normals
from planet_nn.base.raster import Raster, RasterStack, sample_grid
from planet_nn.base.rig_config import RigConfig
from planet_nn.base.sun import SunConfig
from planet_nn.errors import InputError
from planet_nn.render.artefacts import apply_artefacts
from planet_nn.render.config import SurfaceRenderConfig

# ----------------------------------------------------------------------------- terrain


@dataclasses.dataclass
class ShadedTerrain:
    """Terrain layers (finest first) with their shading fields, ready for many renders.

    ``fields[k]``: (5, H, W) float32 on the layer's grid: albedo, normal (x, y, z), lit
    (1 lit, 0 in cast shadow); with ``shading_baked`` (1, H, W), the albedo only, since the
    renderer shows a baked texture as it is (a whole twin zone's 5 channels were GBs). Build
    it with :func:`prepare_terrain` once per terrain and sun, then render any number of
    locations from it.
    """

    layers: list[Raster]
    fields: list[torch.Tensor]
    shading_baked: bool

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max): the union of the layers' footprints, metres."""
        b = [layer.geo.bounds for layer in self.layers]
        return (min(v[0] for v in b), min(v[1] for v in b), max(v[2] for v in b), max(v[3] for v in b))

    @property
    def device(self) -> torch.device:
        return self.layers[0].device

    def _blend(self, per_layer, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        out = per_layer(len(self.layers) - 1)
        for k in range(len(self.layers) - 2, -1, -1):
            inside = self.layers[k].contains(x, y)
            if bool(inside.any()):
                out = torch.where(inside, per_layer(k), out)
        return out

    def height_at(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """Bilinear height (metres) from the finest layer holding each point; x.shape."""
        return self._blend(lambda k: self.layers[k].height_at(x, y), x, y)

    def albedo_at(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return self._blend(lambda k: self.layers[k].albedo_at(x, y), x, y)

    def fields_at(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """(5, *x.shape): albedo, unit normal (3), lit factor at world points ((1, ...) if baked)."""
        return self._blend(lambda k: sample_grid(self.fields[k], self.layers[k].geo, x, y), x, y)


def prepare_terrain(
    terrain: Raster | RasterStack | ShadedTerrain, sun: SunConfig, cfg: SurfaceRenderConfig
) -> ShadedTerrain:
    """Move the terrain to ``cfg.device`` and compute normals and cast shadows per layer."""
    if isinstance(terrain, ShadedTerrain):
        return terrain
    if isinstance(terrain, Raster):
        layers = [terrain]
    elif isinstance(terrain, RasterStack):
        layers = list(terrain.layers)
    else:
        raise InputError(
            f"the renderer needs a Raster, RasterStack or ShadedTerrain, got {type(terrain).__name__}"
        )
    device = torch.device(cfg.device)
    layers = [layer.to(device) for layer in layers]
    baked = bool(terrain.shading_baked)
    fields = []
    for k, layer in enumerate(layers):
        if baked:  # the texture is the image: albedo only, a view of the layer (no copy)
            fields.append(layer.albedo.float()[None])
            continue
        # Each channel written in place, and the layer's albedo a view of channel 0: 24 bytes
        # per pixel held and 36 at the peak, instead of 28 and 44 for a concatenation.
        height = layer.height_m.float()
        field = torch.empty(5, *height.shape, dtype=torch.float32, device=height.device)
        field[0] = layer.albedo
        surface_normals(height, layer.geo.res_m, out=field[1:4])
        if cfg.shadows:
            cast_shadow(height, layer.geo.res_m, sun, out=field[4])
        else:
            field[4] = 1.0
        layers[k] = dataclasses.replace(layer, albedo=field[0])
        fields.append(field)
    return ShadedTerrain(layers=layers, fields=fields, shading_baked=baked)


# ----------------------------------------------------------------------------- cameras


@dataclasses.dataclass
class _LevelCamera:
    """The level camera shared by all views and what maps it onto each tilted view."""

    K: torch.Tensor  # (3, 3) float64 level intrinsics
    height_px: int
    width_px: int
    homographies: torch.Tensor  # (V, 3, 3) float64, level pixel -> view pixel
    grid: torch.Tensor  # (V, H, W, 2) float32: where each view pixel lies in the level image (grid_sample)
    rays: torch.Tensor  # (V, H, W, 3) float32: each view pixel's ray in level coords, z = 1
    depth_scale: torch.Tensor  # (V, H, W) float32: view z-depth per unit level z-depth


def _level_camera(rig: Rig, level_scale: float) -> _LevelCamera:
    """A level pinhole camera whose image holds every view's tilted field of view."""
    H, W = rig.size
    corners = torch.tensor(
        [[-0.5, -0.5, 1.0], [W - 0.5, -0.5, 1.0], [-0.5, H - 0.5, 1.0], [W - 0.5, H - 0.5, 1.0]]
    )
    xs, ys, fxs, fys = [], [], [], []
    for cam in rig.cameras:
        K = cam.K
        d_l = (tilt_rotation(cam.tilt_rad).T @ torch.linalg.inv(K) @ corners.double().T).T  # (4, 3)
        xs.append(d_l[:, 0] / d_l[:, 2])
        ys.append(d_l[:, 1] / d_l[:, 2])
        fxs.append(float(K[0, 0]))
        fys.append(float(K[1, 1]))
    xs, ys = torch.cat(xs), torch.cat(ys)
    fx, fy = max(fxs) * level_scale, max(fys) * level_scale
    margin = 2.0  # pixels, so the bilinear warp never reads past the level image
    width = int(math.ceil(float(xs.max() - xs.min()) * fx + 2 * margin)) + 1
    height = int(math.ceil(float(ys.max() - ys.min()) * fy + 2 * margin)) + 1
    cx = -float(xs.min()) * fx + margin
    cy = -float(ys.min()) * fy + margin
    K_l = torch.tensor([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]], dtype=torch.float64)
    homs, rays, scales, grids = [], [], [], []
    uv1 = torch.cat([pixel_grid(H, W), torch.ones(H, W, 1, dtype=torch.float64)], -1)  # (H, W, 3)
    for cam in rig.cameras:
        R_t = tilt_rotation(cam.tilt_rad)
        homs.append(cam.K @ R_t @ torch.linalg.inv(K_l))
        # The homography is fixed by the rig, so its sampling grid is computed once.
        src = uv1 @ torch.linalg.inv(homs[-1]).T
        src = src[..., :2] / src[..., 2:3]
        scale = torch.tensor([2.0 / (width - 1), 2.0 / (height - 1)], dtype=torch.float64)
        grids.append((src * scale - 1.0).float())
        d_t = uv1 @ torch.linalg.inv(cam.K).T  # (H, W, 3) view rays with z = 1
        d_l = d_t @ R_t  # R_t^T d_t for every pixel
        rays.append((d_l / d_l[..., 2:3]).float())
        scales.append((1.0 / d_l[..., 2]).float())
    return _LevelCamera(
        K_l, height, width, torch.stack(homs), torch.stack(grids), torch.stack(rays), torch.stack(scales)
    )


_LEVEL_CACHE: dict[tuple, _LevelCamera] = {}


def _cached_level_camera(rig: Rig, level_scale: float) -> _LevelCamera:
    key = (repr(rig.cfg), float(level_scale))
    if key not in _LEVEL_CACHE:
        if len(_LEVEL_CACHE) > 16:
            _LEVEL_CACHE.clear()
        _LEVEL_CACHE[key] = _level_camera(rig, level_scale)
    return _LEVEL_CACHE[key]


# ----------------------------------------------------------------------------- render


class _Timer:
    """Accumulates seconds per stage into a dict (synchronising CUDA for honest figures)."""

    def __init__(self, out: dict[str, float] | None, device: torch.device):
        self.out, self.device = out, device

    @contextlib.contextmanager
    def __call__(self, name: str):
        if self.out is None:
            yield
            return
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)
        t0 = time.perf_counter()
        yield
        if self.device.type == "cuda":
            torch.cuda.synchronize(self.device)
        self.out[name] = self.out.get(name, 0.0) + time.perf_counter() - t0


def render_views(
    terrain: Raster | RasterStack | ShadedTerrain | Any,
    positions_xy: torch.Tensor,
    rig: Rig | RigConfig,
    sun: SunConfig,
    cfg: SurfaceRenderConfig,
    generator: torch.Generator | None = None,
    heading_rad: torch.Tensor | float | None = None,
    timings: dict[str, float] | None = None,
) -> dict[str, torch.Tensor]:
    """Render the rig's views at rover positions.

    ``terrain``: a Raster / RasterStack / ShadedTerrain covering every position and its
    horizon, or an object with ``rover_terrain(x_m, y_m) -> RasterStack`` (e.g. the
    procedural World), fetched per location.
    ``positions_xy``: (B, 2) world metres (x east, y north). ``heading_rad``: rover heading
    clockwise from north, a float or (B,); default 0 (facing north).
    ``generator``: seeds the camera artefacts of ``cfg.artefacts`` (only used when enabled).
    ``timings``: if a dict is given, seconds per stage are added to it.

    Returns, on ``cfg.device``:
      ``image`` (B, V, H, W) float32 in [0, 1], black sky;
      ``depth_m`` (B, V, H, W) z-depth along each camera's optical axis, 0 for sky;
      ``sky`` (B, V, H, W) bool; ``xyz_m`` (B, V, 3, H, W) world point seen (camera centre
      for sky); ``camera_xyz_m`` (B, V, 3) camera centres; ``heading_rad`` (B,).
    """
    rig = rig if isinstance(rig, Rig) else Rig(rig)
    device = torch.device(cfg.device)
    timer = _Timer(timings, device)
    pos = torch.as_tensor(positions_xy, dtype=torch.float64)
    if pos.dim() != 2 or pos.shape[-1] != 2:
        raise InputError(f"positions_xy must be (B, 2) metres, got shape {tuple(pos.shape)}")
    if not bool(torch.isfinite(pos).all()):
        raise InputError("positions_xy holds NaN or infinite values")
    B = pos.shape[0]
    heading = _headings(heading_rad, B)
    level = _cached_level_camera(rig, cfg.level_scale)

    if hasattr(terrain, "rover_terrain") and not isinstance(terrain, (Raster, RasterStack, ShadedTerrain)):
        chunks = []
        for b in range(B):
            with timer("terrain"):
                local = prepare_terrain(terrain.rover_terrain(float(pos[b, 0]), float(pos[b, 1])), sun, cfg)
            chunks.append(
                _render_chunk(local, pos[b : b + 1], heading[b : b + 1], rig, level, sun, cfg, timer)
            )
    else:
        with timer("terrain"):
            shaded = prepare_terrain(terrain, sun, cfg)
        _check_inside(shaded, pos)
        step = cfg.chunk_locations
        chunks = [
            _render_chunk(shaded, pos[i : i + step], heading[i : i + step], rig, level, sun, cfg, timer)
            for i in range(0, B, step)
        ]
    out = {k: torch.cat([c[k] for c in chunks]) for k in chunks[0]}
    with timer("artefacts"):
        out["image"] = apply_artefacts(out["image"], cfg.artefacts, generator, rig=rig)
    return out


def _headings(heading_rad: torch.Tensor | float | None, B: int) -> torch.Tensor:
    if heading_rad is None:
        return torch.zeros(B, dtype=torch.float64)
    h = torch.as_tensor(heading_rad, dtype=torch.float64).reshape(-1)
    if h.numel() == 1:
        h = h.expand(B)
    if h.numel() != B or not bool(torch.isfinite(h).all()):
        raise InputError(f"heading_rad must be a finite float or ({B},) tensor, got shape {tuple(h.shape)}")
    return h.contiguous()


def _check_inside(terrain: ShadedTerrain, pos: torch.Tensor) -> None:
    x0, y0, x1, y1 = terrain.bounds
    inside = (pos[:, 0] >= x0) & (pos[:, 0] <= x1) & (pos[:, 1] >= y0) & (pos[:, 1] <= y1)
    if not bool(inside.all()):
        b = int((~inside).nonzero()[0, 0])
        raise InputError(
            f"rover position {b} at ({float(pos[b, 0]):.2f}, {float(pos[b, 1]):.2f}) m is outside the world "
            f"x in [{x0:.2f}, {x1:.2f}], y in [{y0:.2f}, {y1:.2f}]; choose a position inside it"
        )


def _render_chunk(
    terrain: ShadedTerrain,
    pos: torch.Tensor,
    heading: torch.Tensor,
    rig: Rig,
    level: _LevelCamera,
    sun: SunConfig,
    cfg: SurfaceRenderConfig,
    timer: _Timer,
) -> dict[str, torch.Tensor]:
    device = terrain.device
    B, V = pos.shape[0], len(rig)
    H, W = rig.size
    with timer("sweep"):
        ground = terrain.height_at(pos[:, 0].float().to(device), pos[:, 1].float().to(device))  # (B,)
        centres = rig.centres(heading).to(device)  # (B, V, 3) float64, relative to the ground point
        cam = centres.clone()
        cam[..., 0] += pos[:, None, 0].to(device)
        cam[..., 1] += pos[:, None, 1].to(device)
        cam[..., 2] += ground[:, None].double()
        az = rig.azimuths(heading).to(device)  # (B, V)
        fwd = torch.stack([torch.sin(az), torch.cos(az)], -1).float()  # (B, V, 2)
        right = torch.stack([torch.cos(az), -torch.sin(az)], -1).float()
        inv_depth, sky_level = _sweep(terrain, cam.float(), fwd, right, level, cfg)  # (B, V, Hl, Wl)
    with timer("warp"):
        # Level -> view: the homography K_view R_tilt K_level^-1 as a fixed grid_sample grid
        # (the same as kornia's warp_perspective with align_corners, without rebuilding the grid).
        stacked = torch.stack([inv_depth, sky_level.float()], 2).reshape(
            B * V, 2, level.height_px, level.width_px
        )
        grid = level.grid.to(device)[None].expand(B, -1, -1, -1, -1).reshape(B * V, H, W, 2)
        warped = F.grid_sample(stacked, grid, mode="bilinear", padding_mode="border", align_corners=True)
        warped = warped.reshape(B, V, 2, H, W)
        sky = (warped[:, :, 1] > 0.5) | (warped[:, :, 0] <= 0)
        z_level = torch.where(sky, torch.zeros_like(warped[:, :, 0]), 1.0 / warped[:, :, 0].clamp_min(1e-9))
        rays = level.rays.to(device)  # (V, H, W, 3) level coords, z = 1
        # World direction of each pixel's ray per unit level depth: x_l right + z_l forward - y_l up.
        dx = rays[None, ..., 0] * right[..., 0, None, None] + fwd[..., 0, None, None]  # (B, V, H, W)
        dy = rays[None, ..., 0] * right[..., 1, None, None] + fwd[..., 1, None, None]
        dz = -rays[None, ..., 1].expand_as(dx)
        camf = cam.float()
        X = camf[..., 0, None, None] + z_level * dx
        Y = camf[..., 1, None, None] + z_level * dy
        Z = camf[..., 2, None, None] + z_level * dz
        depth = z_level * level.depth_scale.to(device)[None]
    with timer("shading"):
        f = terrain.fields_at(X, Y)  # (5, B, V, H, W)
        albedo = f[0]
        if terrain.shading_baked:
            image = albedo
        else:
            # Explicit sums: reductions over a leading stacked dim are slow on CPU.
            nx, ny, nz = f[1], f[2], f[3]
            inv_n = torch.rsqrt((nx * nx + ny * ny + nz * nz).clamp_min(1e-12))
            inv_d = torch.rsqrt((dx * dx + dy * dy + dz * dz).clamp_min(1e-12))
            sx, sy, sz = sun.direction()
            cos_i = (nx * sx + ny * sy + nz * sz) * inv_n
            cos_e = -(nx * dx + ny * dy + nz * dz) * (inv_n * inv_d)  # towards the camera
            phase = torch.acos((-(dx * sx + dy * sy + dz * sz) * inv_d).clamp(-1.0, 1.0))
            direct = reflectance(cos_i, cos_e, phase, cfg.photometry) * f[4]
            image = cfg.exposure * albedo * (direct + cfg.ambient)
        image = torch.where(sky, torch.zeros_like(image), image).clamp(0.0, 1.0)
        xyz = torch.stack([X, Y, Z], 2)  # (B, V, 3, H, W)
    out = {"image": image, "depth_m": depth, "sky": sky, "xyz_m": xyz}
    if any(c.distorted for c in rig.cameras):
        with timer("distortion"):
            out = _distort(out, rig)
    out["camera_xyz_m"] = cam.float()
    out["heading_rad"] = heading.to(device).float()
    return out


def _sweep(
    terrain: ShadedTerrain,
    cam: torch.Tensor,
    fwd: torch.Tensor,
    right: torch.Tensor,
    level: _LevelCamera,
    cfg: SurfaceRenderConfig,
) -> tuple[torch.Tensor, torch.Tensor]:
    """Level-camera inverse depth (B, V, Hl, Wl) and sky mask by the column sweep.

    ``cam``: (B, V, 3) world camera centres; ``fwd``, ``right``: (B, V, 2) horizontal axes.
    """
    device = cam.device
    Kl = level.K
    fx, fy, cx, cy = float(Kl[0, 0]), float(Kl[1, 1]), float(Kl[0, 2]), float(Kl[1, 2])
    n_s = cfg.samples
    t = torch.logspace(math.log10(cfg.near_m), math.log10(cfg.far_m), n_s, device=device)  # (S,) level depth
    xn = (torch.arange(level.width_px, device=device, dtype=torch.float32) - cx) / fx  # (Wl,)
    dir_x = fwd[..., 0, None] + xn * right[..., 0, None]  # (B, V, Wl) ground-ray direction per unit depth
    dir_y = fwd[..., 1, None] + xn * right[..., 1, None]
    X = cam[..., 0, None, None] + dir_x[..., None] * t  # (B, V, Wl, S)
    Y = cam[..., 1, None, None] + dir_y[..., None] * t
    h = terrain.height_at(X, Y)
    if cfg.planet_radius_m > 0:
        # The surface drops below the tangent plane by d^2 / 2R at horizontal distance d.
        d2 = (t * t)[None, None, None, :] * (1.0 + xn * xn)[None, None, :, None]
        h = h - d2 / (2.0 * cfg.planet_radius_m)
    rows = cy + fy * (cam[..., 2, None, None] - h) / t  # (B, V, Wl, S) level row of each sample
    reach = torch.cummin(rows, dim=-1).values  # highest row reached so far (non-increasing)
    r = torch.arange(level.height_px, device=device, dtype=torch.float32)  # (Hl,) pixel-centre rows
    r = r.expand(*rows.shape[:-1], -1).contiguous()
    # First sample whose running minimum reaches row r: searchsorted on the non-decreasing -reach.
    idx = torch.searchsorted((-reach).contiguous(), -r, side="left")  # (B, V, Wl, Hl)
    sky = idx >= n_s
    k = idx.clamp(1, n_s - 1)
    t_k, t_p = t[k], t[k - 1]
    v_k = torch.gather(rows, -1, k)
    v_p = torch.gather(rows, -1, k - 1)
    # Ray height minus terrain at both samples is proportional to t (v - r): linear crossing.
    g_p = t_p * (v_p - r)
    g_k = t_k * (v_k - r)
    alpha = (g_p / (g_p - g_k).clamp_min(1e-12)).clamp(0.0, 1.0)
    t_hit = torch.where(idx == 0, t[0].expand_as(t_k), t_p + alpha * (t_k - t_p))
    inv_depth = torch.where(sky, torch.zeros_like(t_hit), 1.0 / t_hit)
    return inv_depth.transpose(-1, -2), sky.transpose(-1, -2)  # (B, V, Hl, Wl)


def _distort(out: dict[str, torch.Tensor], rig: Rig) -> dict[str, torch.Tensor]:
    """Apply each view's lens distortion to the pinhole outputs."""
    res = {k: v.clone() for k, v in out.items()}
    for v, camera in enumerate(rig.cameras):
        if not camera.distorted:
            continue
        res["image"][:, v] = camera.distort_images(out["image"][:, v, None])[:, 0]
        res["depth_m"][:, v] = camera.distort_images(out["depth_m"][:, v, None], mode="nearest")[:, 0]
        res["xyz_m"][:, v] = camera.distort_images(out["xyz_m"][:, v], mode="nearest")
        outside = (
            camera.distort_images(torch.ones_like(out["depth_m"][:, v, None]), mode="nearest")[:, 0] < 0.5
        )
        sky = camera.distort_images(out["sky"][:, v, None].float(), mode="nearest")[:, 0] > 0.5
        res["sky"][:, v] = sky | outside
    return res
