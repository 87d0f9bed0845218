"""``planet-nn realism``: how lunar is the virtual Moon? Synthetic orbital maps against real
LROC NAC crops, the same statistics at the same pixel size.

``--world`` takes world folders (``planet-nn world``: ``config.yaml``, ``orbital_<zone>.png``)
or dataset folders (``world.yaml``, ``zones/<zone>_orbital.png``); ``--real`` a folder of
real crops (``*.png``, each with a ``.txt`` of crater boxes; ``lroc_nac_crops/train/``).
A folder named ``test`` is refused: the realism report tunes the world's defaults, and
``lroc_nac_crops/test/`` is for evaluation only.

Every map is brought to ``--res-m`` (default 0.5 m/px, the NAC crops' pixel size) with
``cv2.INTER_AREA`` before any statistic (``analysis/image_stats.py``); crater densities come
from catalogues (``analysis/crater_density.py``). Writes ``OUT/realism.json`` (per map and
mean of each set) and ``OUT/realism.png`` (2 x 2: histogram, power spectrum, local contrast,
crater density).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from planet_nn.analysis.crater_density import cumulative_density, read_boxes
from planet_nn.analysis.image_stats import grey_histogram, local_contrast, power_spectrum
from planet_nn.base.pixels import read_grey
from planet_nn.errors import InputError
from planet_nn.fileio import write_json_atomic

# common frequency grid of the mean spectrum (cycles per metre): 100 m down to 2 px
SPECTRUM_WAVELENGTHS_M = (100.0, 1.0)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--world",
        nargs="+",
        required=True,
        metavar="[NAME=]FOLDER",
        help="world or dataset folder(s) of orbital maps, each a set named NAME (default: the folder name)",
    )
    p.add_argument(
        "--real", required=True, help="folder of real crops with crater boxes (lroc_nac_crops/train)"
    )
    p.add_argument("--res-m", type=float, default=0.5, help="pixel size the statistics are computed at")
    p.add_argument("--real-res-m", type=float, default=0.5, help="pixel size of the real crops (m/px)")
    p.add_argument("--out", required=True, help="output folder")


def resample(image: np.ndarray, res_m: float, to_res_m: float) -> np.ndarray:
    """(H, W) float32 at ``res_m`` -> ``to_res_m``; shrinking with INTER_AREA (anti-aliased)."""
    if abs(res_m - to_res_m) < 1e-9:
        return image
    scale = res_m / to_res_m
    size = (max(1, round(image.shape[1] * scale)), max(1, round(image.shape[0] * scale)))
    return cv2.resize(image, size, interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_CUBIC)


def map_stats(image: np.ndarray, res_m: float, craters_m: np.ndarray) -> dict:
    """Every statistic of one map (H, W) float in [0, 1] at ``res_m`` and its crater diameters."""
    area_km2 = image.shape[0] * image.shape[1] * res_m**2 / 1e6
    return {
        "shape_px": list(image.shape),
        "histogram": grey_histogram(image),
        "spectrum": power_spectrum(image, res_m),
        "local_contrast": local_contrast(image, res_m),
        "craters": cumulative_density(craters_m, area_km2),
    }


def synthetic_maps(folder: Path) -> list[tuple[Path, Path]]:
    """(orbital map, world config) pairs of a world folder or a dataset folder."""
    if (folder / "world.json").is_file() and (folder / "config.yaml").is_file():
        return [(p, folder / "config.yaml") for p in sorted(folder.glob("orbital_*.png"))]
    if (folder / "world.yaml").is_file():
        return [(p, folder / "world.yaml") for p in sorted((folder / "zones").glob("*_orbital.png"))]
    raise InputError(
        f"--world {folder} is neither a finished world folder (world.json + config.yaml) nor a dataset "
        "folder (world.yaml + zones/); make one with `planet-nn world`"
    )


def synthetic_stats(folder: Path, res_m: float) -> list[dict]:
    """Statistics of every orbital map of a world or dataset folder, at ``res_m``."""
    from planet_nn.config import load_config
    from planet_nn.world.config import WorldConfig
    from planet_nn.world.orbital import read_orbital
    from planet_nn.world.terrain import World

    out = []
    for path, config in synthetic_maps(folder):
        raw, geo = read_orbital(path)
        image = read_grey(path, "orbital map")
        world = World(load_config(WorldConfig, config))
        x0, y0, x1, y1 = geo.bounds
        c = world.craters_in(geo.bounds, geo.res_m)
        inside = (c.x >= x0) & (c.x < x1) & (c.y >= y0) & (c.y < y1)
        stats = map_stats(resample(image, geo.res_m, res_m), res_m, c.D[inside])
        out.append({"name": f"{folder.name}/{path.name}", "source_res_m": geo.res_m, **stats})
    return out


def real_stats(folder: Path, real_res_m: float, res_m: float) -> list[dict]:
    """Statistics of every ``*.png`` crop of ``folder`` (with its ``.txt`` of crater boxes)."""
    if folder.name == "test" or "test" in folder.resolve().parts[-2:]:
        raise InputError(
            f"--real {folder} is a test folder: lroc_nac_crops/test/ is for evaluation only and the "
            "realism report tunes the world; pass lroc_nac_crops/train/"
        )
    crops = sorted(folder.glob("*.png"))
    if not crops:
        raise InputError(f"--real {folder} holds no *.png crops")
    out = []
    for path in crops:
        boxes = path.with_suffix(".txt")
        d = read_boxes(boxes, real_res_m) if boxes.is_file() else np.zeros(0)
        image = resample(read_grey(path, "real crop"), real_res_m, res_m)
        stats = map_stats(image, res_m, d)
        out.append({"name": path.name, "source_res_m": real_res_m, "labelled": boxes.is_file(), **stats})
    return out


def _common_spectrum(maps: list[dict], res_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean log power of the maps on a common log-spaced frequency grid."""
    lo, hi = 1.0 / SPECTRUM_WAVELENGTHS_M[0], min(1.0 / SPECTRUM_WAVELENGTHS_M[1], 0.5 / res_m)
    f = np.geomspace(lo, hi, 40)
    logs = [
        np.interp(
            np.log(f), np.log(m["spectrum"]["freq_per_m"]), np.log(np.maximum(m["spectrum"]["power"], 1e-30))
        )
        for m in maps
    ]
    return f, np.exp(np.mean(logs, axis=0))


def summarise(maps: list[dict], res_m: float) -> dict:
    """Mean (and spread over maps) of every scalar, the mean histogram and spectrum."""
    hist = np.mean([m["histogram"]["density"] for m in maps], axis=0)
    f, p = _common_spectrum(maps, res_m)
    scalars = {
        "cv": [m["histogram"]["cv"] for m in maps],
        "skewness": [m["histogram"]["skewness"] for m in maps],
        "dark_fraction": [m["histogram"]["dark_fraction"] for m in maps],
        "bright_fraction": [m["histogram"]["bright_fraction"] for m in maps],
        "spectrum_slope": [m["spectrum"]["slope"] for m in maps],
        **{
            f"local_contrast_{k}m": [m["local_contrast"].get(k, np.nan) for m in maps]
            for k in maps[0]["local_contrast"]
        },
    }
    labelled = [m for m in maps if m.get("labelled", True)]
    craters = {
        "d_m": maps[0]["craters"]["d_m"],
        "per_km2": np.mean([m["craters"]["per_km2"] for m in labelled], axis=0).tolist()
        if labelled
        else None,
        "slope_b": [m["craters"]["slope_b"] for m in labelled],
    }
    return {
        "maps": len(maps),
        "mean": {k: float(np.nanmean(v)) for k, v in scalars.items()},
        "std": {k: float(np.nanstd(v)) for k, v in scalars.items()},
        "histogram": {"bins": maps[0]["histogram"]["bins"], "density": hist.tolist()},
        "spectrum": {"freq_per_m": f.tolist(), "power": p.tolist()},
        "craters": {**craters, "slope_b_mean": float(np.nanmean(craters["slope_b"])) if labelled else None},
    }


def run(args: argparse.Namespace) -> int:
    if not (args.res_m > 0 and args.real_res_m > 0):
        raise InputError(f"--res-m and --real-res-m must be positive, got {args.res_m}, {args.real_res_m}")
    real_dir = Path(args.real)
    if not real_dir.is_dir():
        raise InputError(f"--real {real_dir} is not a folder")
    named = [w.split("=", 1) if "=" in w else (Path(w).name, w) for w in args.world]
    if len({name for name, _ in named} | {"real"}) != len(named) + 1:
        raise InputError("--world sets need distinct names other than 'real'; name them NAME=FOLDER")
    real = real_stats(real_dir, args.real_res_m, args.res_m)
    per_map = {"real": real}
    for name, folder in named:
        per_map[name] = synthetic_stats(Path(folder), args.res_m)
        if not per_map[name]:
            raise InputError(f"--world {folder} holds no orbital maps")
    sets = {name: summarise(maps, args.res_m) for name, maps in per_map.items()}
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report = {
        "format": "planet_nn.realism/1",
        "res_m": args.res_m,
        "real_res_m": args.real_res_m,
        "normalisation": "every image divided by its own mean (1 = mean level) after resampling to res_m",
        "craters": "real: labelled boxes of the .txt files (D = mean of box width and height); "
        "synthetic: the world's own crater list, centres inside the map",
        "sets": sets,
        "per_map": per_map,
    }
    write_json_atomic(out / "realism.json", report)
    from planet_nn.analysis.realism_figure import plot_realism

    plot_realism(out / "realism.png", sets, args.res_m)
    print(f"{'statistic':24s} " + " ".join(f"{name:>16s}" for name in sets))
    for key in sets["real"]["mean"]:
        cells = [f"{s['mean'][key]:8.3f} ± {s['std'][key]:5.3f}" for s in sets.values()]
        print(f"{key:24s} {' '.join(cells)}")
    for name, s in sets.items():
        dens = ", ".join(
            f"{d:g} m: {n:.0f}"
            for d, n in zip(s["craters"]["d_m"], s["craters"]["per_km2"] or [], strict=False)
        )
        print(f"craters N(>=D)/km2 {name}: {dens} (slope b {s['craters']['slope_b_mean']:.2f})")
    print(f"wrote {out / 'realism.json'} and {out / 'realism.png'}")
    return 0
