"""Translation between two rasters of the same place: masked NCC, coarse to fine, sub-pixel.

Shift convention (as in ``search/masked_ncc.py``): the offset ``(dx, dy)`` in pixels moves
the *moving* raster ``dx`` columns right (east) and ``dy`` rows down (south) onto the fixed
one: ``fixed[i, j] ~ moving[i - dy, j - dx]``. Rows grow down, columns right.

1. An image pyramid (``cv2.pyrDown``, no-data handled by normalised convolution: the
   blurred valid-weighted image divided by the blurred mask) down to about 100 px.
2. At the coarsest level, every shift within ``max_shift_px`` by FFT; the best and the
   second-best *distinct* peak (``search.ranking.top_places``: greedy NMS).
3. Each finer level: twice the shift, then a hill climb over the 5 x 5 shifts around it.
4. At full resolution a quadratic fit of the 3 x 3 NCC values around the best integer shift.

Cross-checks: OpenCV phase correlation of the no-data-filled rasters (independent of the
NCC search) and ECC (``cv2.findTransformECC``, translation, started from the NCC answer);
the NCC offset measured in tiles (4 x 4), with a bootstrap of their mean.
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from planet_nn.errors import InputError
from planet_nn.search.masked_ncc import masked_ncc_at, masked_ncc_surface, quadratic_peak
from planet_nn.search.ranking import top_places

COARSEST_PX = 96  # the pyramid stops before a level smaller than this
SECOND_PEAK_EXCLUSION_PX = 4  # coarsest-level pixels around the best peak that the second skips
VALID_LEVEL = 0.5  # a coarse pixel is valid when at least half its footprint is
REFINE_STEPS = 2  # sub-pixel refinements after the first quadratic fit


@dataclasses.dataclass
class Offset:
    """A translation in pixels (dx right / east, dy down / south) moving ``moving`` onto ``fixed``."""

    dx: float
    dy: float

    def distance(self, other: Offset) -> float:
        return float(np.hypot(self.dx - other.dx, self.dy - other.dy))


def pyramid(image: np.ndarray, valid: np.ndarray, levels: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """[(image, valid)] from full resolution down ``levels`` halvings; no-data never bleeds in."""
    out = [(image.astype(np.float32), valid.astype(bool))]
    for _ in range(levels):
        img, ok = out[-1]
        weight = cv2.pyrDown(ok.astype(np.float32))
        blurred = cv2.pyrDown(np.where(ok, img, 0).astype(np.float32))
        out.append((blurred / np.maximum(weight, 1e-6), weight >= VALID_LEVEL))
    return out


def auto_levels(shape: tuple[int, int]) -> int:
    """Halvings until the next one would drop below ``COARSEST_PX``."""
    levels, side = 0, min(shape)
    while side // 2 >= COARSEST_PX and levels < 6:
        side //= 2
        levels += 1
    return levels


def _neighbourhood(centre: tuple[int, int], radius: int) -> np.ndarray:
    r = np.arange(-radius, radius + 1)
    dy, dx = np.meshgrid(r + centre[0], r + centre[1], indexing="ij")
    return np.stack([dy.ravel(), dx.ravel()], 1)


def hill_climb(fixed, fixed_ok, moving, moving_ok, start: tuple[int, int], radius: int = 2, steps: int = 8):
    """Best integer shift (dy, dx) near ``start``: the (2 radius + 1)^2 patch, recentred while
    its best lies on the patch's border. Returns (shift, patch values, patch shifts)."""
    centre = start
    for _ in range(steps):
        shifts = _neighbourhood(centre, radius)
        values = masked_ncc_at(fixed, fixed_ok, moving, moving_ok, shifts)
        if not np.isfinite(values).any():
            raise InputError("the rasters share too few valid pixels near the coarse offset")
        best = tuple(int(v) for v in shifts[np.nanargmax(values)])
        if max(abs(best[0] - centre[0]), abs(best[1] - centre[1])) < radius:
            return best, values.reshape(2 * radius + 1, -1), shifts
        centre = best
    return best, values.reshape(2 * radius + 1, -1), shifts


def coarse_search(fixed, fixed_ok, moving, moving_ok, max_shift: int) -> dict:
    """Full NCC surface at one level; the best peak and the second-best distinct one."""
    surface = masked_ncc_surface(fixed, fixed_ok, moving, moving_ok, max_shift)
    if not np.isfinite(surface).any():
        raise InputError("the two rasters never share enough valid pixels within the search range")
    r = np.arange(-max_shift, max_shift + 1)
    dy, dx = np.meshgrid(r, r, indexing="ij")
    xy = np.stack([dx.ravel(), dy.ravel()], 1).astype(np.float64)
    scores = np.nan_to_num(surface.ravel(), nan=-2.0)
    first, *rest = top_places(scores, xy, 2, nms_m=SECOND_PEAK_EXCLUSION_PX)
    second = float(scores[rest[0]]) if rest and scores[rest[0]] > -2 else float("nan")
    best = (int(dy.ravel()[first]), int(dx.ravel()[first]))
    return {"surface": surface, "best": best, "peak": float(scores[first]), "second": second}


def subpixel_ncc(fixed, fixed_ok, moving, moving_ok, start: tuple[int, int], view_radius: int = 4) -> dict:
    """Full-resolution hill climb from ``start``, then the quadratic peak; plus the NCC values
    within ``view_radius`` of the best integer shift (for the figure)."""
    best, _, _ = hill_climb(fixed, fixed_ok, moving, moving_ok, start, radius=1)
    shifts = _neighbourhood(best, view_radius)
    values = masked_ncc_at(fixed, fixed_ok, moving, moving_ok, shifts).reshape(2 * view_radius + 1, -1)
    c = view_radius
    sy, sx, peak = quadratic_peak(values[c - 1 : c + 2, c - 1 : c + 2])
    offset = Offset(best[1] + sx, best[0] + sy)
    # A quadratic through a peak between two integers is biased towards the nearer one; moved
    # by the estimate, the residual peak sits near 0, where the fit is unbiased.
    for _ in range(REFINE_STEPS):
        moved, moved_ok = shift_raster(moving, moving_ok, offset)
        patch = masked_ncc_at(fixed, fixed_ok, moved, moved_ok, _neighbourhood((0, 0), 1)).reshape(3, 3)
        ry, rx, peak = quadratic_peak(patch)
        offset = Offset(offset.dx + rx, offset.dy + ry)
    return {"best": best, "offset": offset, "peak": peak, "surface": values}


def shift_raster(image: np.ndarray, ok: np.ndarray, offset: Offset) -> tuple[np.ndarray, np.ndarray]:
    """``image`` moved by ``offset`` (bicubic) and its validity: valid where every input pixel
    the interpolation touches was valid and inside."""
    warp = np.float32([[1, 0, offset.dx], [0, 1, offset.dy]])
    size = image.shape[::-1]
    moved = cv2.warpAffine(image.astype(np.float32), warp, size, flags=cv2.INTER_CUBIC)
    # bicubic reads a 4 x 4 footprint: the validity is eroded by one pixel beyond the bilinear one
    weight = cv2.warpAffine(ok.astype(np.float32), warp, size, flags=cv2.INTER_LINEAR)
    moved_ok = cv2.erode((weight > 0.999).astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    return moved, moved_ok


def _fill(image: np.ndarray, ok: np.ndarray) -> np.ndarray:
    return np.where(ok, image, image[ok].mean()).astype(np.float32)


def phase_offset(fixed, fixed_ok, moving, moving_ok) -> tuple[Offset, float]:
    """OpenCV phase correlation of the rasters with no-data set to their valid mean (Hann
    window); independent of the NCC search. Returns the offset and OpenCV's response."""
    window = cv2.createHanningWindow(fixed.shape[::-1], cv2.CV_32F)
    # phaseCorrelate(a, b) = (sx, sy): b is a moved sx right and sy down
    (sx, sy), response = cv2.phaseCorrelate(_fill(moving, moving_ok), _fill(fixed, fixed_ok), window)
    return Offset(float(sx), float(sy)), float(response)


def ecc_offset(fixed, fixed_ok, moving, moving_ok, start: Offset) -> tuple[Offset | None, float]:
    """ECC translation refined from ``start``. ECC's mask lives in the moving frame, so it is
    the moving validity and the fixed validity carried back by the (integer) start offset.
    Returns (None, nan) when ECC does not converge."""
    dx0, dy0 = round(start.dx), round(start.dy)
    back = np.float32([[1, 0, -dx0], [0, 1, -dy0]])
    fixed_back = cv2.warpAffine(fixed_ok.astype(np.uint8), back, fixed.shape[::-1], flags=cv2.INTER_NEAREST)
    mask = (moving_ok & (fixed_back > 0)).astype(np.uint8)
    # ECC: moving(x + t) ~ fixed(x), so t = -offset
    warp = np.float32([[1, 0, -start.dx], [0, 1, -start.dy]])
    criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-6)
    try:
        rho, warp = cv2.findTransformECC(
            _fill(fixed, fixed_ok), _fill(moving, moving_ok), warp, cv2.MOTION_TRANSLATION, criteria, mask, 5
        )
    except cv2.error:
        return None, float("nan")
    return Offset(-float(warp[0, 2]), -float(warp[1, 2])), float(rho)


def _crop(image, ok, r0, r1, c0, c1):
    """image[r0:r1, c0:c1] with rows/columns outside the raster marked invalid."""
    h, w = image.shape
    out = np.zeros((r1 - r0, c1 - c0), np.float32)
    valid = np.zeros(out.shape, bool)
    a0, a1, b0, b1 = max(r0, 0), min(r1, h), max(c0, 0), min(c1, w)
    if a0 < a1 and b0 < b1:
        out[a0 - r0 : a1 - r0, b0 - c0 : b1 - c0] = image[a0:a1, b0:b1]
        valid[a0 - r0 : a1 - r0, b0 - c0 : b1 - c0] = ok[a0:a1, b0:b1]
    return out, valid


def tile_offsets(fixed, fixed_ok, moving, moving_ok, start: tuple[int, int], tiles: int = 4) -> list[dict]:
    """The NCC offset measured in each of ``tiles`` x ``tiles`` tiles of the fixed raster, the
    moving one cut at the tile moved back by ``start`` (dy, dx); tiles under 30% valid, or
    whose best lies on the 5 x 5 border, are left out."""
    h, w = fixed.shape
    dy0, dx0 = start
    out = []
    for ti in range(tiles):
        for tj in range(tiles):
            r0, r1, c0, c1 = ti * h // tiles, (ti + 1) * h // tiles, tj * w // tiles, (tj + 1) * w // tiles
            f, fo = fixed[r0:r1, c0:c1], fixed_ok[r0:r1, c0:c1]
            m, mo = _crop(moving, moving_ok, r0 - dy0, r1 - dy0, c0 - dx0, c1 - dx0)
            if fo.mean() < 0.3 or mo.mean() < 0.3:
                continue
            values = masked_ncc_at(f, fo, m, mo, _neighbourhood((0, 0), 2)).reshape(5, 5)
            if not np.isfinite(values).all():
                continue
            i, j = np.unravel_index(np.argmax(values), values.shape)
            if not (1 <= i <= 3 and 1 <= j <= 3):
                continue
            sy, sx, peak = quadratic_peak(values[i - 1 : i + 2, j - 1 : j + 2])
            out.append(
                {"row": ti, "col": tj, "dx": dx0 + j - 2 + sx, "dy": dy0 + i - 2 + sy, "ncc": round(peak, 4)}
            )
    return out


def bootstrap_std(tiles: list[dict], draws: int = 2000, seed: int = 0) -> tuple[float, float]:
    """Standard deviation of the mean tile (dx, dy) over ``draws`` resamples of the tiles."""
    if len(tiles) < 2:
        return float("nan"), float("nan")
    d = np.array([[t["dx"], t["dy"]] for t in tiles])
    pick = np.random.default_rng(seed).integers(0, len(d), (draws, len(d)))
    means = d[pick].mean(axis=1)
    return float(means[:, 0].std()), float(means[:, 1].std())


def register(fixed, fixed_ok, moving, moving_ok, max_shift_px: int, levels: int | None = None) -> dict:
    """Everything the command reports: the NCC offset (coarse to fine, sub-pixel), its
    confidence and the two cross-checks. Images (H, W) float, validity (H, W) bool."""
    if levels is None:
        levels = auto_levels(fixed.shape)
    fixed_pyr, moving_pyr = pyramid(fixed, fixed_ok, levels), pyramid(moving, moving_ok, levels)
    scale = 2**levels
    coarse = coarse_search(*fixed_pyr[-1], *moving_pyr[-1], max(2, -(-max_shift_px // scale)))
    path = [{"level": levels, "scale": scale, "dy": coarse["best"][0], "dx": coarse["best"][1]}]
    best = coarse["best"]
    for level in range(levels - 1, 0, -1):
        best, _, _ = hill_climb(*fixed_pyr[level], *moving_pyr[level], (2 * best[0], 2 * best[1]))
        path.append({"level": level, "scale": 2**level, "dy": best[0], "dx": best[1]})
    fine = subpixel_ncc(fixed, fixed_ok, moving, moving_ok, (2 * best[0], 2 * best[1]) if levels else best)
    path.append({"level": 0, "scale": 1, "dy": fine["best"][0], "dx": fine["best"][1]})
    ncc = fine["offset"]
    if max(abs(ncc.dx), abs(ncc.dy)) >= max_shift_px:
        raise InputError(
            f"the best offset ({ncc.dx:.1f}, {ncc.dy:.1f}) px lies at the edge of the search range "
            f"(--max-shift-px {max_shift_px}); raise --max-shift-px"
        )
    phase, response = phase_offset(fixed, fixed_ok, moving, moving_ok)
    ecc, rho = ecc_offset(fixed, fixed_ok, moving, moving_ok, ncc)
    tiles = tile_offsets(fixed, fixed_ok, moving, moving_ok, fine["best"])
    sx, sy = bootstrap_std(tiles)
    methods = {"ncc": ncc, "phase_correlation": phase, **({"ecc": ecc} if ecc is not None else {})}
    spread = max(a.distance(b) for a in methods.values() for b in methods.values())
    ratio = coarse["peak"] / coarse["second"] if coarse["second"] > 0 else float("inf")
    return {
        "offset": ncc,
        "methods": methods,
        "confidence": {
            "peak_ncc": fine["peak"],
            "coarse_peak_ncc": coarse["peak"],
            "coarse_second_peak_ncc": coarse["second"],
            "peak_ratio": ratio,
            "second_peak_exclusion_px": SECOND_PEAK_EXCLUSION_PX * scale,
            "phase_correlation_response": response,
            "ecc_correlation": rho,
            "methods_max_disagreement_px": spread,
            "tiles_used": len(tiles),
            "tile_bootstrap_std_px": {"dx": sx, "dy": sy},
        },
        "tiles": tiles,
        "pyramid": path,
        "levels": levels,
        "coarse_surface": coarse["surface"],
        "fine_surface": fine["surface"],
        "fine_centre": fine["best"],
    }
