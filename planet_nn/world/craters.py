"""Crater population (cumulative N(>D) = K D^-b per m^2) and crater morphology.

Craters are drawn per size octave [D, 2D) in square cells whose size grows with D; each
cell has its own random stream seeded by (world seed, octave, cell), so the craters near a
window are found without drawing the whole world, and a window's craters never depend on
the window. Morphology (Pike 1977; McGetchin et al. 1973): a parabolic bowl of depth/D
about 0.2 when fresh, a raised rim about 0.04 D, ejecta thinning as (r/R)^-3; degraded
craters are shallower with soft rims; fresh walls and ejecta are brighter (immature soil).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import torch

from planet_nn.world.config import CraterConfig

_CRATER_STREAM = 1  # random-stream tag of craters (rocks use another)


@dataclasses.dataclass
class CraterArrays:
    """A list of craters; all arrays (N,) float64."""

    x: np.ndarray  # centre east, metres
    y: np.ndarray  # centre north, metres
    D: np.ndarray  # rim diameter, metres
    freshness: np.ndarray  # 1 fresh .. 0 fully degraded

    def __len__(self) -> int:
        return len(self.D)

    @staticmethod
    def concat(parts: list[CraterArrays]) -> CraterArrays:
        if not parts:
            e = np.zeros(0)
            return CraterArrays(e, e.copy(), e.copy(), e.copy())
        return CraterArrays(
            *(np.concatenate([getattr(p, f) for p in parts]) for f in ("x", "y", "D", "freshness"))
        )


def octaves(d_lo_m: float, d_hi_m: float) -> list[tuple[float, float]]:
    """Diameter bins [D, 2D) from ``d_lo_m`` up to ``d_hi_m`` (last bin truncated)."""
    out, d = [], d_lo_m
    while d < d_hi_m - 1e-12:
        out.append((d, min(2 * d, d_hi_m)))
        d *= 2
    return out


def expected_count(cfg: CraterConfig, d_lo: float, d_hi: float, area_m2: float) -> float:
    """Mean number of craters with D in [d_lo, d_hi) over ``area_m2``."""
    return cfg.K * (d_lo**-cfg.b - d_hi**-cfg.b) * area_m2


def sample_diameters(
    cfg: CraterConfig, d_lo: float, d_hi: float, n: int, rng: np.random.Generator
) -> np.ndarray:
    """``n`` diameters from the truncated power law N(>D) ~ D^-b on [d_lo, d_hi)."""
    u = rng.random(n)
    a, c = d_lo**-cfg.b, d_hi**-cfg.b
    return (a - u * (a - c)) ** (-1.0 / cfg.b)


def sample_freshness(cfg: CraterConfig, n: int, rng: np.random.Generator) -> np.ndarray:
    """Freshness in [0, 1]: a ``fresh_fraction`` share in [0.8, 1], the rest in [0, 0.6)."""
    fresh = rng.random(n) < cfg.fresh_fraction
    return np.where(fresh, 0.8 + 0.2 * rng.random(n), 0.6 * rng.random(n))


def generate_craters(area_m2: float, cfg: CraterConfig, rng: np.random.Generator) -> CraterArrays:
    """A crater population over a square of ``area_m2`` with corner at (0, 0), D in [d_min_m, d_max_m).

    For checking the size-frequency law: counts are Poisson with the configured mean.
    """
    side = math.sqrt(area_m2)
    parts = []
    for d_lo, d_hi in octaves(cfg.d_min_m, cfg.d_max_m):
        n = int(rng.poisson(expected_count(cfg, d_lo, d_hi, area_m2)))
        D = sample_diameters(cfg, d_lo, d_hi, n, rng)
        parts.append(
            CraterArrays(rng.random(n) * side, rng.random(n) * side, D, sample_freshness(cfg, n, rng))
        )
    return CraterArrays.concat(parts)


def cell_size_m(d_hi_m: float) -> float:
    """Cell side for craters of one octave: wide enough that a crater's reach spans few cells."""
    return max(16.0, 8.0 * d_hi_m)


def craters_near(
    bounds: tuple[float, float, float, float], cfg: CraterConfig, seed: int, d_lo_m: float, reach_radii: float
) -> CraterArrays:
    """Every crater with D >= ``d_lo_m`` whose reach (``reach_radii`` radii) touches ``bounds``.

    ``bounds`` = (x_min, y_min, x_max, y_max) metres. Deterministic per (seed, octave, cell).
    """
    x0, y0, x1, y1 = bounds
    parts = []
    base = cfg.d_min_fine_m
    for k, (d_lo, d_hi) in enumerate(octaves(base, cfg.d_max_m)):
        if d_hi <= d_lo_m:
            continue
        reach = reach_radii * d_hi / 2
        cell = cell_size_m(d_hi)
        ci0, ci1 = math.floor((x0 - reach) / cell), math.floor((x1 + reach) / cell)
        cj0, cj1 = math.floor((y0 - reach) / cell), math.floor((y1 + reach) / cell)
        mean = expected_count(cfg, d_lo, d_hi, cell * cell)
        for ci in range(ci0, ci1 + 1):
            for cj in range(cj0, cj1 + 1):
                rng = np.random.default_rng(
                    [seed & 0xFFFFFFFF, _CRATER_STREAM, k, ci & 0xFFFFFFFF, cj & 0xFFFFFFFF]
                )
                n = int(rng.poisson(mean))
                if n == 0:
                    continue
                x = (ci + rng.random(n)) * cell
                y = (cj + rng.random(n)) * cell
                D = sample_diameters(cfg, d_lo, d_hi, n, rng)
                f = sample_freshness(cfg, n, rng)
                r = reach_radii * D / 2
                keep = (D >= d_lo_m) & (x + r >= x0) & (x - r <= x1) & (y + r >= y0) & (y - r <= y1)
                if keep.any():
                    parts.append(CraterArrays(x[keep], y[keep], D[keep], f[keep]))
    return CraterArrays.concat(parts)


def crater_profile(
    x: torch.Tensor, D: torch.Tensor, f: torch.Tensor, cfg: CraterConfig
) -> tuple[torch.Tensor, torch.Tensor]:
    """Height (metres) and relative albedo change of craters at normalised radius ``x = r / R``.

    ``x``, ``D`` (metres), ``f`` (freshness) broadcast together. Zero beyond ``ejecta_extent``.
    """
    ext = cfg.ejecta_extent
    # Fresh: parabolic bowl to the rim crest, then ejecta ~ (r/R)^-3 tapered to 0 at the reach.
    rim_f = cfg.rim_ratio * D
    taper = ext**-3.0
    xc = x.clamp(min=1.0)
    ejecta = (1.0 / (xc * xc * xc) - taper) / (1.0 - taper)
    bowl = 1.0 - x * x
    fresh = torch.where(x < 1.0, rim_f - (cfg.depth_ratio_fresh * D) * bowl, rim_f * ejecta)
    # Degraded: a shallow smooth dish (smoothstep walls) whose soft rim is a low swell near 1.15 R.
    t = (x * (1.0 / 1.2)).clamp(max=1.0)
    dish = (1.0 - t * t * (3.0 - 2.0 * t)) * (-cfg.depth_ratio_degraded * D)
    s = (1.0 - ((x - 1.15) * 2.0) ** 2).clamp(min=0.0)
    degraded = dish + (0.25 * rim_f) * s * s
    height = torch.lerp(degraded, fresh, f)
    inside = x < ext
    height = torch.where(inside, height, torch.zeros_like(height))
    # Brightness: fresh walls and ejecta are immature, brighter soil; falls off like the ejecta.
    bright_shape = torch.where(x < 1.0, torch.ones_like(x), ejecta * inside)
    albedo = (cfg.ejecta_albedo * f**3) * bright_shape
    return height, albedo


class ProfileTable:
    """:func:`crater_profile` tabulated on x = r / R for fast stamping.

    Heights scale with D and blend linearly in freshness, so one table of the fresh and the
    degraded shape (D = 1) plus the brightness shape serves every crater; lookups interpolate
    linearly between ``n`` samples over [0, ejecta_extent].
    """

    def __init__(self, cfg: CraterConfig, n: int = 4096) -> None:
        self.cfg, self.n = cfg, n
        self.scale = n / cfg.ejecta_extent
        x = torch.linspace(0.0, cfg.ejecta_extent, n + 1, dtype=torch.float64).to(torch.float32)
        one = torch.tensor(1.0)
        fresh_h, fresh_a = crater_profile(x, one, one, cfg)
        deg_h, _ = crater_profile(x, one, torch.tensor(0.0), cfg)
        bright = fresh_a / cfg.ejecta_albedo if cfg.ejecta_albedo > 0 else torch.zeros_like(fresh_a)
        table = torch.stack([deg_h, fresh_h - deg_h, bright], dim=-1)  # (n + 1, 3)
        self.table = torch.cat([table, torch.zeros(2, 3)])  # zeros beyond the reach
        # Each channel as two flat tables, samples k and k + 1 at index k: flat gathers
        # (torch.take) and contiguous lerps are 2.5x faster than indexing the (n + 3, 3) table
        # twice, with the same values.
        channels = self.table.t().contiguous()  # (3, n + 3)
        self._lo = [channels[c, :-1].contiguous() for c in range(3)]
        self._hi = [channels[c, 1:].contiguous() for c in range(3)]

    def __call__(
        self, xn: torch.Tensor, D: torch.Tensor, f: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Height (metres) and albedo change at normalised radii ``xn``; D, f broadcast."""
        t = (xn * self.scale).clamp(max=self.n + 0.5)
        i = t.to(torch.int64)
        w = t - i
        pairs = zip(self._lo, self._hi, strict=True)
        deg, fresh_minus_deg, bright = (torch.lerp(lo.take(i), hi.take(i), w) for lo, hi in pairs)
        height = D * (deg + f * fresh_minus_deg)
        albedo = (self.cfg.ejecta_albedo * f**3) * bright
        return height, albedo
