"""Pair samplers: which map-side image each query is trained against, and its label.

v0 (thesis 4.3.1.2): a fraction ``positive_fraction`` (thesis 50%) of queries get their own
orbital square (an exact match); the others a square of the same zone's orbital map that does
not overlap the query's square. ``positive_offset_m`` > 0 moves each positive's square by an
offset drawn uniformly in [-a, a] m per axis: a grid search with step s scores the rover at the
nearest window centre, up to s / 2 away on each axis, so a = s / 2 trains every match it meets;
on the 5 m grid a = s / 4 (1.25 m) lost less of the tail and was chosen over three seeds
(``configs/model/v0_tiny_worlds24_offset.yaml``; README "Positives half a cell off").

Optional hard negatives, because the thesis's main failure was similar-looking places:

- *near*: a square close to the query but not overlapping it (its centre's Chebyshev
  distance from the query's centre in ``[square_m, near_max_m]``);
- *look-alike*: of ``lookalike_candidates`` random non-overlapping squares, the one whose
  normalised cross-correlation with the query's true orbital square is highest (the place a
  classical baseline would confuse with the truth);
- *mined* (contrastive v0 only): given a table of the squares the model itself scores highest
  for each location (``mined``, made by ``planet_nn.train.mining`` from the zone map), every
  positive pair also carries one of them as ``hard_xy_m``: a second map for the same query,
  so InfoNCE's row of that query holds a negative the model gets wrong (a label-0 pair's own
  row is not in InfoNCE, so a mined negative must ride with its query's positive).

v1 (thesis 4.4.1, fig. 4.15): the candidate is another dataset location, the one nearest to
the rover's position plus an offset drawn from an isotropic Gaussian (``v1_offset_sigma_m``
per axis) or, with probability ``v1_far_fraction``, uniform over the zone at least
``v1_far_min_m`` away. The label is a match when ``|rover - candidate| < match_radius_m``;
``offset_m = rover - candidate`` (x east, y north, metres).

Sampling is a pure function of ``(zone, config, seed, epoch)``: same arguments, same table.
Squares never overlap when ``max(|dx|, |dy|) >= square_m`` (axis-aligned, north-up squares).
"""

from __future__ import annotations

import dataclasses
import warnings

import cv2
import numpy as np

from planet_nn.config import require
from planet_nn.data.zone_arrays import ZoneArrays
from planet_nn.errors import DataError

# PairTable.kind codes
KIND_EXACT = 0  # v0 positive: the query's own square (moved by up to positive_offset_m)
KIND_RANDOM = 1  # v0 negative: random non-overlapping square
KIND_NEAR = 2  # v0 negative: near but not overlapping
KIND_LOOKALIKE = 3  # v0 negative: most NCC-similar of K random squares
KIND_GAUSSIAN = 4  # v1: nearest location to rover + Gaussian offset
KIND_FAR = 5  # v1: nearest location to a uniform far-away point
KIND_RENDERED = 6  # v1: one of the query's own twin renders at an offset (data.twin_offsets)

_NCC_PX = 32  # side of the downsampled squares the look-alike search compares


@dataclasses.dataclass
class PairConfig:
    """How training pairs are drawn (the ``data.pairs`` section of a run config)."""

    pairs_per_location: int = 1  # pairs per query location per epoch (epoch size = locations x this)
    fixed: bool = False  # draw the pairs once (epoch 0) instead of anew every epoch
    positive_fraction: float = 0.5  # v0: fraction of exact matches (thesis: 0.5)
    near_fraction: float = 0.0  # v0: fraction of the negatives that are near but not overlapping
    near_max_m: float = 75.0  # v0: near negatives lie at most this far (Chebyshev), metres
    lookalike_fraction: float = 0.0  # v0: fraction of the negatives that are NCC look-alikes
    lookalike_candidates: int = 16  # v0: random squares searched for each look-alike negative
    positive_from_map: bool = True  # v0: cut positives from the zone map like negatives (no shortcut)
    positive_offset_m: float = 0.0  # v0: positives' squares moved by U(-a, a) m per axis (0: exact)
    v1_offset_sigma_m: float = 5.0  # v1: std of the Gaussian offset per axis, metres
    v1_far_fraction: float = 0.2  # v1: fraction of candidates drawn uniformly far away
    v1_far_min_m: float = 50.0  # v1: far candidates lie at least this far from the rover, metres
    match_radius_m: float = 5.0  # v1: a candidate closer than this to the rover is a match, metres

    def __post_init__(self) -> None:
        require(self.pairs_per_location >= 1, "data.pairs.pairs_per_location must be >= 1")
        for name in ("positive_fraction", "near_fraction", "lookalike_fraction", "v1_far_fraction"):
            value = getattr(self, name)
            require(0.0 <= value <= 1.0, f"data.pairs.{name} must be in [0, 1], got {value}")
        require(
            self.near_fraction + self.lookalike_fraction <= 1.0,
            "data.pairs.near_fraction + lookalike_fraction must be <= 1 (they split the negatives)",
        )
        require(self.lookalike_candidates >= 1, "data.pairs.lookalike_candidates must be >= 1")
        require(self.near_max_m > 0, "data.pairs.near_max_m must be positive")
        require(self.v1_offset_sigma_m >= 0, "data.pairs.v1_offset_sigma_m must be >= 0")
        require(
            self.positive_offset_m >= 0,
            f"data.pairs.positive_offset_m must be >= 0 m (half a 5 m grid step: 2.5), "
            f"got {self.positive_offset_m}",
        )
        require(
            self.positive_offset_m == 0 or self.positive_from_map,
            "data.pairs.positive_offset_m needs positive_from_map: true (a moved square is cut from the map)",
        )
        require(self.v1_far_min_m >= 0, "data.pairs.v1_far_min_m must be >= 0")
        require(self.match_radius_m > 0, "data.pairs.match_radius_m must be positive")


@dataclasses.dataclass
class PairTable:
    """N pairs. Row k: query location ``query[k]`` against the candidate of row k."""

    query: np.ndarray  # (N,) int64 row of the query location in the ZoneArrays
    label: np.ndarray  # (N,) int64 1 = match, 0 = no match
    cand_row: np.ndarray  # (N,) int64 row of the candidate location, -1 for a v0 crop of the map
    cand_xy_m: np.ndarray  # (N, 2) float64 centre of the candidate square / location, metres
    offset_m: np.ndarray  # (N, 2) float32 rover - candidate (x east, y north), metres
    kind: np.ndarray  # (N,) int8 one of the KIND_* codes
    cand_k: np.ndarray | None = None  # (N,) int64 v1: which twin render of cand_row (-1: its own place)
    hard_xy_m: np.ndarray | None = None  # (N, 2) float64 v0: centre of a mined negative, NaN where none

    def __len__(self) -> int:
        return len(self.query)

    def take(self, rows: np.ndarray) -> PairTable:
        """The sub-table of the given rows."""
        return PairTable(
            *(
                None if getattr(self, f.name) is None else getattr(self, f.name)[rows]
                for f in dataclasses.fields(self)
            )
        )


def sample_pairs(
    zone: ZoneArrays, mode: str, cfg: PairConfig, seed: int, epoch: int = 0, mined: np.ndarray | None = None
) -> PairTable:
    """The pair table of one epoch: ``mode`` "v0" (top-down vs orbital) or "v1" (views vs twin).

    ``mined`` (v0 only): (L, K, 2) centres of mined negatives per location, see ``sample_pairs_v0``.
    """
    if mode == "v0":
        return sample_pairs_v0(zone, cfg, seed, epoch, mined)
    if mined is not None:
        raise ValueError("mined negatives are for v0 pairs only")
    if mode == "v1":
        return sample_pairs_v1(zone, cfg, seed, epoch)
    raise ValueError(f"pair mode must be 'v0' or 'v1', got {mode!r}")


def _rng(seed: int, epoch: int, salt: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(epoch), salt]))


def _queries(zone: ZoneArrays, cfg: PairConfig) -> np.ndarray:
    if len(zone) == 0:
        raise DataError(f"zone {zone.zone!r} holds no locations; generate a dataset with this zone")
    return np.tile(np.arange(len(zone), dtype=np.int64), cfg.pairs_per_location)


# ----------------------------------------------------------------------------- v0


def centre_bounds(zone: ZoneArrays) -> tuple[float, float, float, float]:
    """(x_min, y_min, x_max, y_max): where a square's centre may lie inside the zone map."""
    x0, y0, x1, y1 = zone.orbital_geo.bounds
    h = zone.square_m / 2
    if x1 - x0 < zone.square_m or y1 - y0 < zone.square_m:
        raise DataError(f"zone {zone.zone!r}: orbital map is smaller than one {zone.square_m:g} m square")
    return x0 + h, y0 + h, x1 - h, y1 - h


def _random_far_squares(
    zone: ZoneArrays, xy: np.ndarray, rng: np.random.Generator, max_dist_m: float | None = None
) -> np.ndarray:
    """(n, 2) square centres inside the map not overlapping the squares centred on ``xy``.

    With ``max_dist_m`` the centres also lie within that Chebyshev distance of ``xy``.
    """
    bx0, by0, bx1, by1 = centre_bounds(zone)
    n = len(xy)
    out = np.empty((n, 2))
    todo = np.arange(n)
    for _ in range(1000):
        if len(todo) == 0:
            return out
        if max_dist_m is None:
            c = np.stack([rng.uniform(bx0, bx1, len(todo)), rng.uniform(by0, by1, len(todo))], axis=1)
        else:
            c = xy[todo] + rng.uniform(-max_dist_m, max_dist_m, (len(todo), 2))
        cheb = np.abs(c - xy[todo]).max(axis=1)
        inside = (c[:, 0] >= bx0) & (c[:, 0] <= bx1) & (c[:, 1] >= by0) & (c[:, 1] <= by1)
        ok = inside & (cheb >= zone.square_m)
        out[todo[ok]] = c[ok]
        todo = todo[~ok]
    raise DataError(
        f"zone {zone.zone!r}: found no non-overlapping {zone.square_m:g} m square for some queries; "
        f"the zone map is too small for negatives (or raise data.pairs.near_max_m)"
    )


def _small_map(zone: ZoneArrays) -> tuple[np.ndarray, float]:
    """The zone map downsampled so that one square is ``_NCC_PX`` pixels, and its m/px."""
    res_m = zone.square_m / _NCC_PX
    geo = zone.orbital_geo
    scale = geo.res_m / res_m
    w = max(1, int(round(geo.width_px * scale)))
    h = max(1, int(round(geo.height_px * scale)))
    small = cv2.resize(zone.orbital_map, (w, h), interpolation=cv2.INTER_AREA).astype(np.float32)
    return small, geo.width_px * geo.res_m / w


def _small_squares(small: np.ndarray, res_m: float, zone: ZoneArrays, xy: np.ndarray) -> np.ndarray:
    """(n, P, P) float32 zero-mean unit-norm squares of ``small`` centred on ``xy``."""
    x0, _, _, y1 = zone.orbital_geo.bounds
    j0 = np.rint((xy[:, 0] - zone.square_m / 2 - x0) / res_m).astype(int)
    i0 = np.rint((y1 - (xy[:, 1] + zone.square_m / 2)) / res_m).astype(int)
    j0 = np.clip(j0, 0, small.shape[1] - _NCC_PX)
    i0 = np.clip(i0, 0, small.shape[0] - _NCC_PX)
    ii = i0[:, None, None] + np.arange(_NCC_PX)[None, :, None]
    jj = j0[:, None, None] + np.arange(_NCC_PX)[None, None, :]
    sq = small[ii, jj]
    sq = sq - sq.mean(axis=(1, 2), keepdims=True)
    return sq / (np.linalg.norm(sq.reshape(len(sq), -1), axis=1)[:, None, None] + 1e-6)


def _lookalike_squares(zone: ZoneArrays, xy: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) for each centre in ``xy``, the most NCC-similar of ``k`` non-overlapping squares."""
    small, res_m = _small_map(zone)
    out = np.empty((len(xy), 2))
    chunk = max(1, 4096 // k)
    for s in range(0, len(xy), chunk):
        q = xy[s : s + chunk]
        cands = _random_far_squares(zone, np.repeat(q, k, axis=0), rng)  # (n k, 2)
        ref = _small_squares(small, res_m, zone, q)  # (n, P, P)
        sq = _small_squares(small, res_m, zone, cands).reshape(len(q), k, -1)
        ncc = np.einsum("nkp,np->nk", sq, ref.reshape(len(q), -1))
        best = ncc.argmax(axis=1)
        out[s : s + chunk] = cands.reshape(len(q), k, 2)[np.arange(len(q)), best]
    return out


def sample_pairs_v0(
    zone: ZoneArrays, cfg: PairConfig, seed: int, epoch: int = 0, mined: np.ndarray | None = None
) -> PairTable:
    """v0 pairs: exact matches and non-overlapping (random, near, look-alike) negatives.

    ``mined``: (L, K, 2) float centres, metres, of K mined negatives of each of the zone's L
    locations (NaN rows where fewer were found). Each positive pair then draws one of its
    query's K uniformly as ``hard_xy_m``; negative pairs get NaN. The draw comes from its own
    random stream, so the rest of the table is the same with or without ``mined``; so does the
    positives' offset (``cfg.positive_offset_m``), whose ``offset_m`` is then nonzero.
    """
    rng = _rng(seed, epoch, 0)
    query = _queries(zone, cfg)
    n = len(query)
    xy = zone.xy_m[query].astype(np.float64)
    u = rng.random(n)
    positive = u < cfg.positive_fraction
    # The negatives' share of [positive_fraction, 1) splits into near / look-alike / random.
    v = (u - cfg.positive_fraction) / max(1.0 - cfg.positive_fraction, 1e-12)
    near = ~positive & (v < cfg.near_fraction)
    look = ~positive & ~near & (v < cfg.near_fraction + cfg.lookalike_fraction)
    rand = ~positive & ~near & ~look

    kind = np.full(n, KIND_EXACT, dtype=np.int8)
    kind[rand], kind[near], kind[look] = KIND_RANDOM, KIND_NEAR, KIND_LOOKALIKE
    cand_xy = xy.copy()
    if rand.any():
        cand_xy[rand] = _random_far_squares(zone, xy[rand], rng)
    if near.any():
        require(
            cfg.near_max_m >= zone.square_m,
            f"data.pairs.near_max_m ({cfg.near_max_m:g}) must be at least the square size "
            f"({zone.square_m:g} m) to find a near square that does not overlap",
        )
        cand_xy[near] = _random_far_squares(zone, xy[near], rng, max_dist_m=cfg.near_max_m)
    if look.any():
        cand_xy[look] = _lookalike_squares(zone, xy[look], cfg.lookalike_candidates, rng)
    if cfg.positive_offset_m > 0:
        require(
            cfg.positive_offset_m < zone.square_m / 4,
            f"data.pairs.positive_offset_m ({cfg.positive_offset_m:g} m) must be under a quarter of the "
            f"{zone.square_m:g} m square, so a moved positive still shows mostly its query's ground",
        )
        cand_xy[positive] = _moved_positives(zone, xy[positive], cfg.positive_offset_m, seed, epoch)
    cand_row = np.where(positive, query, -1).astype(np.int64)
    return PairTable(
        query=query,
        label=positive.astype(np.int64),
        cand_row=cand_row,
        cand_xy_m=cand_xy,
        offset_m=(xy - cand_xy).astype(np.float32),
        kind=kind,
        hard_xy_m=None if mined is None else _draw_mined(zone, mined, query, positive, seed, epoch),
    )


def _moved_positives(zone: ZoneArrays, xy: np.ndarray, offset_m: float, seed: int, epoch: int) -> np.ndarray:
    """(n, 2) the positives' centres ``xy`` each moved by U(-offset_m, offset_m) per axis, kept
    inside the map; its own random stream, drawn for every positive."""
    shift = _rng(seed, epoch, 8).uniform(-offset_m, offset_m, (len(xy), 2))
    bx0, by0, bx1, by1 = centre_bounds(zone)
    return np.clip(xy + shift, (bx0, by0), (bx1, by1))


def _draw_mined(
    zone: ZoneArrays, mined: np.ndarray, query: np.ndarray, positive: np.ndarray, seed: int, epoch: int
) -> np.ndarray:
    """(N, 2) one of the K mined centres of each positive pair's query; NaN for negatives."""
    if mined.ndim != 3 or mined.shape[0] != len(zone) or mined.shape[2] != 2:
        raise DataError(
            f"zone {zone.zone!r}: mined negatives must be (L={len(zone)}, K, 2) centres, got {mined.shape}"
        )
    k = _rng(seed, epoch, 7).integers(0, mined.shape[1], len(query))
    out = np.full((len(query), 2), np.nan)
    out[positive] = mined[query[positive], k[positive]]
    return out


def orbital_square(zone: ZoneArrays, x_m: float, y_m: float, size_px: int) -> np.ndarray:
    """(size_px, size_px) uint8 square of the zone map centred on (x, y), ``zone.square_m`` wide."""
    crop = zone.orbital_geo.crop(zone.orbital_map, x_m, y_m, zone.square_m)
    if crop.shape[0] != size_px or crop.shape[1] != size_px:
        crop = cv2.resize(crop, (size_px, size_px), interpolation=cv2.INTER_AREA)
    return crop


# ----------------------------------------------------------------------------- v1


def nearest_locations(xy_m: np.ndarray, points: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """(n,) int64 row of the location in ``xy_m`` (L, 2) nearest to each of ``points`` (n, 2)."""
    out = np.empty(len(points), dtype=np.int64)
    for s in range(0, len(points), chunk):
        p = points[s : s + chunk]
        d2 = ((p[:, None, :] - xy_m[None, :, :]) ** 2).sum(axis=2)  # (chunk, L)
        out[s : s + chunk] = d2.argmin(axis=1)
    return out


def _warn_if_headings_differ(zone: ZoneArrays, tolerance_rad: float = np.radians(1.0)) -> None:
    """v1 pairs the rover's views with twin views rendered at *another* location with that
    location's heading; they only look the same way when the dataset's headings agree."""
    yaw = np.asarray(zone.yaw_rad, dtype=np.float64)
    if len(yaw) and np.abs(np.angle(np.exp(1j * (yaw - yaw[0])))).max() > tolerance_rad:
        warnings.warn(
            f"zone {zone.zone!r}: rover headings vary across locations, so v1 candidate views look in "
            "other directions than the rover's; generate v1 data with a fixed heading (random_yaw=false)",
            stacklevel=3,
        )


def _far_locations(zone: ZoneArrays, xy: np.ndarray, min_m: float, rng: np.random.Generator) -> np.ndarray:
    """(n,) int64 a random location at least ``min_m`` from each of ``xy`` (n, 2)."""
    out = np.empty(len(xy), dtype=np.int64)
    todo = np.arange(len(xy))
    for _ in range(1000):
        if len(todo) == 0:
            return out
        r = rng.integers(0, len(zone), len(todo))
        ok = np.linalg.norm(zone.xy_m[r] - xy[todo], axis=1) >= min_m
        out[todo[ok]] = r[ok]
        todo = todo[~ok]
    raise DataError(
        f"zone {zone.zone!r} has no location {min_m:g} m from some queries; lower data.pairs.v1_far_min_m"
    )


def sample_pairs_v1_rendered(zone: ZoneArrays, cfg: PairConfig, seed: int, epoch: int = 0) -> PairTable:
    """v1 pairs from the zone's twin renders at offsets (``zone.twin_offsets``, thesis fig. 4.15).

    Each query gets one of its own K renders, drawn uniformly (Gaussian matches and 10-30 m
    near misses, in the proportions of ``data.twin_offsets``), or with probability
    ``v1_far_fraction`` the twin view of another location at least ``v1_far_min_m`` away.
    """
    rng = _rng(seed, epoch, 2)
    offs = zone.twin_offsets
    query = _queries(zone, cfg)
    n = len(query)
    xy = zone.xy_m[query].astype(np.float64)
    far = rng.random(n) < cfg.v1_far_fraction
    cand_row = query.copy()
    cand_k = rng.integers(0, offs.offset_m.shape[1], n).astype(np.int64)
    cand_xy = xy + offs.offset_m[query, cand_k].astype(np.float64)
    if far.any():
        cand_row[far] = _far_locations(zone, xy[far], cfg.v1_far_min_m, rng)
        cand_k[far] = -1
        cand_xy[far] = zone.xy_m[cand_row[far]]
    return _v1_table(query, xy, cand_row, cand_xy, np.where(far, KIND_FAR, KIND_RENDERED), cfg, cand_k)


def _v1_table(query, xy, cand_row, cand_xy, kind, cfg: PairConfig, cand_k=None) -> PairTable:
    """The v1 pair table: offset = rover - candidate, a match when closer than the match radius."""
    offset = xy - cand_xy
    return PairTable(
        query=query,
        label=(np.linalg.norm(offset, axis=1) < cfg.match_radius_m).astype(np.int64),
        cand_row=cand_row,
        cand_xy_m=cand_xy,
        offset_m=offset.astype(np.float32),
        kind=np.asarray(kind, np.int8),
        cand_k=cand_k,
    )


def sample_pairs_v1(zone: ZoneArrays, cfg: PairConfig, seed: int, epoch: int = 0) -> PairTable:
    """v1 pairs: the candidate is the location nearest to rover + a Gaussian or far offset.

    A zone with twin renders at offsets (``zone.twin_offsets``) draws from those instead.
    """
    _warn_if_headings_differ(zone)
    if zone.twin_offsets is not None:
        return sample_pairs_v1_rendered(zone, cfg, seed, epoch)
    rng = _rng(seed, epoch, 1)
    query = _queries(zone, cfg)
    n = len(query)
    xy = zone.xy_m[query].astype(np.float64)
    far = rng.random(n) < cfg.v1_far_fraction
    target = xy + rng.normal(0.0, cfg.v1_offset_sigma_m, (n, 2))
    if far.any():
        lo, hi = zone.xy_m.min(axis=0), zone.xy_m.max(axis=0)
        todo = np.flatnonzero(far)
        for _ in range(1000):
            if len(todo) == 0:
                break
            t = rng.uniform(lo, hi, (len(todo), 2))
            ok = np.linalg.norm(t - xy[todo], axis=1) >= cfg.v1_far_min_m
            target[todo[ok]] = t[ok]
            todo = todo[~ok]
        else:
            raise DataError(
                f"zone {zone.zone!r} is too small for far candidates at least {cfg.v1_far_min_m:g} m "
                f"away; lower data.pairs.v1_far_min_m"
            )
    cand_row = nearest_locations(zone.xy_m.astype(np.float64), target)
    cand_xy = zone.xy_m[cand_row].astype(np.float64)
    return _v1_table(query, xy, cand_row, cand_xy, np.where(far, KIND_FAR, KIND_GAUSSIAN), cfg)
