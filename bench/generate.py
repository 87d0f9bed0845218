"""Benchmark ``planet-nn generate`` on luna_tiny: locations/s with 1 and 2 workers, bytes/location.

Prints one JSON object. A short run (``--locations`` in the val zone) is enough: every
location costs the same; the zone files (orbital map + twin world) are made once per
dataset and timed separately.

    python bench/generate.py [--locations 24] [--config configs/data/luna_tiny.yaml]
"""

from __future__ import annotations

import argparse
import json
import platform
import shutil
import sys
import tempfile
from pathlib import Path

import torch

from planet_nn.config import load_config
from planet_nn.data.config import DataConfig
from planet_nn.data.generate import generate

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(REPO / "configs/data/luna_tiny.yaml"))
    ap.add_argument("--locations", type=int, default=24, help="locations per run (val zone)")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--sheets", default=None, help="instead: write the contact sheets into this folder")
    ap.add_argument("--sheet-data", default=None, help="dataset folder for the twin contact sheet")
    args = ap.parse_args()
    if args.sheets:
        return sheets(Path(args.sheets), args.sheet_data)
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
