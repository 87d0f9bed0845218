"""``planet-nn world``: make a world on disk (DEM, orbital map of each zone, preview).

Layout of ``--out``::

    config.yaml              the resolved WorldConfig (written first; a rerun must match it)
    dem.npy, dem.json        float32 heights (metres) at dem_res_m + georeference sidecar
    orbital_<zone>.png/.json orbital map of each zone plus zone_map_margin_m, + sidecar
    preview.png, preview.json  the whole world at preview_res_m with the zones outlined
    world.json               what was made, with sha256 of every file (written last)

Work is done in tiles kept under ``tiles/`` until their product is assembled, so a rerun
skips finished tiles and finished products.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
from pathlib import Path

import numpy as np

from planet_nn.base.mapgeo import MapGeo
from planet_nn.config import config_hash, load_config, save_config, to_dict
from planet_nn.errors import ConfigError, DataError, PlanetNNError
from planet_nn.fileio import atomic_open, save_image_atomic, sha256_file, write_json_atomic
from planet_nn.world.config import WorldConfig


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", required=True, help="world YAML, e.g. configs/world/tiny.yaml")
    parser.add_argument("--out", required=True, help="output folder (created; a rerun resumes)")
    parser.add_argument("overrides", nargs="*", help="key=value overrides, e.g. seed=3 sun.elevation_deg=20")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch CPU threads (default 1: terrain is many small tensor ops, and on a shared "
        "2-core machine one thread measured about 3x faster than two)",
    )


def run(args: argparse.Namespace) -> int:
    cfg = load_config(WorldConfig, args.config, args.overrides)
    if args.threads < 1:
        raise ConfigError(f"--threads must be at least 1, got {args.threads}")
    import torch

    torch.set_num_threads(args.threads)
    out = build_world(cfg, Path(args.out), progress=not args.quiet)
    print(f"world written to {out}")
    return 0


def world_geo(cfg: WorldConfig, res_m: float) -> MapGeo:
    """The whole world as a raster of ``res_m`` (north-west corner at (0, size_m))."""
    n = int(math.floor(cfg.size_m / res_m + 1e-6))
    return MapGeo(x_min_m=0.0, y_max_m=cfg.size_m, res_m=res_m, width_px=n, height_px=n)


def zone_map_geo(cfg: WorldConfig, zone) -> MapGeo:
    """Georeference of a zone's orbital map: the zone plus zone_map_margin_m on each side."""
    m, res = cfg.zone_map_margin_m, cfg.orbital.res_m
    n = int(math.ceil((zone.size_m + 2 * m) / res - 1e-6))
    return MapGeo(
        x_min_m=zone.x_min_m - m, y_max_m=zone.y_min_m + zone.size_m + m, res_m=res, width_px=n, height_px=n
    )


def build_world(cfg: WorldConfig, out: Path, progress: bool = True) -> Path:
    """Make (or finish) the world of ``cfg`` in ``out``; returns ``out``."""
    from tqdm import tqdm

    from planet_nn.world.source import make_world

    _claim(cfg, out)
    world = make_world(cfg)
    tiles_dir = out / "tiles"
    jobs = _dem_jobs(cfg, out) + [j for z in world.zones.values() for j in _zone_jobs(cfg, out, z)]
    bar = tqdm(total=len(jobs) + 1, desc="world", disable=not progress)
    for job in jobs:
        job(world)
        bar.update()
    _assemble_dem(cfg, out)
    for zone in world.zones.values():
        _assemble_zone(cfg, out, zone)
    _preview(cfg, out, world)
    bar.update()
    bar.close()
    files = sorted(p.name for p in out.iterdir() if p.is_file() and p.name != "world.json")
    write_json_atomic(
        out / "world.json",
        {"config_hash": config_hash(cfg), "files": {name: sha256_file(out / name) for name in files}},
    )
    shutil.rmtree(tiles_dir, ignore_errors=True)
    return out


def _claim(cfg: WorldConfig, out: Path) -> None:
    """Refuse an ``out`` holding another config's world; else record this config there."""
    existing = out / "config.yaml"
    if existing.exists():
        try:
            old = load_config(WorldConfig, existing)
        except PlanetNNError as exc:  # a foreign or broken config.yaml: do not touch the folder
            raise DataError(
                f"{out} holds a config.yaml that is not a world config ({exc}); use another --out"
            ) from None
        if config_hash(old) != config_hash(cfg):
            raise DataError(
                f"{out} holds a world made with another config (hash {config_hash(old)}, this one "
                f"{config_hash(cfg)}); use an empty --out, or the same config to resume"
            )
        return
    if out.exists() and any(out.iterdir()):
        raise DataError(f"{out} is not empty and holds no world config.yaml; use an empty or new --out")
    save_config(cfg, existing)


def _tile_grid(n_rows: int, n_cols: int, tp: int) -> list[tuple[int, int]]:
    return [(i, j) for i in range(0, n_rows, tp) for j in range(0, n_cols, tp)]


def _dem_jobs(cfg: WorldConfig, out: Path) -> list:
    if (out / "dem.json").exists():
        return []
    geo = world_geo(cfg, cfg.dem_res_m)
    jobs = []
    for i, j in _tile_grid(geo.height_px, geo.width_px, cfg.tile_px):
        path = out / "tiles" / "dem" / f"r{i}_c{j}.npy"

        def job(world, i=i, j=j, path=path):
            if path.exists():
                return
            sub = geo.sub(i, j, min(cfg.tile_px, geo.height_px - i), min(cfg.tile_px, geo.width_px - j))
            h, _ = world.evaluate(sub)
            with atomic_open(path, "wb") as f:
                np.save(f, h.numpy())

        jobs.append(job)
    return jobs


def _assemble_dem(cfg: WorldConfig, out: Path) -> None:
    if (out / "dem.json").exists():
        return
    geo = world_geo(cfg, cfg.dem_res_m)
    # Assembled through a memory map so a DEM bigger than memory never has to fit in it.
    tmp = out / ".dem.npy.tmp"
    dem = np.lib.format.open_memmap(tmp, mode="w+", dtype=np.float32, shape=(geo.height_px, geo.width_px))
    for i, j in _tile_grid(geo.height_px, geo.width_px, cfg.tile_px):
        t = np.load(out / "tiles" / "dem" / f"r{i}_c{j}.npy")
        dem[i : i + t.shape[0], j : j + t.shape[1]] = t
    dem.flush()
    del dem
    os.replace(tmp, out / "dem.npy")
    geo.save(out / "dem.json", extra={"file": "dem.npy", "units": "metres, z up", "seed": cfg.seed})


def _zone_jobs(cfg: WorldConfig, out: Path, zone) -> list:
    if (out / f"orbital_{zone.name}.json").exists():
        return []
    geo = zone_map_geo(cfg, zone)
    tp = cfg.orbital.tile_px
    jobs = []
    for n, (i, j) in enumerate(_tile_grid(geo.height_px, geo.width_px, tp)):
        path = out / "tiles" / f"orbital_{zone.name}" / f"r{i}_c{j}.png"

        def job(world, i=i, j=j, n=n, path=path):
            if path.exists():
                return
            from planet_nn.world.orbital import render_orbital

            sub = geo.sub(i, j, min(tp, geo.height_px - i), min(tp, geo.width_px - j))
            img = render_orbital(
                world,
                sub,
                cfg.sun,
                cfg.orbital,
                _tile_seed(cfg.seed, zone.name, n),
                cfg.photometry,
                progress=False,
                frame=geo,  # shadows on the zone map's lattice: tiles agree at their seams
            )
            save_image_atomic(path, img)

        jobs.append(job)
    return jobs


def _tile_seed(seed: int, name: str, n: int) -> int:
    return (int(seed) * 1_000_003 + sum(map(ord, name)) * 7919 + n) % (2**63)


def _assemble_zone(cfg: WorldConfig, out: Path, zone) -> None:
    import cv2

    from planet_nn.world.orbital import write_orbital

    if (out / f"orbital_{zone.name}.json").exists():
        return
    geo = zone_map_geo(cfg, zone)
    tp = cfg.orbital.tile_px
    img = np.zeros((geo.height_px, geo.width_px), dtype=np.uint8 if cfg.orbital.bits == 8 else np.uint16)
    for i, j in _tile_grid(geo.height_px, geo.width_px, tp):
        t = cv2.imread(str(out / "tiles" / f"orbital_{zone.name}" / f"r{i}_c{j}.png"), cv2.IMREAD_UNCHANGED)
        img[i : i + t.shape[0], j : j + t.shape[1]] = t
    write_orbital(out / f"orbital_{zone.name}.png", img, geo, _sidecar(cfg, zone=zone.name))


def _sidecar(cfg: WorldConfig, **extra) -> dict:
    return {
        "pixel_size_m": cfg.orbital.res_m,
        "sun": to_dict(cfg.sun),
        "seed": cfg.seed,
        "bits": cfg.orbital.bits,
        "config_hash": config_hash(cfg),
        "config": to_dict(cfg),
        **extra,
    }


def _preview(cfg: WorldConfig, out: Path, world) -> None:
    """The whole world, small, with the zones outlined (train green, val yellow, test red)."""
    import dataclasses

    import cv2

    from planet_nn.world.orbital import write_orbital

    if (out / "preview.json").exists():
        return
    geo = world_geo(cfg, cfg.preview_res_m)
    sensor = dataclasses.replace(cfg.orbital, res_m=cfg.preview_res_m, noise_sigma=0.0)
    from planet_nn.world.orbital import render_orbital

    grey = render_orbital(world, geo, cfg.sun, sensor, cfg.seed, cfg.photometry, progress=False)
    if grey.dtype != np.uint8:
        grey = (grey >> 4).astype(np.uint8)
    rgb = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    colours = {"train": (0, 200, 0), "val": (0, 220, 220), "test": (0, 0, 230)}
    for zone in world.zones.values():
        x0, y0, x1, y1 = zone.bounds
        i0, j0 = geo.xy_to_ij(x0, y1)
        i1, j1 = geo.xy_to_ij(x1, y0)
        cv2.rectangle(rgb, (int(j0), int(i0)), (int(j1), int(i1)), colours.get(zone.name, (255, 0, 0)), 2)
        cv2.putText(
            rgb,
            zone.name,
            (int(j0) + 4, int(i0) + 16),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.5,
            colours.get(zone.name, (255, 0, 0)),
            1,
        )
    write_orbital(
        out / "preview.png", rgb, geo, _sidecar(cfg, note="zones outlined: train green, val yellow, test red")
    )
