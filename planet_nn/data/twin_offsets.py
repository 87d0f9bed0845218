"""Twin-world views at offsets from every rover location: v1's training and validation pairs.

The thesis pairs the rover's views with views rendered in the twin world at a Gaussian
offset from the rover (matches) and elsewhere (non-matches), fig. 4.15. A dataset stores
only the twin views at the rover's own place, so an offset could only be reached by taking
another location's views: on a zone with locations every ~5 m the matching offsets were
mostly 0 or the location spacing, and the offset head had nothing to learn. Here every
location gets ``positives`` renders at Gaussian offsets (std ``sigma_m`` per axis, kept
inside ``max_positive_m``) and ``hard`` renders at ``hard_min_m``-``hard_max_m`` (the
near-but-wrong places a search confuses), drawn from ``(seed, location id)``.

File: ``DATA/cache/twin_offsets/<zone>_<key>.npz`` (``key`` hashes the config, the output
size and the zone's twin files), arrays ``views`` (L, K, 4, h, w) uint8, ``offset_m``
(L, K, 2) float32 (candidate - rover, x east, y north, metres: where each render stands
relative to the rover) and ``index`` (L,) the location ids. Rendered in parts of
``part_size`` locations (``<name>.parts/``, ``data.twin_views.render_in_parts``), so an
interrupted build resumes where it stopped.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np

from planet_nn.config import require
from planet_nn.errors import DataError


@dataclasses.dataclass
class TwinOffsetConfig:
    """How many twin renders each location gets, and where (``data.twin_offsets``)."""

    positives: int = 4  # renders within max_positive_m of the rover (matches)
    sigma_m: float = 2.5  # std of the positives' Gaussian offset per axis, metres
    max_positive_m: float = 4.5  # positives are redrawn until closer than this, metres
    hard: int = 2  # renders at a ring of hard_min_m..hard_max_m (near non-matches)
    hard_min_m: float = 10.0
    hard_max_m: float = 30.0
    seed: int = 0
    part_size: int = 64  # locations per resumable part file

    def __post_init__(self) -> None:
        require(self.positives >= 1, "data.twin_offsets.positives must be >= 1")
        require(self.hard >= 0, "data.twin_offsets.hard must be >= 0")
        require(self.sigma_m > 0, "data.twin_offsets.sigma_m must be positive")
        require(self.max_positive_m > 0, "data.twin_offsets.max_positive_m must be positive")
        require(
            0 <= self.hard_min_m <= self.hard_max_m,
            "data.twin_offsets needs 0 <= hard_min_m <= hard_max_m",
        )
        require(self.part_size >= 1, "data.twin_offsets.part_size must be >= 1")

    @property
    def count(self) -> int:
        """K, renders per location."""
        return self.positives + self.hard


@dataclasses.dataclass
class TwinOffsets:
    """K twin renders per location of one zone, in the zone's location order."""

    views: np.ndarray  # (L, K, 4, h, w) uint8
    offset_m: np.ndarray  # (L, K, 2) float32 render position - rover position, metres
    index: np.ndarray  # (L,) int64 location ids (ZoneArrays.index)


def draw_offsets(cfg: TwinOffsetConfig, location_id: int) -> np.ndarray:
    """(K, 2) float64 offsets of one location: ``positives`` Gaussian ones, then ``hard`` ones."""
    rng = np.random.default_rng(np.random.SeedSequence([int(cfg.seed), int(location_id), 41]))
    pos = np.empty((cfg.positives, 2))
    for k in range(cfg.positives):
        for _ in range(1000):
            d = rng.normal(0.0, cfg.sigma_m, 2)
            if np.hypot(*d) < cfg.max_positive_m:
                break
        pos[k] = d
    r = rng.uniform(cfg.hard_min_m, cfg.hard_max_m, cfg.hard)
    a = rng.uniform(0.0, 2 * np.pi, cfg.hard)
    hard = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    return np.concatenate([pos, hard])


def _key(root: Path, zone: str, cfg: TwinOffsetConfig, out_hw: tuple[int, int]) -> str:
    from planet_nn.data.twin_views import twin_fingerprint

    spec = {k: v for k, v in dataclasses.asdict(cfg).items() if k != "part_size"}
    text = json.dumps({"cfg": spec, "hw": list(out_hw), "twin": twin_fingerprint(root, zone)}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def cache_path(root: str | Path, zone: str, cfg: TwinOffsetConfig, out_hw: tuple[int, int]) -> Path:
    """Where the offset renders of ``zone`` for ``cfg`` at ``out_hw`` live."""
    root = Path(root)
    return root / "cache" / "twin_offsets" / f"{zone}_{_key(root, zone, cfg, out_hw)}.npz"


def _inside(xy: np.ndarray, bounds: tuple[float, float, float, float], pad_m: float = 0.5) -> np.ndarray:
    x0, y0, x1, y1 = bounds
    return np.stack([np.clip(xy[:, 0], x0 + pad_m, x1 - pad_m), np.clip(xy[:, 1], y0 + pad_m, y1 - pad_m)], 1)


def ensure_twin_offsets(
    root: str | Path,
    zone,
    cfg: TwinOffsetConfig,
    out_hw: tuple[int, int],
    progress: bool = True,
) -> TwinOffsets:
    """The offset renders of a loaded zone (a ZoneArrays of ``root``), rendered once and cached."""
    import shutil

    from planet_nn.data.twin_views import TwinViewRenderer, render_in_parts
    from planet_nn.fileio import atomic_open

    root = Path(root)
    path = cache_path(root, zone.zone, cfg, out_hw)
    if path.is_file():
        got = load_twin_offsets(path)
        if np.array_equal(got.index, zone.index):
            return got
        raise DataError(f"{path} holds other locations than zone {zone.zone!r} of {root}; delete it")
    renderer = TwinViewRenderer(root, zone.zone, out_hw)
    off = np.stack([draw_offsets(cfg, int(i)) for i in zone.index])  # (L, K, 2)
    target = zone.xy_m[:, None, :] + off
    flat = _inside(target.reshape(-1, 2), renderer.bounds)
    off = flat.reshape(target.shape) - zone.xy_m[:, None, :]  # clipped at the world's edge
    parts = path.with_name(path.stem + ".parts")
    views = render_in_parts(
        renderer,
        flat,
        np.repeat(zone.yaw_rad, cfg.count),
        parts,
        cfg.part_size * cfg.count,
        f"twin offsets {root.name}/{zone.zone}",
        progress,
    ).reshape(len(zone), cfg.count, 4, *out_hw)
    got = TwinOffsets(views=views, offset_m=off.astype(np.float32), index=zone.index.astype(np.int64))
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "wb") as f:
        np.savez(f, views=got.views, offset_m=got.offset_m, index=got.index)
    shutil.rmtree(parts, ignore_errors=True)
    return got


def load_twin_offsets(path: str | Path) -> TwinOffsets:
    """A cache file written by :func:`ensure_twin_offsets`."""
    try:
        with np.load(path, allow_pickle=False) as d:
            return TwinOffsets(views=d["views"], offset_m=d["offset_m"], index=d["index"])
    except (OSError, KeyError, ValueError) as exc:
        raise DataError(f"{path} is not a readable twin-offset cache ({exc}); delete it to rebuild") from None
