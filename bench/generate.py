"""Benchmark ``planet-nn generate`` on luna_tiny: locations/s with 1 and 2 workers, bytes/location.

Prints one JSON object. A short run (``--locations`` in the val zone) is enough: every
location costs the same; the zone files (orbital map + twin world) are made once per
dataset and timed separately.

    python bench/generate.py [--locations 24] [--config configs/data/luna_tiny.yaml]

Zone-size sweep: the val zone resized to each side (the world grown to hold it), rendered by
one worker in its own process, whole-zone and/or block-wise rover terrain; per size and mode
the render phase's locations/s and peak RSS (the zone files are made first, then rendered
from in a fresh process, as a spawned ``--workers`` process renders them), one JSON object
per line and a summary:

    python bench/generate.py --zone-sizes 120,250 --locations 8 [--modes blocks,whole]
    python bench/generate.py --zone-sizes 500,1050 --locations 200 --modes blocks  # thesis scale
    python bench/generate.py --config configs/data/luna_cpu.yaml --zone-sizes 120,500,1050 \
        --locations 100 --modes blocks --block-side 100 --far-side 400 --per-block 50  # luna_cpu
    ... --zone-sizes 120,500,1050,2050 --twin-overlap 100  # twin views from a window per block

Repair cost: the val zone in 4 shards rendered fresh, one shard truncated, the rerun timed
(it re-renders that shard alone), per mode; the repaired shard must be byte-identical:

    python bench/generate.py --repair --locations 24 [--modes blocks,whole] [--zone-sizes 250]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import shutil
import sys
import tempfile
from pathlib import Path

import torch

from planet_nn.config import load_config
from planet_nn.data.config import DataConfig, resolve_path
from planet_nn.data.generate import generate
from planet_nn.world.config import WorldConfig

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(REPO / "configs/data/luna_tiny.yaml"))
    ap.add_argument("--locations", type=int, default=24, help="locations per run (val zone)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--sheets", default=None, help="instead: write the contact sheets into this folder")
    ap.add_argument("--sheet-data", default=None, help="dataset folder for the twin contact sheet")
    ap.add_argument("--zone-sizes", default=None, help="instead: sweep val zone sides, metres, e.g. 120,250")
    ap.add_argument("--modes", default="blocks,whole", help="sweep: rover terrain modes (blocks, whole)")
    ap.add_argument("--block-side", type=float, default=50.0, help="sweep: rover_blocks.side_m")
    ap.add_argument(
        "--far-side", type=float, default=None, help="sweep: rover_blocks.far_side_m (default none)"
    )
    ap.add_argument(
        "--twin-overlap", type=float, default=None, help="sweep: rover_blocks.twin_overlap_m (default none)"
    )
    ap.add_argument("--per-block", type=int, default=20, help="sweep: locations per block to project to")
    ap.add_argument("--repair", action="store_true", help="instead: time fresh vs one-shard repair")
    ap.add_argument("--one-size", type=float, default=None, help=argparse.SUPPRESS)  # a sweep's child
    ap.add_argument("--mode", default="blocks", help=argparse.SUPPRESS)
    ap.add_argument("--render-root", default=None, help=argparse.SUPPRESS)  # its render phase
    args = ap.parse_args()
    if args.sheets:
        return sheets(Path(args.sheets), args.sheet_data)
    if args.render_root is not None:
        return render_phase(args)
    if args.one_size is not None:
        return one_size(args)
    if args.repair:
        return repair(args)
    if args.zone_sizes:
        return sweep(args)
    n = args.locations
    overrides = [f"zones={{val: {n}}}", f"shard_size={max(1, n // 6)}"]
    cfg = load_config(DataConfig, args.config, overrides)
    result: dict = {
        "config": Path(args.config).name,
        "locations": n,
        "shard_size": cfg.shard_size,
        "torch_threads": torch.get_num_threads(),
        "machine": platform.processor() or platform.machine(),
        "python": sys.version.split()[0],
    }
    with tempfile.TemporaryDirectory() as tmp:
        first = None
        for w in args.workers:
            out = Path(tmp) / f"w{w}"
            if first is not None:  # zone files are per dataset, not per run: reuse them
                shutil.copytree(first / "zones", out / "zones")
                shutil.copy(first / "dataset.json", out / "dataset.json")
            s = generate(cfg, out, workers=w, progress=False)
            result[f"locations_per_s_{w}_worker{'s' if w > 1 else ''}"] = round(n / s["render_seconds"], 3)
            result[f"render_seconds_{w}"] = round(s["render_seconds"], 2)
            result.setdefault("zone_files_seconds", round(s["zone_seconds"], 2))
            first = first or out
        shard_bytes = sum(p.stat().st_size for p in out.glob("val/shard_*.npz"))
        zone_bytes = sum(p.stat().st_size for p in (out / "zones").iterdir())
        result["bytes_per_location"] = int(shard_bytes / n)
        result["zone_files_bytes_val"] = int(zone_bytes)
    print(json.dumps(result))
    return 0


def block_override(args: argparse.Namespace) -> str:
    """The ``rover_blocks`` override of ``--block-side`` and ``--far-side``."""
    far = "null" if args.far_side is None else args.far_side
    twin = "null" if args.twin_overlap is None else args.twin_overlap
    return f"rover_blocks={{side_m: {args.block_side}, far_side_m: {far}, twin_overlap_m: {twin}}}"


def sized_config(args: argparse.Namespace, side_m: float) -> DataConfig:
    """The bench config with its val zone ``side_m`` wide, in a world just large enough."""
    base = load_config(DataConfig, args.config)
    world = load_config(WorldConfig, resolve_path(base.world, "world config"), base.world_overrides)
    z = world.zones
    x_end = z.margin_m + z.train_m + z.gap_m + side_m + z.margin_m
    y_end = z.margin_m + side_m + z.gap_m + z.test_m + z.margin_m
    size = max(world.size_m, x_end, y_end)
    n = args.locations
    overrides = [
        f"zones={{val: {n}}}",
        f"shard_size={max(1, n // 2)}",
        f"world_overrides=[{', '.join([*base.world_overrides, f'zones.val_m={side_m}', f'size_m={size}'])}]",
    ]
    if args.mode == "blocks":
        overrides.append(block_override(args))
    return load_config(DataConfig, args.config, overrides)


def make_val_zone_files(cfg: DataConfig, root: Path):
    """The val zone's files and manifest in ``root``, as generate writes them before any shard;
    returns the pipeline that made them."""
    from planet_nn.data import shards
    from planet_nn.data.pipeline import LunaPipeline
    from planet_nn.data.plan import prepare_root

    pipe = LunaPipeline.from_config(cfg)
    prepare_root(root, pipe.config_hash(), pipe.save_configs)
    manifest = shards.new_manifest(pipe.config_hash())
    pipe.ensure_zone_files(root, "val", pipe.config_hash(), manifest)
    manifest["files"].update(shards.zone_file_hashes(root, "val"))
    shards.write_json_atomic(root / shards.MANIFEST_NAME, manifest)
    return pipe


def one_size(args: argparse.Namespace) -> int:
    """One zone size and mode: the zone files in this process, then the render phase in a child."""
    import subprocess
    import time

    cfg = sized_config(args, args.one_size)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp) / "data"
        t0 = time.perf_counter()
        make_val_zone_files(cfg, root)
        zone_s = time.perf_counter() - t0
        # A fresh process, as a generate worker is spawned: its peak starts from a worker's heap,
        # not from the one making the zone files left (freed, not all returned to the system).
        proc = subprocess.run(
            [*_child_command(args, args.one_size, args.mode), "--render-root", str(root)],
            capture_output=True,
            text=True,
        )
        if proc.returncode != 0:
            sys.exit(f"zone {args.one_size:g} m, render phase: the child failed:\n{proc.stderr[-2000:]}")
    row = json.loads(proc.stdout.strip().splitlines()[-1])
    row["zone_files_seconds"] = round(zone_s, 1)
    print(json.dumps(row), flush=True)
    return 0


def render_phase(args: argparse.Namespace) -> int:
    """The render phase of one zone size and mode over the zone files in ``--render-root``:
    locations/s and peak RSS of this process, one JSON row."""
    import time

    from planet_nn.data.pipeline import LunaPipeline
    from planet_nn.data.plan import all_jobs
    from planet_nn.data.world_dataset import render_and_write

    torch.set_num_threads(1)  # as a generate worker
    cfg = sized_config(args, args.one_size)
    root = Path(args.render_root)
    t0 = time.perf_counter()
    pipe = LunaPipeline.from_config(cfg)  # as a worker: the shards of the zone, one by one
    pipe.progress = False
    for job in all_jobs(cfg):
        render_and_write(pipe, root, job)
    render_s = time.perf_counter() - t0
    peak_kb = _status_kb("VmHWM")
    n = args.locations
    per_loc = (render_s - pipe.terrain_seconds) / n
    row = {
        "zone_m": args.one_size,
        "mode": args.mode,
        "block_side_m": args.block_side if args.mode == "blocks" else None,
        "twin_overlap_m": args.twin_overlap if args.mode == "blocks" else None,
        "locations": n,
        "locations_per_s": round(n / render_s, 3),
        "render_seconds": round(render_s, 1),
        "terrain_seconds": round(pipe.terrain_seconds, 1),
        "blocks_prepared": pipe.blocks_prepared,
        "seconds_per_location_less_terrain": round(per_loc, 2),
        "peak_rss_gb": round(peak_kb / 2**20, 2),
    }
    if pipe.blocks_prepared:  # what a dataset with --per-block locations per block would reach
        per_block = pipe.terrain_seconds / pipe.blocks_prepared
        key = f"projected_locations_per_s_at_{args.per_block}_per_block"
        row[key] = round(1.0 / (per_loc + per_block / args.per_block), 3)
    print(json.dumps(row), flush=True)
    return 0


def _child_command(args: argparse.Namespace, side: float, mode: str) -> list[str]:
    """This script's command line for one zone size and mode (a sweep's child)."""
    cmd = [sys.executable, __file__, "--config", args.config, "--locations", str(args.locations)]
    cmd += ["--block-side", str(args.block_side), "--one-size", str(side), "--mode", mode]
    cmd += ["--per-block", str(args.per_block)]
    cmd += [] if args.far_side is None else ["--far-side", str(args.far_side)]
    cmd += [] if args.twin_overlap is None else ["--twin-overlap", str(args.twin_overlap)]
    return cmd


def load_world_zone_side(cfg: DataConfig) -> float:
    from planet_nn.data.pipeline import resolve_setup

    return resolve_setup(cfg).world.zones.val_m


def _status_kb(key: str) -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1])
    raise RuntimeError(f"{key} not in /proc/self/status")


def sweep(args: argparse.Namespace) -> int:
    """Each zone size and mode in a child process (its own peak RSS); a summary line last."""
    import subprocess

    rows = []
    for side in [float(v) for v in args.zone_sizes.split(",")]:
        for mode in args.modes.split(","):
            proc = subprocess.run(_child_command(args, side, mode), capture_output=True, text=True)
            if proc.returncode != 0:
                sys.exit(f"zone {side:g} m, {mode}: the child failed:\n{proc.stderr[-2000:]}")
            rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
            print(json.dumps(rows[-1]), flush=True)
    summary: dict = {"machine": platform.processor() or platform.machine(), "torch_threads": 1}
    for mode in args.modes.split(","):
        peaks = [r["peak_rss_gb"] for r in rows if r["mode"] == mode]
        summary[f"{mode}_peak_rss_ratio_max_over_min"] = round(max(peaks) / min(peaks), 2)
        summary[f"{mode}_peak_rss_gb_by_zone_m"] = {
            r["zone_m"]: r["peak_rss_gb"] for r in rows if r["mode"] == mode
        }
    print(json.dumps(summary))
    return 0


def repair(args: argparse.Namespace) -> int:
    """Fresh generate (2 workers) of the val zone in 4 shards, then the repair of one truncated shard."""
    from planet_nn.data import shards

    n = args.locations
    rows = []
    for mode in args.modes.split(","):
        args.mode = mode
        if args.zone_sizes:  # the val zone resized (the first size given)
            cfg = sized_config(args, float(args.zone_sizes.split(",")[0]))
            cfg = dataclasses.replace(cfg, shard_size=max(1, n // 4))
        else:
            overrides = [f"zones={{val: {n}}}", f"shard_size={max(1, n // 4)}"]
            if mode == "blocks":
                overrides.append(block_override(args))
            cfg = load_config(DataConfig, args.config, overrides)
        with tempfile.TemporaryDirectory() as tmp:
            root = Path(tmp) / "data"
            fresh = generate(cfg, root, workers=2, progress=False)
            shard = root / shards.shard_relpath("val", 1)
            before = shard.read_bytes()
            shard.write_bytes(before[: len(before) // 2])  # a damaged shard
            fixed = generate(cfg, root, workers=1, progress=False)
            rows.append(
                {
                    "zone_m": load_world_zone_side(cfg),
                    "mode": mode,
                    "locations": n,
                    "shards": fresh["rendered_shards"],
                    "fresh_render_seconds_2_workers": round(fresh["render_seconds"], 1),
                    "fresh_zone_files_seconds": round(fresh["zone_seconds"], 1),
                    "repair_seconds": round(fixed["seconds"], 1),
                    "repaired_shards": fixed["rendered_shards"],
                    "repaired_shard_identical": shard.read_bytes() == before,
                }
            )
            print(json.dumps(rows[-1]), flush=True)
    return 0


PIT = REPO.parent / "shared" / "realdata" / "lroc_tranquillitatis_pit"


def sheets(folder: Path, data: str | None) -> int:
    """Write twin_contact_sheet.png (from a generated dataset) and twin_real_pit.png."""
    from planet_nn.data.contact_sheet import contact_sheet

    out = {}
    if data:
        out["twin_contact_sheet"] = str(
            contact_sheet(data, "val", folder / "twin_contact_sheet.png", count=3)
        )
    if PIT.is_dir():
        out["twin_real_pit"] = str(real_pit_sheet(folder / "twin_real_pit.png"))
    print(json.dumps(out))
    return 0


def real_pit_sheet(path: Path) -> Path:
    """Twin views rendered from the real LROC NAC DEM + orthoimage around the Tranquillitatis pit."""
    import cv2
    import numpy as np

    from planet_nn.base.camera import load_rig
    from planet_nn.base.sun import SunConfig
    from planet_nn.data.contact_sheet import label as _label
    from planet_nn.data.render_api import to_uint8 as _to_uint8
    from planet_nn.fileio import save_image_atomic
    from planet_nn.render.config import SurfaceRenderConfig
    from planet_nn.render.surface import render_views
    from planet_nn.world.twin import twin_from_real

    twin = twin_from_real(
        PIT / "NAC_DTM_TRANQPIT1_E080N0330_257x257+7903+1406.png",
        119.0,
        PIT / "NAC_DTM_TRANQPIT1_M152662021_50CM_1024x1024+31613+5622.png",
        footprint_m=514.0,
    )
    rig = load_rig(REPO / "configs" / "rig" / "tiny.yaml")
    # the pit's centre is near (11, 83) m; stand 60-80 m off it, facing it
    poses = [
        ("south of the pit, facing north", 11.0, -45.0, 0.0),
        ("west of the pit, facing east", -105.0, 83.0, 90.0),
        ("east of the pit, facing west", 125.0, 83.0, 270.0),
    ]
    pos = torch.tensor([[x, y] for _, x, y, _ in poses], dtype=torch.float64)
    heading = torch.tensor([np.radians(h) for *_, h in poses])
    img = _to_uint8(
        render_views(twin, pos, rig, SunConfig(), SurfaceRenderConfig(), heading_rad=heading)["image"]
    )
    names = ("front", "right", "rear", "left")
    rows = []
    for k, (label, x, y, h) in enumerate(poses):
        views = np.hstack([_label(v, n) for v, n in zip(img[k], names, strict=True)])
        rows.append(_label(views, f"{k + 1}: {label} (x={x:.0f} m, y={y:.0f} m, heading {h:.0f} deg)"))
    left = np.vstack(rows)
    side = left.shape[0]
    ortho = cv2.cvtColor((twin.albedo.numpy() * 255).round().astype(np.uint8), cv2.COLOR_GRAY2BGR)
    for k, (_, x, y, h) in enumerate(poses):
        i, j = twin.geo.xy_to_ij(x, y)
        p0 = (int(j), int(i))
        p1 = (int(j + 60 * np.sin(np.radians(h))), int(i - 60 * np.cos(np.radians(h))))
        cv2.arrowedLine(ortho, p0, p1, (0, 0, 255), 4, tipLength=0.3)
        cv2.putText(ortho, str(k + 1), (p0[0] + 8, p0[1] + 30), cv2.FONT_HERSHEY_SIMPLEX, 1.4, (0, 0, 255), 3)
    ortho = cv2.resize(ortho, (side - 22, side - 22), interpolation=cv2.INTER_AREA)
    head = np.zeros((22, side - 22, 3), np.uint8)
    cv2.putText(
        head, "LROC NAC ortho 514 m (twin texture)", (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255,) * 3, 1
    )
    right = np.vstack([head, ortho])
    right = np.pad(right, ((0, 0), (0, 22), (0, 0)))
    sheet = np.hstack([cv2.cvtColor(left, cv2.COLOR_GRAY2BGR), np.zeros((side, 8, 3), np.uint8), right])
    return save_image_atomic(path, sheet)


if __name__ == "__main__":
    sys.exit(main())
