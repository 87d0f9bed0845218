"""Seeded multi-octave value noise, a pure function of world coordinates.

The lattice values come from an integer hash of (seed, octave, lattice i, lattice j), so the
noise at a point does not depend on the window or tile it is evaluated in: tiles stitch
seamlessly and any window can be produced on its own.
"""

from __future__ import annotations

import math

import torch

from planet_nn.world.config import NoiseConfig

_MASK32 = 0xFFFFFFFF


def hash_uniform(seed: int, salt: int, i: torch.Tensor, j: torch.Tensor) -> torch.Tensor:
    """Uniform [-1, 1) float32 from integer lattice coordinates (int64 tensors of any shape)."""
    h = (i * 0x27D4EB2D) ^ (j * 0x165667B1) ^ ((seed * 0x9E3779B1 + salt * 0x85EBCA77) & _MASK32)
    h = h & _MASK32
    # murmur3 finaliser on 32 bits (int64 arithmetic, masked).
    h = h ^ (h >> 16)
    h = (h * 0x85EBCA6B) & _MASK32
    h = h ^ (h >> 13)
    h = (h * 0xC2B2AE35) & _MASK32
    h = h ^ (h >> 16)
    return (h.to(torch.float32) / 2147483648.0) - 1.0


def value_noise(x: torch.Tensor, y: torch.Tensor, wavelength_m: float, seed: int, salt: int) -> torch.Tensor:
    """One octave of smooth value noise in [-1, 1] at world points ``x``, ``y`` (same shape)."""
    i0, su = _lattice(x, wavelength_m)
    j0, sv = _lattice(y, wavelength_m)
    a = hash_uniform(seed, salt, i0, j0)
    b = hash_uniform(seed, salt, i0 + 1, j0)
    c = hash_uniform(seed, salt, i0, j0 + 1)
    d = hash_uniform(seed, salt, i0 + 1, j0 + 1)
    return torch.lerp(torch.lerp(a, b, su), torch.lerp(c, d, su), sv)


def fbm(
    x: torch.Tensor, y: torch.Tensor, cfg: NoiseConfig, seed: int, salt: int, min_wavelength_m: float = 0.0
) -> torch.Tensor:
    """Sum of octaves from ``cfg.wavelength_max_m`` down to ``cfg.wavelength_min_m``, metres.

    Octaves shorter than ``min_wavelength_m`` are skipped (they would alias on a coarse grid).
    """
    out = torch.zeros(x.shape, dtype=torch.float32, device=x.device)
    for k, lam, amp in _octaves(cfg, min_wavelength_m):
        out += amp * value_noise(x, y, lam, seed, salt * 64 + k)
    return out


def value_noise_grid(
    xs: torch.Tensor, ys: torch.Tensor, wavelength_m: float, seed: int, salt: int
) -> torch.Tensor:
    """:func:`value_noise` on the grid ``ys`` (H,) x ``xs`` (W,) -> (H, W), separably.

    Hashes only the lattice nodes under the grid, then interpolates along x and along y;
    the same values as the point-wise function up to float rounding.
    """
    i0, su = _lattice(xs, wavelength_m)  # (W,)
    j0, sv = _lattice(ys, wavelength_m)  # (H,)
    ilo, jlo = int(i0.min()), int(j0.min())
    li = torch.arange(ilo, int(i0.max()) + 2, dtype=torch.int64)
    lj = torch.arange(jlo, int(j0.max()) + 2, dtype=torch.int64)
    lattice = hash_uniform(seed, salt, li[None, :], lj[:, None])  # (nJ, nI)
    a = lattice[:, i0 - ilo]  # (nJ, W)
    b = lattice[:, i0 - ilo + 1]
    along_x = torch.lerp(a, b, su[None, :])  # (nJ, W)
    c = along_x[j0 - jlo]  # (H, W)
    d = along_x[j0 - jlo + 1]
    return torch.lerp(c, d, sv[:, None])


def fbm_grid(
    xs: torch.Tensor, ys: torch.Tensor, cfg: NoiseConfig, seed: int, salt: int, min_wavelength_m: float = 0.0
) -> torch.Tensor:
    """:func:`fbm` on the grid ``ys`` (H,) x ``xs`` (W,) -> (H, W) float32."""
    out = torch.zeros(len(ys), len(xs), dtype=torch.float32)
    for k, lam, amp in _octaves(cfg, min_wavelength_m):
        out += amp * value_noise_grid(xs, ys, lam, seed, salt * 64 + k)
    return out


def _lattice(coord_m: torch.Tensor, wavelength_m: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Lattice cell index (int64) and faded position in the cell (float32) of world coordinates."""
    u = coord_m.to(torch.float64) / wavelength_m
    cell = torch.floor(u)
    return cell.to(torch.int64), _fade((u - cell).to(torch.float32))


def _fade(t: torch.Tensor) -> torch.Tensor:
    """Quintic fade: continuous slope and curvature across lattice cells (no creases in shading)."""
    return t * t * t * (t * (t * 6 - 15) + 10)


def _octaves(cfg: NoiseConfig, min_wavelength_m: float) -> list[tuple[int, float, float]]:
    """(octave k, wavelength m, amplitude m) from ``wavelength_max_m`` halving down to
    ``wavelength_min_m``, stopping before ``min_wavelength_m``; none when the amplitude is 0."""
    if cfg.amplitude_m == 0:
        return []
    n = int(math.floor(math.log2(cfg.wavelength_max_m / cfg.wavelength_min_m) + 1e-9)) + 1
    octaves = []
    for k in range(n):
        lam = cfg.wavelength_max_m / 2**k
        if lam < min_wavelength_m:
            break
        octaves.append((k, lam, cfg.amplitude_m * 2.0 ** (-k * cfg.hurst)))
    return octaves
