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
relative to the rover) and ``index`` (L,) the location ids. Built in parts of
``part_size`` locations (``.part<k>.npz``), so an interrupted build resumes where it stopped.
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
    manifest = root / "manifest.json"
    twin_sha = ""
    if manifest.is_file():
        files = json.loads(manifest.read_text()).get("files", {})
        twin_sha = json.dumps({k: v for k, v in sorted(files.items()) if k.startswith(f"zones/{zone}_")})
    spec = {k: v for k, v in dataclasses.asdict(cfg).items() if k != "part_size"}
    text = json.dumps({"cfg": spec, "hw": list(out_hw), "twin": twin_sha}, sort_keys=True)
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
    from planet_nn.fileio import write_bytes_atomic

    root = Path(root)
    path = cache_path(root, zone.zone, cfg, out_hw)
    if path.is_file():
        got = load_twin_offsets(path)
        if np.array_equal(got.index, zone.index):
            return got
        raise DataError(f"{path} holds other locations than zone {zone.zone!r} of {root}; delete it")
    from planet_nn.data.twin_views import TwinViewRenderer

    renderer = None
    path.parent.mkdir(parents=True, exist_ok=True)
    n, step = len(zone), cfg.part_size
    parts = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n, desc=f"twin offsets {root.name}/{zone.zone}", unit="loc")
    for p, s in enumerate(range(0, n, step)):
        part = path.with_name(f"{path.stem}.part{p:04d}.npz")
        rows = np.arange(s, min(s + step, n))
        if not part.is_file():
            renderer = renderer or TwinViewRenderer(root, zone.zone, out_hw)
            off = np.stack([draw_offsets(cfg, int(zone.index[r])) for r in rows])  # (l, K, 2)
            target = zone.xy_m[rows, None, :] + off
            flat = _inside(target.reshape(-1, 2), renderer.bounds)
            off = flat.reshape(target.shape) - zone.xy_m[rows, None, :]  # clipped at the world's edge
            yaw = np.repeat(zone.yaw_rad[rows], cfg.count)
            views = renderer.render(flat, yaw).reshape(len(rows), cfg.count, 4, *out_hw)
            write_bytes_atomic(part, _npz_bytes(views=views, offset_m=off.astype(np.float32)))
        parts.append(part)
        if bar is not None:
            bar.update(len(rows))
    if bar is not None:
        bar.close()
    loaded = [np.load(p, allow_pickle=False) for p in parts]
    views = np.concatenate([d["views"] for d in loaded])
    offset = np.concatenate([d["offset_m"] for d in loaded])
    write_bytes_atomic(path, _npz_bytes(views=views, offset_m=offset, index=zone.index.astype(np.int64)))
    for p in parts:
        p.unlink(missing_ok=True)
    return TwinOffsets(views=views, offset_m=offset, index=zone.index.astype(np.int64))


def load_twin_offsets(path: str | Path) -> TwinOffsets:
    """A cache file written by :func:`ensure_twin_offsets`."""
    try:
        with np.load(path, allow_pickle=False) as d:
            return TwinOffsets(views=d["views"], offset_m=d["offset_m"], index=d["index"])
    except (OSError, KeyError, ValueError) as exc:
        raise DataError(f"{path} is not a readable twin-offset cache ({exc}); delete it to rebuild") from None


def _npz_bytes(**arrays: np.ndarray) -> bytes:
    import io

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()
