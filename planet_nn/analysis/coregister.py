"""``planet-nn coregister``: the translation between two rasters of the same place.

Reads two grey rasters of the same size (PNG, PGM, TIFF ...; ``base/pixels`` rules) and
optional masks, finds the offset that moves ``--moving`` onto ``--fixed`` (masked NCC, coarse
to fine, sub-pixel: ``analysis/coreg.py``), prints it with its confidence and writes into
``--out``:

- ``coregister.json``: the offset, the convention, every method's answer, the confidence,
  the tiles, the pyramid path, the inputs and their sha256;
- ``aligned.<ext of moving>``: the moving raster moved onto the fixed grid (bicubic, same
  dtype) and ``aligned_mask.<ext>``: its no-data mask (255 = no-data);
- ``coregister.png``: checkerboards before and after, the coarse NCC surface and the fine
  one around the peak.

Masks: by default a nonzero mask pixel marks **no-data** (``--mask-nonzero nodata``, the
convention of the Kaguya / LOLA pair); ``--mask-nonzero valid`` reads the opposite.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np

from planet_nn.analysis.coreg import Offset, register, shift_raster
from planet_nn.base.pixels import read_grey
from planet_nn.errors import InputError
from planet_nn.fileio import save_image_atomic, sha256_file, write_json_atomic

CONVENTION = (
    "offset (dx, dy) in pixels moves the moving raster dx columns right (east) and dy rows down "
    "(south) onto the fixed one: fixed[i, j] ~ moving[i - dy, j - dx]; rows grow down, columns right"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--moving", required=True, help="raster to move (e.g. the orbital image)")
    p.add_argument("--fixed", required=True, help="reference raster (e.g. a hillshade of the DEM)")
    p.add_argument("--moving-mask", help="no-data mask of --moving (same size)")
    p.add_argument("--fixed-mask", help="no-data mask of --fixed (same size)")
    p.add_argument(
        "--mask-nonzero",
        choices=("nodata", "valid"),
        default="nodata",
        help="what a nonzero mask pixel means (default: nodata)",
    )
    p.add_argument(
        "--max-shift-px",
        type=int,
        default=None,
        help="largest offset searched on each axis, pixels (default: a quarter of the smaller side)",
    )
    p.add_argument("--levels", type=int, default=None, help="pyramid halvings (default: down to ~100 px)")
    p.add_argument("--out", required=True, help="output folder")


def read_raster(path: str, what: str) -> tuple[np.ndarray, np.ndarray]:
    """(H, W) float32 in [0, 1] and the raw grey pixels (for the aligned output, same dtype)."""
    image = read_grey(path, what)
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    return image, raw if raw.ndim == 2 else cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)


def read_valid(path: str | None, shape: tuple[int, int], what: str, nonzero: str) -> np.ndarray:
    """(H, W) bool, True where a pixel counts; all True without a mask."""
    if path is None:
        return np.ones(shape, bool)
    mask = read_grey(path, what) > 0
    if mask.shape != shape:
        raise InputError(
            f"{what} {path} is {mask.shape[1]} x {mask.shape[0]} px but its raster is {shape[1]} x {shape[0]}"
        )
    valid = ~mask if nonzero == "nodata" else mask
    if not valid.any():
        other = "valid" if nonzero == "nodata" else "nodata"
        raise InputError(
            f"{what} {path} marks every pixel as no-data (nonzero = {nonzero}); "
            f"if nonzero means {other} here, pass --mask-nonzero {other}"
        )
    return valid


def _as_dict(o: Offset) -> dict:
    return {"dx_px": o.dx, "dy_px": o.dy}


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    moving, moving_raw = read_raster(args.moving, "--moving")
    fixed, _ = read_raster(args.fixed, "--fixed")
    if moving.shape != fixed.shape:
        raise InputError(
            f"--moving is {moving.shape[1]} x {moving.shape[0]} px but --fixed is {fixed.shape[1]} x "
            f"{fixed.shape[0]}; co-registration needs two rasters on grids of the same size"
        )
    moving_ok = read_valid(args.moving_mask, moving.shape, "--moving-mask", args.mask_nonzero)
    fixed_ok = read_valid(args.fixed_mask, fixed.shape, "--fixed-mask", args.mask_nonzero)
    max_shift = args.max_shift_px if args.max_shift_px is not None else min(fixed.shape) // 4
    if not 1 <= max_shift < min(fixed.shape):
        raise InputError(f"--max-shift-px must be in [1, {min(fixed.shape) - 1}], got {max_shift}")
    if args.levels is not None and not 0 <= args.levels <= 8:
        raise InputError(f"--levels must be in [0, 8], got {args.levels}")
    start = time.perf_counter()
    result = register(fixed, fixed_ok, moving, moving_ok, max_shift, args.levels)
    seconds = time.perf_counter() - start

    out.mkdir(parents=True, exist_ok=True)
    offset = result["offset"]
    aligned_ok = write_aligned(out, args.moving, moving_raw, moving_ok, offset)
    conf = result["confidence"]
    from planet_nn.analysis.coreg_figure import plot_coregistration

    plot_coregistration(out / "coregister.png", fixed, fixed_ok, moving, moving_ok, result)
    report = {
        "format": "planet_nn.coregister/1",
        "convention": CONVENTION,
        "offset": _as_dict(offset),
        "method": "masked NCC, coarse to fine (cv2.pyrDown), quadratic sub-pixel peak, refined twice",
        "methods": {k: _as_dict(v) for k, v in result["methods"].items()},
        "confidence": conf,
        "tiles": result["tiles"],
        "pyramid": result["pyramid"],
        "max_shift_px": max_shift,
        "overlap_valid_px": int((fixed_ok & aligned_ok).sum()),
        "seconds": seconds,
        "inputs": {
            name: {"path": str(Path(p).resolve()), "sha256": sha256_file(p)}
            for name, p in [
                ("moving", args.moving),
                ("fixed", args.fixed),
                ("moving_mask", args.moving_mask),
                ("fixed_mask", args.fixed_mask),
            ]
            if p is not None
        },
        "mask_nonzero": args.mask_nonzero,
        "files": {"aligned": aligned_name(args.moving), "figure": "coregister.png"},
    }
    write_json_atomic(out / "coregister.json", report)
    spread = conf["methods_max_disagreement_px"]
    print(
        f"offset: dx = {offset.dx:+.2f} px, dy = {offset.dy:+.2f} px (moving -> fixed; +dx right/east, "
        f"+dy down/south)"
    )
    print(
        f"confidence: peak NCC {conf['peak_ncc']:.3f}, coarse peak / second peak {conf['peak_ratio']:.2f}, "
        f"methods agree within {spread:.2f} px, tile bootstrap std "
        f"({conf['tile_bootstrap_std_px']['dx']:.2f}, {conf['tile_bootstrap_std_px']['dy']:.2f}) px "
        f"over {conf['tiles_used']} tiles"
    )
    for name, o in result["methods"].items():
        print(f"  {name:18s} dx = {o.dx:+.2f}  dy = {o.dy:+.2f}")
    print(f"wrote {out / 'coregister.json'} ({seconds:.1f} s)")
    return 0


def aligned_name(moving_path: str) -> str:
    suffix = Path(moving_path).suffix.lower() or ".png"
    return f"aligned{suffix if suffix in ('.png', '.pgm', '.tif', '.tiff') else '.png'}"


def write_aligned(out: Path, moving_path: str, raw: np.ndarray, ok: np.ndarray, offset: Offset) -> np.ndarray:
    """The moving raster on the fixed grid, same dtype, and its mask (255 = no-data); returns
    the validity (H, W) bool of the aligned raster."""
    name = aligned_name(moving_path)
    moved, moved_ok = shift_raster(raw.astype(np.float32), ok, offset)
    if np.issubdtype(raw.dtype, np.integer):
        info = np.iinfo(raw.dtype)
        moved = np.clip(np.rint(moved), info.min, info.max)
    moved = np.where(moved_ok, moved, 0).astype(raw.dtype)
    save_image_atomic(out / name, moved)
    save_image_atomic(out / f"aligned_mask{Path(name).suffix}", np.where(moved_ok, 0, 255).astype(np.uint8))
    return moved_ok
