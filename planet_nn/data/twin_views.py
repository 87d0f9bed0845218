"""Views rendered in a dataset zone's twin world at any position: the v1 map side.

A dataset stores one twin render per location (``twin_views``, at the rover's own place).
v1 needs more: training pairs at Gaussian and 10-30 m offsets from the rover (thesis fig.
4.15), uniform candidate grids for the search, and new candidates where the hybrid search's
offsets point. :class:`TwinViewRenderer` renders them all with the generator's own twin
settings (the dataset's ``config.yaml`` and ``rig.yaml``: same cameras, no artefacts) and
shrinks them to the model's input size with ``cv2.INTER_AREA``, as the loaders shrink the
stored views. Measured on this machine class (1 thread): about 55 ms per location of 4
views at 256 x 144 px.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from planet_nn.errors import DataError, InputError


def twin_fingerprint(root: str | Path, zone: str) -> str:
    """sha256 over the zone's twin and orbital files and the dataset's render settings
    (``config.yaml``, ``rig.yaml``): what a twin-world render of the zone depends on."""
    from planet_nn.data.shards import check_zone_files, zone_file_hashes
    from planet_nn.fileio import sha256_file

    root = Path(root)
    check_zone_files(root, zone)
    try:
        files = zone_file_hashes(root, zone)
        files.update({name: sha256_file(root / name) for name in ("config.yaml", "rig.yaml")})
    except FileNotFoundError as exc:
        raise DataError(
            f"{root} lacks {exc.filename}; is it a dataset made by 'planet-nn generate'?"
        ) from None
    return hashlib.sha256(json.dumps(files, sort_keys=True).encode()).hexdigest()


def zone_sun(root: str | Path, zone: str):
    """The SunConfig that lit a zone's orbital map (and so the twin's baked texture)."""
    from planet_nn.base.sun import SunConfig

    path = Path(root) / "zones" / f"{zone}_orbital.json"
    try:
        sun = json.loads(path.read_text())["sun"]
    except (OSError, KeyError, json.JSONDecodeError) as exc:
        raise DataError(f"{path} gives no orbital sun ({exc}); rerun 'planet-nn generate'") from None
    return SunConfig(float(sun["elevation_deg"]), float(sun["azimuth_deg"]))


class TwinViewRenderer:
    """Render the rig's 4 views in one zone's twin world: (N, 2) positions -> (N, 4, h, w) uint8.

    ``out_hw`` (h, w): the size the views are shrunk to (the model's ``input_hw``); None keeps
    the rig's size. ``batch``: locations per render call (memory, not results).
    """

    def __init__(self, root: str | Path, zone: str, out_hw: tuple[int, int] | None = None, batch: int = 16):
        from planet_nn.base.camera import load_rig
        from planet_nn.config import load_config
        from planet_nn.data.config import DataConfig
        from planet_nn.data.render_api import resolve_render_settings
        from planet_nn.data.twin_files import load_twin
        from planet_nn.render.surface import prepare_terrain

        self.root, self.zone = Path(root), zone
        cfg_path = self.root / "config.yaml"
        if not cfg_path.is_file():
            raise DataError(f"{self.root} has no config.yaml; is it a dataset made by 'planet-nn generate'?")
        data_cfg = load_config(DataConfig, cfg_path)
        self.render_cfg = resolve_render_settings(data_cfg).twin
        self.rig = load_rig(self.root / "rig.yaml")
        self.sun = zone_sun(self.root, zone)
        self.terrain = prepare_terrain(load_twin(self.root, zone), self.sun, self.render_cfg)
        self.out_hw = None if out_hw is None else (int(out_hw[0]), int(out_hw[1]))
        self.batch = int(batch)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) metres where a position may stand."""
        return self.terrain.bounds

    def render(self, xy_m: np.ndarray, yaw_rad: float | np.ndarray = 0.0) -> np.ndarray:
        """(N, 2) positions (x east, y north, m), heading(s) clockwise from north -> (N, 4, h, w) uint8."""
        import torch

        from planet_nn.data.datasets import resize_stack
        from planet_nn.data.render_api import to_uint8
        from planet_nn.render.surface import render_views

        xy = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
        if not np.isfinite(xy).all():
            raise InputError("twin-view positions hold NaN or infinite values")
        yaw = np.broadcast_to(np.asarray(yaw_rad, dtype=np.float64), (len(xy),))
        chunks = []
        for s in range(0, len(xy), self.batch):
            sl = slice(s, s + self.batch)
            out = render_views(
                self.terrain,
                torch.from_numpy(xy[sl].copy()),
                self.rig,
                self.sun,
                self.render_cfg,
                heading_rad=torch.from_numpy(yaw[sl].copy()),
            )
            views = to_uint8(out["image"])  # (b, 4, H, W)
            if self.out_hw is not None:
                views = np.stack([resize_stack(v, self.out_hw) for v in views])
            chunks.append(views)
        if not chunks:
            h, w = self.out_hw or (self.rig.cfg.views[0].height_px, self.rig.cfg.views[0].width_px)
            return np.zeros((0, 4, h, w), np.uint8)
        return np.concatenate(chunks)


def render_in_parts(
    renderer: TwinViewRenderer,
    xy_m: np.ndarray,
    yaw_rad: float | np.ndarray,
    parts: Path,
    part_size: int = 64,
    desc: str = "twin views",
    progress: bool = True,
) -> np.ndarray:
    """(N, 4, h, w) uint8 twin views at ``xy_m`` (N, 2), rendered ``part_size`` at a time into
    ``parts/part_<k>.npy``: an interrupted run keeps its parts and renders only the rest. A
    part of the wrong length or unreadable is rendered again. The caller removes ``parts``."""
    from tqdm import tqdm

    from planet_nn.data.twin_files import save_npy_atomic

    xy = np.asarray(xy_m, np.float64).reshape(-1, 2)
    yaw = np.broadcast_to(np.asarray(yaw_rad, np.float64), (len(xy),))
    parts.mkdir(parents=True, exist_ok=True)
    chunks = []
    with tqdm(total=len(xy), desc=desc, unit="place", disable=not progress) as bar:
        for k, start in enumerate(range(0, len(xy), part_size)):
            rows = slice(start, start + part_size)
            part, n = parts / f"part_{k:05d}.npy", len(xy[rows])
            views = _load_part(part)
            if views is None or len(views) != n:
                views = renderer.render(xy[rows], yaw[rows])
                save_npy_atomic(part, views)
            chunks.append(views)
            bar.update(n)
    return np.concatenate(chunks)


def _load_part(path: Path) -> np.ndarray | None:
    """A rendered part, or None when it is absent or unreadable (then it is rendered again)."""
    try:
        return np.load(path, allow_pickle=False) if path.is_file() else None
    except (OSError, ValueError, EOFError):
        return None
