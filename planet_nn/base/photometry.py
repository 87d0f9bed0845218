"""Photometry of the lunar regolith: lunar-Lambert reflectance, surface normals, cast shadows.

Everything here is plain torch and runs on any device. Angles are radians, heights metres.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Literal

from planet_nn.base.sun import SunConfig
from planet_nn.config import require

if TYPE_CHECKING:
    import torch

# torch is imported inside the functions: PhotometryConfig is part of every world config,
# and the CLI must reject a bad config in a fraction of a second, before torch loads.

# McEwen (1996), "A precise lunar photometric function", LPSC XXVII, p. 841: the lunar-Lambert
# limb-darkening weight as a cubic in the phase angle g (degrees),
# L(g) = 1 - 0.019 g + 2.42e-4 g^2 - 1.46e-6 g^3 (as used by USGS ISIS "LunarLambertMcEwen").
_MCEWEN_L_COEFFS_DEG = (1.0, -0.019, 2.42e-4, -1.46e-6)


def mcewen_L(phase_rad: torch.Tensor | float) -> torch.Tensor:
    """McEwen's L(g) for phase angle ``g`` in radians, clamped to [0, 1]."""
    import torch

    g = torch.rad2deg(torch.as_tensor(phase_rad, dtype=torch.float32))
    a0, a1, a2, a3 = _MCEWEN_L_COEFFS_DEG
    return (a0 + g * (a1 + g * (a2 + g * a3))).clamp(0.0, 1.0)


def lunar_lambert(
    cos_i: torch.Tensor,
    cos_e: torch.Tensor,
    phase_rad: torch.Tensor | float,
    L: torch.Tensor | float | None = None,
) -> torch.Tensor:
    """Lunar-Lambert reflectance factor ``2 L cos_i / (cos_i + cos_e) + (1 - L) cos_i``.

    ``cos_i``, ``cos_e``: cosines of incidence and emission (any broadcastable shapes);
    ``phase_rad``: phase angle g; ``L``: None uses McEwen's L(g), 1 gives Lommel-Seeliger
    (times 2), 0 gives Lambert. Zero where the sun is behind the surface (cos_i <= 0) or the
    observer is (cos_e <= 0).
    """
    import torch

    cos_i = torch.as_tensor(cos_i)
    cos_e = torch.as_tensor(cos_e, dtype=cos_i.dtype, device=cos_i.device)
    if L is None:
        L = mcewen_L(phase_rad).to(cos_i.device)
    L = torch.as_tensor(L, dtype=cos_i.dtype, device=cos_i.device)
    ci = cos_i.clamp(min=0.0)
    ce = cos_e.clamp(min=0.0)
    ls = 2.0 * ci / (ci + ce).clamp(min=1e-6)
    r = L * ls + (1.0 - L) * ci
    return torch.where((cos_i > 0) & (cos_e > 0), r, torch.zeros_like(r))


@dataclasses.dataclass
class PhotometryConfig:
    """Which reflectance law shades the terrain."""

    law: Literal["lunar_lambert", "lambert", "lommel_seeliger"] = "lunar_lambert"  # reflectance law
    lunar_lambert_L: float | None = None  # fixed L for lunar_lambert; null = McEwen's L(g)
    gain: float = 1.0  # brightness scale applied after the law (exposure of the renderer)

    def __post_init__(self) -> None:
        require(
            self.lunar_lambert_L is None or 0.0 <= self.lunar_lambert_L <= 1.0,
            f"photometry.lunar_lambert_L must be in [0, 1] or null, got {self.lunar_lambert_L}",
        )
        require(self.gain > 0, f"photometry.gain must be positive, got {self.gain}")


def reflectance(
    cos_i: torch.Tensor, cos_e: torch.Tensor, phase_rad: torch.Tensor | float, cfg: PhotometryConfig
) -> torch.Tensor:
    """Reflectance factor under ``cfg.law`` (times ``cfg.gain``); zero where unlit or unseen."""
    if cfg.law == "lambert":
        L = 0.0
    elif cfg.law == "lommel_seeliger":
        L = 1.0
    else:
        L = cfg.lunar_lambert_L
    return cfg.gain * lunar_lambert(cos_i, cos_e, phase_rad, L)


_BAND_ELEMENTS = 1 << 20  # grid or canvas elements per band of rows (surface_normals, cast_shadow)


def surface_normals(height_m: torch.Tensor, res_m: float, out: torch.Tensor | None = None) -> torch.Tensor:
    """Unit normals of a north-up height grid.

    ``height_m``: (..., H, W) metres, row i grows south, column j east.
    Returns (..., 3, H, W) in world axes (x east, y north, z up); central differences inside,
    one-sided at the borders. ``out``: a contiguous (..., 3, H, W) tensor to write them into.
    """
    import torch
    import torch.nn.functional as F

    lead = height_m.shape[:-2]
    h = height_m.reshape(-1, 1, *height_m.shape[-2:])
    hp = F.pad(h, (1, 1, 1, 1), mode="replicate")
    N, _, Hh, W = h.shape
    out = torch.empty(N, 3, Hh, W, device=h.device, dtype=h.dtype) if out is None else out.view(N, 3, Hh, W)
    # In bands of rows (each normal depends on its 3 x 3 neighbourhood only): the same numbers
    # as one pass, without its ~50 bytes per pixel of temporaries.
    step = max(1, _BAND_ELEMENTS // max(W, 1))
    for i0 in range(0, Hh, step):
        i1 = min(Hh, i0 + step)
        band = hp[..., i0 : i1 + 2, :]  # padded rows i0 - 1 .. i1
        # Replicate padding makes the border difference one-sided with half the span; rescale.
        dzdx = (band[..., 1:-1, 2:] - band[..., 1:-1, :-2]) / (2.0 * res_m)
        dzdy = (band[..., :-2, 1:-1] - band[..., 2:, 1:-1]) / (2.0 * res_m)  # north is row - 1
        if W > 1:
            dzdx[..., 0] *= 2.0
            dzdx[..., -1] *= 2.0
        if Hh > 1:
            if i0 == 0:
                dzdy[..., 0, :] *= 2.0
            if i1 == Hh:
                dzdy[..., -1, :] *= 2.0
        n = torch.cat([-dzdx, -dzdy, torch.ones_like(dzdx)], dim=1)  # (N, 3, rows, W)
        out[:, :, i0:i1] = n / n.norm(dim=1, keepdim=True)
    return out.reshape(*lead, 3, *height_m.shape[-2:])


def _light_axes(sun: SunConfig) -> tuple[float, float, float, float]:
    """Horizontal light-travel direction u (away from the sun) and its normal v, in grid pixel
    axes (column j east, row i south): (u_j, u_i, v_j, v_i)."""
    az = math.radians(sun.azimuth_deg)
    u_j, u_i = -math.sin(az), math.cos(az)
    return u_j, u_i, -u_i, u_j


def _canvas_size(height_px: int, width_px: int, sun: SunConfig) -> tuple[int, int]:
    """(n_u, n_v): the shadow canvas of a grid, in grid pixels along u and v."""
    u_j, u_i, v_j, v_i = _light_axes(sun)
    n_u = int(math.ceil(width_px * abs(u_j) + height_px * abs(u_i) - 1e-6)) + 2
    n_v = int(math.ceil(width_px * abs(v_j) + height_px * abs(v_i) - 1e-6)) + 2
    return n_u, n_v


def shadow_anchor(
    height_px: int, width_px: int, sun: SunConfig, oversample: int = 2
) -> tuple[float, float, float, float]:
    """The canvas lattice :func:`cast_shadow` uses on a (height_px, width_px) grid by itself:
    (row, column of its centre, phase along u, phase along v), for ``anchor``.

    Shift the centre into a tile's own pixel frame (subtract the tile's first row and column)
    and the tile samples the same rays at the same points as the whole grid: its shadows then
    equal the whole grid's to float rounding, for any sun azimuth.
    """
    k = max(int(oversample), 1)
    n_u, n_v = _canvas_size(height_px, width_px, sun)
    phase_u, phase_v = (-(n_u - 1) / 2.0) % (1.0 / k), (-(n_v - 1) / 2.0) % 1.0
    return (height_px - 1) / 2.0, (width_px - 1) / 2.0, phase_u, phase_v


def cast_shadow(
    height_m: torch.Tensor,
    res_m: float,
    sun: SunConfig,
    oversample: int = 2,
    anchor: tuple[float, float, float, float] | None = None,
    out: torch.Tensor | None = None,
) -> torch.Tensor:
    """Cast-shadow factor of a height grid under a distant sun: 1 lit, 0 in shadow.

    ``height_m``: (H, W) or (B, H, W) metres. Returns the same shape, float in [0, 1]
    (written into ``out``, a contiguous float32 tensor of that shape, when given).
    ``oversample``: canvas samples per grid pixel along the light, so the ridge that casts a
    shadow is found within 1/oversample pixel of the bilinear surface's true ridge.

    Method: resample the grid onto a canvas rotated so the light travels along canvas rows;
    along each row ``g = h + s tan(el)`` (``s`` the distance travelled by the light) and a
    point is shadowed by how far its ``g`` lies below the running maximum (torch.cummax) of
    the points nearer the sun. That depth is sampled back onto the grid and turned into a
    lit fraction with a one-pixel ramp, which anti-aliases the shadow edge. Exact for any
    azimuth up to the one-pixel resampling. Terrain outside the grid casts no shadow: give a
    halo of (relief / tan(el)) around a tile to include it.

    ``anchor``: None centres the canvas on this grid. A tile of a larger map passes the map's
    :func:`shadow_anchor` moved into its pixel frame, so that for a sun off the grid axes the
    tile's rays and samples are the map's (otherwise the one-pixel resampling falls elsewhere
    in each tile and tiles disagree along shadow edges).
    """
    import torch
    import torch.nn.functional as F

    squeeze = height_m.dim() == 2
    h = height_m[None] if squeeze else height_m
    B, H, W = h.shape
    dev, dt = h.device, torch.float32
    h = h.to(dt)
    tan_el = math.tan(math.radians(sun.elevation_deg))
    u_j, u_i, v_j, v_i = _light_axes(sun)
    # Canvas: rows along v (one grid pixel apart), columns along u (1/k pixel apart). Sizes
    # keep the parity of the grid so an axis-aligned canvas samples the grid's own pixels.
    k = max(int(oversample), 1)
    if anchor is None:
        n_u, n_v = _canvas_size(H, W, sun)
        cj, ci = (W - 1) / 2.0, (H - 1) / 2.0
        u0, v0 = -(n_u - 1) / 2.0, -(n_v - 1) / 2.0  # first canvas column / row, px from the centre
        n_cols, n_rows = k * n_u, n_v
    else:  # the lattice of a larger map, covering this grid's corners plus one pixel
        ci, cj, phase_u, phase_v = anchor
        corners = [(i - ci, j - cj) for i in (-0.5, H - 0.5) for j in (-0.5, W - 0.5)]
        us = [dj * u_j + di * u_i for di, dj in corners]
        vs = [dj * v_j + di * v_i for di, dj in corners]
        u0 = phase_u + math.floor((min(us) - 1.0 - phase_u) * k) / k
        v0 = phase_v + math.floor(min(vs) - 1.0 - phase_v)
        n_cols = int(math.ceil((max(us) + 1.0 - u0) * k)) + 1
        n_rows = int(math.ceil(max(vs) + 1.0 - v0)) + 1
    su = torch.arange(n_cols, device=dev, dtype=dt) / k + u0  # (n_cols,) px along u from the centre
    sv = torch.arange(n_rows, device=dev, dtype=dt) + v0  # (n_rows,) px along v
    slope = res_m * tan_el  # metres the sun ray drops per pixel travelled
    # Canvas rows (and later grid rows) are independent, so both passes run in bands of rows:
    # the same numbers as one pass, without its ~100 bytes per pixel of temporaries.
    ray_top = torch.empty(B, n_rows, n_cols, device=dev, dtype=dt)
    step = max(1, _BAND_ELEMENTS // n_cols)
    for r0 in range(0, n_rows, step):
        svb = sv[r0 : r0 + step]
        jj = cj + su[None, :] * u_j + svb[:, None] * v_j  # (rows, n_cols) grid column of each sample
        ii = ci + su[None, :] * u_i + svb[:, None] * v_i
        grid = torch.stack([(2 * jj + 1) / W - 1, (2 * ii + 1) / H - 1], dim=-1)[None].expand(B, -1, -1, -1)
        rot = F.grid_sample(h[:, None], grid, mode="bilinear", padding_mode="border", align_corners=False)
        rot = rot[:, 0]  # (B, rows, n_cols) heights along the light
        inside = (jj >= -0.5) & (jj <= W - 0.5) & (ii >= -0.5) & (ii <= H - 0.5)
        g = torch.where(inside[None], rot + su * slope, torch.full_like(rot, -torch.inf))
        top = torch.cummax(g, dim=-1).values  # (B, rows, k n_u) highest sun ray so far
        ray_top[:, r0 : r0 + len(svb)] = torch.where(torch.isfinite(top), top, torch.full_like(top, -1e30))
    # Each grid pixel: the running maximum at its canvas position (monotone along u, so it
    # interpolates well) against its own exact g.
    lit = torch.empty(B, H, W, device=dev, dtype=dt) if out is None else out.view(B, H, W)
    gj = torch.arange(W, device=dev, dtype=dt)[None, :] - cj
    step = max(1, _BAND_ELEMENTS // W)
    for i0 in range(0, H, step):
        gi = torch.arange(i0, min(H, i0 + step), device=dev, dtype=dt)[:, None] - ci
        pu = gj * u_j + gi * u_i  # (rows, W) pixels along u
        pv = gj * v_j + gi * v_i
        cu = (pu - u0) * k  # canvas column index
        cv = pv - v0
        back = torch.stack([(2 * cu + 1) / n_cols - 1, (2 * cv + 1) / n_rows - 1], dim=-1)
        top = F.grid_sample(
            ray_top[:, None],
            back[None].expand(B, -1, -1, -1),
            mode="bilinear",
            padding_mode="border",
            align_corners=False,
        )[:, 0]
        depth = top - (h[:, i0 : i0 + len(gi)] + pu * slope)  # (B, rows, W) metres below the highest ray
        # Behind an edge the depth falls by `slope` per pixel: a half-pixel soft edge.
        lit[:, i0 : i0 + len(gi)] = (1.0 - 2.0 * depth / max(slope, 1e-12)).clamp(0.0, 1.0)
    return lit[0] if squeeze else lit
