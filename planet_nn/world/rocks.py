"""Boulders after Golombek and Rapp (1997): cumulative fractional area F(D) = k exp(-q D).

q(k) = 1.79 + 0.152 / k. The number of rocks per m^2 per metre of diameter follows from
-dF/dD = (pi D^2 / 4) n(D), i.e. n(D) = 4 k q exp(-q D) / (pi D^2). Plains rocks are drawn
per 8 m cell with their own random stream; fresh craters add a rocky ejecta apron with a
higher k. Rocks are small domes in the height field and slightly brighter.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import torch

from planet_nn.world.config import RockConfig
from planet_nn.world.craters import CraterArrays

_ROCK_STREAM = 2
_EJECTA_STREAM = 3
CELL_M = 8.0  # side of the cells plains rocks are drawn in, metres


@dataclasses.dataclass
class RockArrays:
    """A list of rocks; all arrays (N,) float64."""

    x: np.ndarray  # centre east, metres
    y: np.ndarray  # centre north, metres
    D: np.ndarray  # diameter, metres

    def __len__(self) -> int:
        return len(self.D)

    @staticmethod
    def concat(parts: list[RockArrays]) -> RockArrays:
        if not parts:
            e = np.zeros(0)
            return RockArrays(e, e.copy(), e.copy())
        return RockArrays(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("x", "y", "D")))


def golombek_q(k: float) -> float:
    """Golombek-Rapp exponent q(k) = 1.79 + 0.152 / k, per metre."""
    return 1.79 + 0.152 / k


def fractional_area(D: np.ndarray | float, k: float) -> np.ndarray:
    """Cumulative fractional area F(D) = k exp(-q(k) D) covered by rocks of diameter >= D."""
    return k * np.exp(-golombek_q(k) * np.asarray(D))


class _SizeTable:
    """Inverse CDF of rock diameters on [d_min, d_max] for one k (numerical, deterministic)."""

    def __init__(self, k: float, d_min: float, d_max: float, n: int = 4096) -> None:
        q = golombek_q(k)
        self.D = np.geomspace(d_min, d_max, n)
        dens = 4 * k * q * np.exp(-q * self.D) / (math.pi * self.D**2)  # rocks per m^2 per m
        steps = 0.5 * (dens[1:] + dens[:-1]) * np.diff(self.D)
        self.cum = np.concatenate([[0.0], np.cumsum(steps)])
        self.per_m2 = float(self.cum[-1])  # rocks per m^2 with D in [d_min, d_max]

    def sample(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return np.interp(rng.random(n) * self.per_m2, self.cum, self.D)


_TABLES: dict[tuple[float, float, float], _SizeTable] = {}


def size_table(k: float, d_min: float, d_max: float) -> _SizeTable:
    key = (k, d_min, d_max)
    if key not in _TABLES:
        _TABLES[key] = _SizeTable(k, d_min, d_max)
    return _TABLES[key]


def generate_rocks(
    area_m2: float, cfg: RockConfig, rng: np.random.Generator, k: float | None = None
) -> RockArrays:
    """Rocks over a square of ``area_m2`` with corner at (0, 0), D in [d_min_m, d_max_m]."""
    table = size_table(cfg.k if k is None else k, cfg.d_min_m, cfg.d_max_m)
    n = int(rng.poisson(table.per_m2 * area_m2))
    side = math.sqrt(area_m2)
    return RockArrays(rng.random(n) * side, rng.random(n) * side, table.sample(n, rng))


def fit_k(D: np.ndarray, area_m2: float, d_min: float, d_max: float) -> float:
    """Fit Golombek-Rapp k to a rock list: least squares on log F over a grid of diameters.

    The model is F(D) = k (exp(-q D) - exp(-q d_max)), the area of rocks in [D, d_max];
    ``D``: the rock diameters (metres) found over ``area_m2``.
    """
    D = np.sort(np.asarray(D))[::-1]
    cum_area = np.cumsum(math.pi * D**2 / 4) / area_m2  # F at each D (descending)
    # Fit where the sample holds rocks: up to the diameter with 30 rocks above it.
    d_top = D[min(30, len(D) - 1)]
    grid = np.linspace(d_min, max(d_top, d_min * 1.01), 12)
    F_obs = np.interp(grid, D[::-1], cum_area[::-1])
    ks = np.geomspace(1e-3, 0.9, 4000)
    q = golombek_q(ks)[:, None]
    F_model = ks[:, None] * (np.exp(-q * grid[None]) - np.exp(-q * d_max))
    err = ((np.log(F_model) - np.log(F_obs[None])) ** 2).sum(axis=1)
    return float(ks[np.argmin(err)])


def rocks_near(
    bounds: tuple[float, float, float, float],
    cfg: RockConfig,
    seed: int,
    d_lo_m: float,
    fresh_craters: CraterArrays,
) -> RockArrays:
    """Rocks with D >= ``d_lo_m`` touching ``bounds`` (x_min, y_min, x_max, y_max), metres.

    ``fresh_craters``: craters whose ejecta may be rocky (filtered here by freshness and size).
    """
    x0, y0, x1, y1 = bounds
    pad = cfg.d_max_m / 2
    table = size_table(cfg.k, cfg.d_min_m, cfg.d_max_m)
    parts = []
    if d_lo_m <= cfg.d_max_m:
        ci0, ci1 = math.floor((x0 - pad) / CELL_M), math.floor((x1 + pad) / CELL_M)
        cj0, cj1 = math.floor((y0 - pad) / CELL_M), math.floor((y1 + pad) / CELL_M)
        mean = table.per_m2 * CELL_M * CELL_M
        for ci in range(ci0, ci1 + 1):
            for cj in range(cj0, cj1 + 1):
                rng = np.random.default_rng(
                    [seed & 0xFFFFFFFF, _ROCK_STREAM, ci & 0xFFFFFFFF, cj & 0xFFFFFFFF]
                )
                n = int(rng.poisson(mean))
                x = (ci + rng.random(n)) * CELL_M
                y = (cj + rng.random(n)) * CELL_M
                D = table.sample(n, rng)
                parts.append(_keep(RockArrays(x, y, D), bounds, d_lo_m))
        if cfg.ejecta_k > 0:
            parts += _ejecta_rocks(bounds, cfg, seed, d_lo_m, fresh_craters)
    return RockArrays.concat(parts)


def _ejecta_rocks(
    bounds, cfg: RockConfig, seed: int, d_lo_m: float, craters: CraterArrays
) -> list[RockArrays]:
    """Rocky aprons of fresh craters: density ~ (r/R)^-3 from the rim out to 2.5 R."""
    x0, y0, x1, y1 = bounds
    table = size_table(cfg.ejecta_k, cfg.d_min_m, cfg.d_max_m)
    sel = (craters.freshness >= 0.8) & (craters.D >= cfg.ejecta_crater_min_m)
    out = []
    for cx, cy, D in zip(craters.x[sel], craters.y[sel], craters.D[sel], strict=True):
        R = D / 2
        if cx + 2.5 * R < x0 or cx - 2.5 * R > x1 or cy + 2.5 * R < y0 or cy - 2.5 * R > y1:
            continue
        key = [
            seed & 0xFFFFFFFF,
            _EJECTA_STREAM,
            int(round(cx * 1000)) & 0xFFFFFFFF,
            int(round(cy * 1000)) & 0xFFFFFFFF,
        ]
        rng = np.random.default_rng(key)
        n = int(rng.poisson(table.per_m2 * 2.0 * math.pi * R * R))
        u = rng.random(n)
        r = 1.0 / (1.0 / R - u * (1.0 / R - 1.0 / (2.5 * R)))  # area density ~ r^-3
        th = rng.random(n) * 2 * math.pi
        Ds = table.sample(n, rng)
        out.append(_keep(RockArrays(cx + r * np.cos(th), cy + r * np.sin(th), Ds), bounds, d_lo_m))
    return out


def _keep(r: RockArrays, bounds, d_lo_m: float) -> RockArrays:
    x0, y0, x1, y1 = bounds
    h = r.D / 2
    m = (r.D >= d_lo_m) & (r.x + h >= x0) & (r.x - h <= x1) & (r.y + h >= y0) & (r.y - h <= y1)
    return RockArrays(r.x[m], r.y[m], r.D[m])


def rock_profile(x: torch.Tensor, D: torch.Tensor, cfg: RockConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """Height (metres) and relative albedo change of a rock at normalised radius ``x = r / R``."""
    inside = x < 1.0
    dome = cfg.height_ratio * D * torch.sqrt((1.0 - x * x).clamp(min=0.0))
    return torch.where(inside, dome, torch.zeros_like(dome)), cfg.albedo * inside.to(dome.dtype)
