"""One torch ``Dataset`` for both models, a per-rank sharded sampler and a loader factory.

:class:`PairDataset` turns a :class:`~planet_nn.data.zone_arrays.ZoneArrays` and a pair table
(:mod:`planet_nn.data.pairs`) into the batch dict the models train on:

- ``"query"`` (C, H, W) float32 in [0, 1]: v0 the top-down reprojection (C = 1), v1 the 4
  rover views stacked (C = 4);
- ``"map"`` (C, H, W) float32 in [0, 1]: v0 an orbital square, v1 the twin-world views at
  the candidate location;
- ``"label"`` () int64, 1 = match; ``"offset_m"`` (2,) float32 rover - candidate, metres;
- ``"index"`` () int64 row of the pair in the epoch's table (for debugging and tests).

Images are resized to the model's ``image_hw`` with OpenCV (area filter when shrinking).
:class:`ShardSampler` is ``DistributedSampler``'s arithmetic (rank r takes every
``world_size``-th index of one seeded permutation per epoch) plus a start offset, so a
resumed run continues mid-epoch with exactly the batches an unstopped run would have seen.
:func:`synthetic_zone` builds a small in-memory zone with a real matching signal, for
tests, benchmarks and smoke runs without a generated dataset.
"""

from __future__ import annotations

import cv2
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, Sampler

from planet_nn.base.image_turn import rotated
from planet_nn.base.mapgeo import MapGeo
from planet_nn.base.sun_mirror import mirror
from planet_nn.data.augment import AugmentConfig, dihedral, draw_dihedral, photometric
from planet_nn.data.pairs import PairConfig, PairTable, orbital_square, sample_pairs
from planet_nn.data.zone_arrays import ZoneArrays


def resize_stack(images: np.ndarray, hw: tuple[int, int]) -> np.ndarray:
    """(C, h, w) or (h, w) uint8 (or float32) -> (C, H, W) of the same dtype, resized with OpenCV
    (the area filter when shrinking)."""
    if images.ndim == 2:
        images = images[None]
    h, w = hw
    if images.shape[1:] == (h, w):
        return images
    shrink = images.shape[1] >= h and images.shape[2] >= w
    interp = cv2.INTER_AREA if shrink else cv2.INTER_LINEAR
    return np.stack([cv2.resize(im, (w, h), interpolation=interp) for im in images])


def _to_float(images: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(images)).float().div_(255.0)


def crop_box(side_px: int, min_fraction: float, g: torch.Generator) -> tuple[int, int, int, int]:
    """(i0, i1, j0, j1) of a random square inside a ``side_px`` square, side >= min_fraction of it."""
    frac = min_fraction + (1.0 - min_fraction) * float(torch.rand((), generator=g))
    n = max(1, int(round(side_px * frac)))
    i0, j0 = (int(torch.randint(0, side_px - n + 1, (), generator=g)) for _ in range(2))
    return i0, i0 + n, j0, j0 + n


def sample_generator(seed: int, epoch: int, index: int, side: int) -> torch.Generator:
    """A generator seeded by (seed, epoch, index, side): the same in every worker and rank."""
    state = np.random.SeedSequence([int(seed), int(epoch), int(index), int(side)]).generate_state(1)
    return torch.Generator().manual_seed(int(state[0]))


class PairDataset(Dataset):
    """Pairs of one zone for ``mode`` "v0" (MatchNet) or "v1" (MatchOffsetNet)."""

    def __init__(
        self,
        zone: ZoneArrays,
        mode: str,
        pairs: PairConfig,
        image_hw: tuple[int, int],
        seed: int,
        augment: AugmentConfig | None = None,
        max_pairs: int | None = None,
        epoch: int = 0,
    ) -> None:
        if mode not in ("v0", "v1"):
            raise ValueError(f"mode must be 'v0' or 'v1', got {mode!r}")
        self.zone, self.mode, self.pairs_cfg = zone, mode, pairs
        self.image_hw = (int(image_hw[0]), int(image_hw[1]))
        self.seed, self.max_pairs = int(seed), max_pairs
        self.augment = augment if augment is not None and augment.enabled else None
        self.epoch = -1
        self.table: PairTable
        self.mined: np.ndarray | None = None
        self.set_epoch(epoch)

    def set_mined(self, mined: np.ndarray | None) -> None:
        """Give every positive pair one of these (L, K, 2) mined negatives (v0); drawn at the next
        :meth:`set_epoch`, so the table of an epoch is a function of the mined table too."""
        self.mined = mined
        self._table_epoch = -1

    def set_epoch(self, epoch: int) -> None:
        """Draw this epoch's pair table (once only when ``pairs.fixed``) and augmentation seeds."""
        table_epoch = 0 if self.pairs_cfg.fixed else epoch
        if self.epoch < 0 or table_epoch != self._table_epoch:
            table = sample_pairs(self.zone, self.mode, self.pairs_cfg, self.seed, table_epoch, self.mined)
            if self.max_pairs is not None:
                table = table.take(np.arange(min(self.max_pairs, len(table))))
            self.table, self._table_epoch = table, table_epoch
        self.epoch = epoch

    def __len__(self) -> int:
        return len(self.table)

    def images(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(C, H, W) uint8 query and map images of pair ``k``, before augmentation."""
        t, z = self.table, self.zone
        q = int(t.query[k])
        if self.mode == "v0":
            query = z.topdown[q]
            c = int(t.cand_row[k])
            if c >= 0 and not self.pairs_cfg.positive_from_map:
                cand = z.orbital[c]
            else:
                x, y = t.cand_xy_m[k]
                cand = orbital_square(z, float(x), float(y), z.topdown.shape[-1])
        elif t.cand_k is not None and t.cand_k[k] >= 0:  # a twin render at an offset, at model size
            query, cand = z.views[q], z.twin_offsets.views[int(t.cand_row[k]), int(t.cand_k[k])]
        else:
            query, cand = z.views[q], z.twin_views[int(t.cand_row[k])]
        if self.augment is not None and self.augment.paired_crop < 1.0 and self.mode == "v0":
            box = crop_box(
                query.shape[-1], self.augment.paired_crop, sample_generator(self.seed, self.epoch, k, 3)
            )
            query, cand = (
                query[..., box[0] : box[1], box[2] : box[3]],
                cand[..., box[0] : box[1], box[2] : box[3]],
            )
        return resize_stack(query, self.image_hw), resize_stack(cand, self.image_hw)

    def hard_image(self, k: int) -> np.ndarray | None:
        """(1, H, W) uint8 mined negative of pair ``k`` (zeros where it has none), or None
        when the table carries no mined negatives."""
        xy = self.table.hard_xy_m
        if xy is None:
            return None
        side = self.zone.topdown.shape[-1]
        if np.isnan(xy[k]).any():
            return np.zeros((1, *self.image_hw), np.uint8)
        hard = orbital_square(self.zone, float(xy[k, 0]), float(xy[k, 1]), side)
        if self.augment is not None and self.augment.paired_crop < 1.0:  # the pair's own crop box
            box = crop_box(side, self.augment.paired_crop, sample_generator(self.seed, self.epoch, k, 3))
            hard = hard[box[0] : box[1], box[2] : box[3]]
        return resize_stack(hard, self.image_hw)

    def __getitem__(self, k: int) -> dict[str, torch.Tensor]:
        query, cand = (_to_float(a) for a in self.images(k))
        hard_u8 = self.hard_image(k)
        hard = None if hard_u8 is None else _to_float(hard_u8)
        if self.augment is not None:
            query = photometric(query, self.augment, sample_generator(self.seed, self.epoch, k, 0))
            if self.augment.map_side:
                cand = photometric(cand, self.augment, sample_generator(self.seed, self.epoch, k, 1))
                if hard is not None:
                    hard = photometric(hard, self.augment, sample_generator(self.seed, self.epoch, k, 4))
            if self.augment.paired_dihedral and self.mode == "v0":
                # the mined negative turns with its pair: a negative in another orientation
                # would be easy for the wrong reason
                turn = draw_dihedral(sample_generator(self.seed, self.epoch, k, 2))
                query, cand = dihedral(query, turn), dihedral(cand, turn)
                hard = None if hard is None else dihedral(hard, turn)
            if self.augment.paired_mirror_deg is not None and self.mode == "v0":
                if float(torch.rand((), generator=sample_generator(self.seed, self.epoch, k, 5))) < 0.5:
                    az = self.augment.paired_mirror_deg  # the mined negative mirrors with its pair
                    query, cand = mirror(query, az), mirror(cand, az)
                    hard = None if hard is None else mirror(hard, az)
            if self.augment.paired_rotation_deg > 0.0 and self.mode == "v0":
                a = self.augment.paired_rotation_deg  # one angle for the pair and its mined negative
                u = float(torch.rand((), generator=sample_generator(self.seed, self.epoch, k, 6)))
                angle = a * (2.0 * u - 1.0)
                query, cand = rotated(query, angle), rotated(cand, angle)
                hard = None if hard is None else rotated(hard, angle)
        item = {
            "query": query,
            "map": cand,
            "label": torch.tensor(int(self.table.label[k]), dtype=torch.long),
            "offset_m": torch.from_numpy(self.table.offset_m[k].copy()),
            "index": torch.tensor(k, dtype=torch.long),
        }
        if hard is not None:
            item["hard_map"] = hard
            item["hard_valid"] = torch.tensor(not np.isnan(self.table.hard_xy_m[k]).any())
        return item


def part_seed(seed: int, part: int) -> int:
    """Seed of the ``part``-th world of a multi-world dataset (part 0 keeps ``seed``)."""
    return (
        int(seed)
        if part == 0
        else int(np.random.SeedSequence([int(seed), int(part), 31]).generate_state(1)[0])
    )


class ConcatPairDataset(Dataset):
    """The pairs of several zones (one per world) as one dataset.

    Each part draws its pairs, negatives included, inside its own world, so a negative is
    never "another world" (too easy); a batch mixes worlds. ``index`` is the global row.
    """

    def __init__(self, parts: list[PairDataset]) -> None:
        if not parts:
            raise ValueError("ConcatPairDataset needs at least one part")
        self.parts = parts
        self._offsets = np.zeros(len(parts) + 1, np.int64)
        self._count()

    def _count(self) -> None:
        self._offsets[1:] = np.cumsum([len(p) for p in self.parts])

    def set_epoch(self, epoch: int) -> None:
        for p in self.parts:
            p.set_epoch(epoch)
        self._count()

    def set_mined(self, mined: list[np.ndarray | None]) -> None:
        """One (L, K, 2) mined table per part (world), see :meth:`PairDataset.set_mined`."""
        if len(mined) != len(self.parts):
            raise ValueError(f"{len(mined)} mined tables for {len(self.parts)} worlds")
        for p, m in zip(self.parts, mined, strict=True):
            p.set_mined(m)

    def __len__(self) -> int:
        return int(self._offsets[-1])

    @property
    def offsets(self) -> np.ndarray:
        """(K + 1,) int64 first row of each part, then the total, for the current epoch."""
        return self._offsets

    def __getitem__(self, k: int) -> dict[str, torch.Tensor]:
        part = int(np.searchsorted(self._offsets, k, side="right")) - 1
        item = self.parts[part][k - int(self._offsets[part])]
        item["index"] = torch.tensor(k, dtype=torch.long)
        return item


def pair_dataset(
    zones: list[ZoneArrays],
    mode: str,
    pairs: PairConfig,
    image_hw: tuple[int, int],
    seed: int,
    augment: AugmentConfig | None = None,
    max_pairs: int | None = None,
) -> PairDataset | ConcatPairDataset:
    """One zone's PairDataset, or a ConcatPairDataset over several (``max_pairs`` split evenly)."""
    if len(zones) == 1:
        return PairDataset(zones[0], mode, pairs, image_hw, seed=seed, augment=augment, max_pairs=max_pairs)
    n = len(zones)
    shares = (
        [None] * n if max_pairs is None else [max(1, max_pairs // n + (i < max_pairs % n)) for i in range(n)]
    )
    return ConcatPairDataset(
        [
            PairDataset(z, mode, pairs, image_hw, seed=part_seed(seed, i), augment=augment, max_pairs=m)
            for i, (z, m) in enumerate(zip(zones, shares, strict=True))
        ]
    )


class ShardSampler(Sampler[int]):
    """``DistributedSampler`` arithmetic with an epoch seed and a start offset for resuming.

    Each epoch draws one permutation of ``n`` from ``(seed, epoch)``; with ``drop_last`` its
    tail is cut to a multiple of ``world_size``, otherwise padded by wrapping around; rank r
    takes positions ``r, r + world_size, ...`` and yields them from ``start``.
    """

    def __init__(
        self,
        n: int,
        *,
        rank: int = 0,
        world_size: int = 1,
        shuffle: bool = True,
        seed: int = 0,
        drop_last: bool = True,
    ) -> None:
        if not 0 <= rank < world_size:
            raise ValueError(f"rank {rank} is outside world size {world_size}")
        self.n, self.rank, self.world_size = n, rank, world_size
        self.shuffle, self.seed, self.drop_last = shuffle, seed, drop_last
        self.epoch, self.start = 0, 0

    def set_epoch(self, epoch: int, start: int = 0) -> None:
        """Use epoch ``epoch``'s permutation and skip this rank's first ``start`` samples."""
        self.epoch, self.start = epoch, start

    def shard(self) -> list[int]:
        if self.shuffle:
            g = torch.Generator().manual_seed(self.seed * 1_000_003 + self.epoch)
            order = torch.randperm(self.n, generator=g).tolist()
        else:
            order = list(range(self.n))
        if self.drop_last:
            order = order[: self.n - self.n % self.world_size]
        elif self.n % self.world_size:
            pad = self.world_size - self.n % self.world_size
            order += (order * (pad // max(len(order), 1) + 1))[:pad]
        return order[self.rank :: self.world_size]

    def __len__(self) -> int:
        per_rank = self.n // self.world_size if self.drop_last else -(-self.n // self.world_size)
        return max(per_rank - self.start, 0)

    def __iter__(self):
        return iter(self.shard()[self.start :])


class WorldBatchSampler(ShardSampler):
    """:class:`ShardSampler` whose every global batch comes from one part (world).

    Each epoch shuffles every part's rows from ``(seed, epoch)``, cuts them into global
    batches of ``chunk`` rows (a part's last incomplete batch is dropped), and shuffles the
    batches. Why: with a batch mixing worlds under different suns, InfoNCE's negatives can be
    told from the positive by their lighting alone, a shortcut that teaches nothing about
    terrain (README, "What training variety did"); within one world they share its sun.
    ``offsets()`` gives the parts' row offsets (K + 1,) for the current epoch.
    """

    def __init__(self, offsets, chunk: int, *, rank: int = 0, world_size: int = 1, seed: int = 0) -> None:
        self.offsets, self.chunk = offsets, int(chunk)
        super().__init__(int(offsets()[-1]), rank=rank, world_size=world_size, shuffle=True, seed=seed)

    def _order(self) -> list[int]:
        g = torch.Generator().manual_seed(self.seed * 1_000_003 + self.epoch)
        bounds = self.offsets()
        batches = []
        for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
            rows = (int(lo) + torch.randperm(int(hi - lo), generator=g)).tolist()
            batches += [rows[i : i + self.chunk] for i in range(0, len(rows) - self.chunk + 1, self.chunk)]
        return [i for b in torch.randperm(len(batches), generator=g).tolist() for i in batches[b]]

    def shard(self) -> list[int]:
        return self._order()[self.rank :: self.world_size]

    def __len__(self) -> int:
        bounds = self.offsets()
        full = sum(int(hi - lo) // self.chunk for lo, hi in zip(bounds[:-1], bounds[1:], strict=True))
        return max(full * self.chunk // self.world_size - self.start, 0)


def make_loader(
    dataset: PairDataset | ConcatPairDataset,
    batch_size: int,
    *,
    shuffle: bool,
    seed: int,
    rank: int = 0,
    world_size: int = 1,
    num_workers: int = 0,
    drop_last: bool = True,
    world_batches: bool = False,
) -> DataLoader:
    """A DataLoader over this rank's shard; call :func:`set_loader_epoch` before each epoch.

    ``batch_size`` is per rank (global batch = batch_size x world_size). The loader has its
    own generator, so iterating it never draws from torch's global random state.
    ``world_batches`` (a shuffled multi-world dataset): every global batch from one world.
    """
    if world_batches and shuffle and isinstance(dataset, ConcatPairDataset):
        sampler: ShardSampler = WorldBatchSampler(
            lambda: dataset.offsets, batch_size * world_size, rank=rank, world_size=world_size, seed=seed
        )
    else:
        sampler = ShardSampler(
            len(dataset), rank=rank, world_size=world_size, shuffle=shuffle, seed=seed, drop_last=drop_last
        )
    return DataLoader(
        dataset,
        batch_size=batch_size,
        sampler=sampler,
        num_workers=num_workers,
        drop_last=drop_last,
        generator=torch.Generator().manual_seed(seed),
        persistent_workers=False,
    )


def set_loader_epoch(loader: DataLoader, epoch: int, start_batch: int = 0) -> None:
    """Point the loader's dataset and sampler at ``epoch``, skipping ``start_batch`` batches."""
    loader.dataset.set_epoch(epoch)
    loader.sampler.n = len(loader.dataset)
    loader.sampler.set_epoch(epoch, start=start_batch * loader.batch_size)


# ----------------------------------------------------------------------------- synthetic data


def _texture(h: int, w: int, rng: np.random.Generator) -> np.ndarray:
    """(h, w) float32 multi-octave noise with dark/bright discs: a stand-in orbital map."""
    out = np.zeros((h, w), np.float32)
    for cells, weight in ((4, 1.0), (12, 0.6), (40, 0.4), (120, 0.25)):
        small = rng.standard_normal((cells, max(2, cells * w // h))).astype(np.float32)
        out += weight * cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
    for _ in range(int(h * w / 400)):
        i, j, r = rng.integers(0, h), rng.integers(0, w), int(rng.integers(2, 10))
        cv2.circle(out, (int(j), int(i)), r, float(rng.choice([-2.0, 2.0])), -1)
    out = (out - out.min()) / (out.max() - out.min() + 1e-6)
    return out


def synthetic_zone(
    name: str = "train",
    n_locations: int = 64,
    square_px: int = 64,
    view_hw: tuple[int, int] = (36, 64),
    zone_size_m: float = 150.0,
    square_m: float = 50.0,
    seed: int = 0,
) -> ZoneArrays:
    """A small zone of random texture whose pairs carry a real matching signal.

    The orbital map is multi-octave noise with discs; ``orbital`` is its square at each
    location, ``topdown`` a noisy, blurred, re-gained copy with the unseen centre black;
    ``views`` / ``twin_views`` are the 4 quarter-squares ahead of the rover (north, east,
    south, west), the twin ones cut from a blurred map as a twin world would be.
    """
    rng = np.random.default_rng(np.random.SeedSequence([seed, 77]))
    res_m = square_m / square_px
    extent_m = zone_size_m + 2 * square_m
    size_px = int(round(extent_m / res_m))
    geo = MapGeo(x_min_m=0.0, y_max_m=extent_m, res_m=res_m, width_px=size_px, height_px=size_px)
    tex = _texture(size_px, size_px, rng)
    orbital_map = (tex * 255).astype(np.uint8)
    twin_map = (cv2.GaussianBlur(tex, (0, 0), 1.5) * 255).astype(np.uint8)
    xy = rng.uniform(square_m, square_m + zone_size_m, (n_locations, 2))
    hv, wv = view_hw
    orbital, topdown, views, twin = [], [], [], []
    hole = square_px // 6
    for x, y in xy:
        o = geo.crop(orbital_map, x, y, square_m)
        orbital.append(o)
        t = cv2.GaussianBlur(o.astype(np.float32), (0, 0), 0.8) * rng.uniform(0.8, 1.2)
        t = np.clip(t + rng.normal(0, 12, t.shape), 1, 255).astype(np.uint8)
        c = square_px // 2
        t[c - hole : c + hole, c - hole : c + hole] = 0
        topdown.append(t)
        v, tw = [], []
        for dx, dy in ((0, 1), (1, 0), (0, -1), (-1, 0)):  # front (north), right, rear, left
            cx, cy = x + dx * square_m / 4, y + dy * square_m / 4
            src = geo.crop(orbital_map, cx, cy, square_m / 2)
            v.append(cv2.resize(src, (wv, hv), interpolation=cv2.INTER_AREA))
            tw.append(
                cv2.resize(geo.crop(twin_map, cx, cy, square_m / 2), (wv, hv), interpolation=cv2.INTER_AREA)
            )
        views.append(np.clip(np.stack(v) + rng.normal(0, 8, (4, hv, wv)), 1, 255).astype(np.uint8))
        twin.append(np.stack(tw))
    n = n_locations
    return ZoneArrays(
        zone=name,
        index=np.arange(n, dtype=np.int64),
        xy_m=xy,
        z_m=np.zeros(n),
        yaw_rad=np.zeros(n),
        views=np.stack(views),
        topdown=np.stack(topdown),
        orbital=np.stack(orbital),
        twin_views=np.stack(twin),
        orbital_map=orbital_map,
        orbital_geo=geo,
        square_m=square_m,
    )
