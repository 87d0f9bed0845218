"""Masked normalised cross-correlation (NCC) of two rasters over translations; numpy + OpenCV.

The score at a shift is Pearson's correlation over the pixels that are valid in *both*
rasters once the moving one is shifted, so no-data (shadow, outside the footprint) never
enters it (Padfield 2012, "Masked object registration in the Fourier domain").

Shift convention, for every function here: a shift ``(dy, dx)`` in pixels compares
``fixed[i, j]`` with ``moving[i - dy, j - dx]``, i.e. the moving raster moved ``dx`` columns
right (east) and ``dy`` rows down (south). Rows grow down, columns right.

- :func:`masked_ncc_surface`: every shift with ``|dy|, |dx| <= max_shift`` at once, by FFT;
- :func:`masked_ncc_at`: a short list of shifts, directly (for the fine levels of a pyramid);
- :func:`quadratic_peak`: the sub-pixel peak of a 3 x 3 neighbourhood.
"""

from __future__ import annotations

import cv2
import numpy as np

# Below this many shared valid pixels (and this fraction of the smaller valid area) a shift
# is not scored: a correlation over a few pixels is noise that can beat the true peak.
MIN_OVERLAP_PX = 64


def _xcorr(a: np.ndarray, b: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Full linear cross-correlation ``C[d] = sum_i a[i] b[i - d]`` on a padded ``shape`` grid;
    negative shifts wrap to the end of each axis."""
    fa = np.fft.rfft2(a, shape)
    fb = np.fft.rfft2(b, shape)
    return np.fft.irfft2(fa * np.conj(fb), shape)


def _pearson(n, sf, sm, sff, smm, sfm, min_px):
    """Correlation from the sums over the overlap; NaN where the overlap is too small or flat."""
    with np.errstate(invalid="ignore", divide="ignore"):
        n = np.maximum(n, 1e-9)
        cov = sfm - sf * sm / n
        vf = sff - sf * sf / n
        vm = smm - sm * sm / n
        r = cov / np.sqrt(np.clip(vf, 0, None) * np.clip(vm, 0, None))
    tiny = (vf <= 1e-9 * np.maximum(sff, 1e-30)) | (vm <= 1e-9 * np.maximum(smm, 1e-30))
    return np.where((n >= min_px) & ~tiny & np.isfinite(r), np.clip(r, -1.0, 1.0), np.nan)


def _min_overlap(fixed_valid: np.ndarray, moving_valid: np.ndarray, min_fraction: float) -> float:
    smaller = min(int(fixed_valid.sum()), int(moving_valid.sum()))
    return max(MIN_OVERLAP_PX, min_fraction * smaller)


def masked_ncc_surface(
    fixed: np.ndarray,
    fixed_valid: np.ndarray,
    moving: np.ndarray,
    moving_valid: np.ndarray,
    max_shift: int,
    min_fraction: float = 0.25,
) -> np.ndarray:
    """(2 max_shift + 1, 2 max_shift + 1) float64 NCC; entry ``[dy + max_shift, dx + max_shift]``.

    ``fixed``, ``moving``: (H, W) float; ``*_valid``: (H, W) bool, True where a pixel counts.
    Shifts whose overlap holds fewer than ``min_fraction`` of the smaller valid area are NaN.
    """
    h, w = fixed.shape
    shape = (cv2.getOptimalDFTSize(h + max_shift + 1), cv2.getOptimalDFTSize(w + max_shift + 1))
    mf, mm = fixed_valid.astype(np.float64), moving_valid.astype(np.float64)
    f, m = np.where(fixed_valid, fixed, 0.0), np.where(moving_valid, moving, 0.0)
    sums = [_xcorr(a, b, shape) for a, b in ((mf, mm), (f, mm), (mf, m), (f * f, mm), (mf, m * m), (f, m))]
    idx = np.arange(-max_shift, max_shift + 1)
    n, sf, sm, sff, smm, sfm = (s[np.ix_(idx % shape[0], idx % shape[1])] for s in sums)
    n = np.round(n)  # FFT round-off on a pixel count
    return _pearson(n, sf, sm, sff, smm, sfm, _min_overlap(fixed_valid, moving_valid, min_fraction))


def _overlap(shape: tuple[int, int], dy: int, dx: int) -> tuple[slice, slice, slice, slice]:
    """Slices (fixed rows, fixed cols, moving rows, moving cols) of the overlap at a shift."""
    h, w = shape
    fr = slice(max(0, dy), min(h, h + dy))
    fc = slice(max(0, dx), min(w, w + dx))
    mr = slice(max(0, -dy), min(h, h - dy))
    mc = slice(max(0, -dx), min(w, w - dx))
    return fr, fc, mr, mc


def masked_ncc_at(
    fixed: np.ndarray,
    fixed_valid: np.ndarray,
    moving: np.ndarray,
    moving_valid: np.ndarray,
    shifts: np.ndarray,
    min_fraction: float = 0.25,
) -> np.ndarray:
    """(K,) float64 NCC at integer ``shifts`` (K, 2) as (dy, dx); same definition as the surface."""
    min_px = _min_overlap(fixed_valid, moving_valid, min_fraction)
    out = np.full(len(shifts), np.nan)
    for k, (dy, dx) in enumerate(np.asarray(shifts, dtype=np.int64)):
        fr, fc, mr, mc = _overlap(fixed.shape, int(dy), int(dx))
        both = fixed_valid[fr, fc] & moving_valid[mr, mc]
        a, b = fixed[fr, fc][both].astype(np.float64), moving[mr, mc][both].astype(np.float64)
        sums = (both.sum(), a.sum(), b.sum(), a @ a, b @ b, a @ b)
        out[k] = _pearson(*(np.float64(s) for s in sums), min_px)
    return out


def quadratic_peak(values: np.ndarray) -> tuple[float, float, float]:
    """Sub-pixel peak (dy, dx, value) of a 3 x 3 score patch centred on its integer maximum.

    A least-squares quadratic ``z = a + b x + c y + d x^2 + e xy + f y^2`` over the nine
    points; its stationary point, kept within half a pixel of the centre (a saddle or a
    ridge falls back to a 1-D parabola per axis).
    """
    z = np.asarray(values, dtype=np.float64)
    if z.shape != (3, 3) or not np.isfinite(z).all():
        return 0.0, 0.0, float(z[1, 1]) if z.shape == (3, 3) else float("nan")
    y, x = np.mgrid[-1:2, -1:2]
    design = np.stack([np.ones(9), x.ravel(), y.ravel(), x.ravel() ** 2, (x * y).ravel(), y.ravel() ** 2], 1)
    a, b, c, d, e, f = np.linalg.lstsq(design, z.ravel(), rcond=None)[0]
    hessian = np.array([[2 * d, e], [e, 2 * f]])
    if np.all(np.linalg.eigvalsh(hessian) < 0):
        sx, sy = np.linalg.solve(hessian, [-b, -c])
    else:  # separable parabolas through the centre row and column
        sx = _parabola(z[1, 0], z[1, 1], z[1, 2])
        sy = _parabola(z[0, 1], z[1, 1], z[2, 1])
    sx, sy = float(np.clip(sx, -0.5, 0.5)), float(np.clip(sy, -0.5, 0.5))
    value = a + b * sx + c * sy + d * sx * sx + e * sx * sy + f * sy * sy
    return sy, sx, float(value)


def _parabola(left: float, centre: float, right: float) -> float:
    denom = left - 2 * centre + right
    return 0.0 if denom >= 0 else 0.5 * (left - right) / denom
