"""PairDataset (both models), seeded kornia augmentation, the per-rank sampler and the loader."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
import torch

from planet_nn.data.augment import AugmentConfig, dihedral, photometric
from planet_nn.data.datasets import PairDataset, ShardSampler, make_loader, set_loader_epoch, synthetic_zone
from planet_nn.data.pairs import PairConfig, orbital_square

pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def zone():
    return synthetic_zone("train", n_locations=40, square_px=64, view_hw=(36, 64), seed=1)


class TestPairDataset:
    def test_v0_batch_dict(self, zone):
        ds = PairDataset(zone, "v0", PairConfig(), (48, 48), seed=0)
        item = ds[3]
        assert item["query"].shape == (1, 48, 48) and item["map"].shape == (1, 48, 48)
        assert item["query"].dtype == torch.float32 and 0 <= item["query"].min() and item["query"].max() <= 1
        assert item["label"].dtype == torch.long and item["label"].shape == ()
        assert item["offset_m"].shape == (2,) and item["offset_m"].dtype == torch.float32

    def test_v0_positive_is_the_query_square_negative_is_elsewhere(self, zone):
        ds = PairDataset(zone, "v0", PairConfig(), (64, 64), seed=0)
        t = ds.table
        k_pos = int(np.flatnonzero(t.label == 1)[0])
        k_neg = int(np.flatnonzero(t.label == 0)[0])
        q = t.query[k_pos]
        assert np.array_equal(ds.images(k_pos)[1][0], zone.orbital[q])
        assert np.array_equal(ds.images(k_pos)[0][0], zone.topdown[q])
        x, y = t.cand_xy_m[k_neg]
        assert np.array_equal(ds.images(k_neg)[1][0], orbital_square(zone, x, y, 64))

    def test_v1_batch_dict(self, zone):
        ds = PairDataset(zone, "v1", PairConfig(), (36, 64), seed=0)
        item = ds[0]
        assert item["query"].shape == (4, 36, 64) and item["map"].shape == (4, 36, 64)
        k = 5
        np.testing.assert_allclose(item["offset_m"].numpy(), ds.table.offset_m[0])
        assert np.array_equal(ds.images(k)[1], zone.twin_views[ds.table.cand_row[k]])

    def test_epoch_redraws_pairs_unless_fixed(self, zone):
        ds = PairDataset(zone, "v0", PairConfig(), (64, 64), seed=0)
        a = ds.table.cand_xy_m.copy()
        ds.set_epoch(1)
        assert not np.array_equal(a, ds.table.cand_xy_m)
        fixed = PairDataset(zone, "v0", PairConfig(fixed=True), (64, 64), seed=0)
        b = fixed.table.cand_xy_m.copy()
        fixed.set_epoch(4)
        assert np.array_equal(b, fixed.table.cand_xy_m)

    def test_augmentation_seeded_by_epoch_and_index(self, zone):
        ds = PairDataset(zone, "v0", PairConfig(fixed=True), (64, 64), seed=0, augment=AugmentConfig())
        plain = PairDataset(zone, "v0", PairConfig(fixed=True), (64, 64), seed=0)
        a, b = ds[2]["query"], ds[2]["query"]
        assert torch.equal(a, b)
        assert not torch.equal(a, plain[2]["query"])
        ds.set_epoch(1)
        assert not torch.equal(a, ds[2]["query"])


class TestAugment:
    def test_black_stays_black_and_range_kept(self):
        g = torch.Generator().manual_seed(0)
        x = torch.rand(4, 32, 32) * 0.8 + 0.1
        x[:, 10:20, 10:20] = 0
        y = photometric(x, AugmentConfig(brightness=0.3, noise_std=0.1, blur_probability=1.0), g)
        assert y.shape == x.shape and torch.all(y[:, 10:20, 10:20] == 0)
        assert 0 <= y.min() and y.max() <= 1 and not torch.allclose(x, y)

    def test_no_geometric_change(self):
        # an edge stays where it was: photometric only (heading is known, no rotations)
        x = torch.zeros(1, 32, 32) + 0.2
        x[:, :, 16:] = 0.8
        y = photometric(
            x, AugmentConfig(blur_probability=0.0, noise_std=0.0), torch.Generator().manual_seed(1)
        )
        assert float(y[:, :, :16].mean()) < float(y[:, :, 16:].mean())


class TestSampler:
    def test_ranks_partition_the_one_process_batches(self):
        n, world, per_rank = 50, 2, 4
        single = ShardSampler(n, seed=3)
        single.set_epoch(2)
        one = single.shard()
        shards = []
        for r in range(world):
            s = ShardSampler(n, rank=r, world_size=world, seed=3)
            s.set_epoch(2)
            shards.append(s.shard())
        assert sorted(shards[0] + shards[1]) == sorted(one)
        # global batch k of the 1-process run, split strided, is rank r's batch k
        for k in range(len(shards[0]) // per_rank):
            glob = one[k * per_rank * world : (k + 1) * per_rank * world]
            for r in range(world):
                assert shards[r][k * per_rank : (k + 1) * per_rank] == glob[r::world]

    def test_start_offset_and_epoch_seed(self):
        s = ShardSampler(20, seed=0)
        s.set_epoch(1)
        full = list(s)
        s.set_epoch(1, start=6)
        assert list(s) == full[6:] and len(s) == 14
        s.set_epoch(2)
        assert list(s) != full

    def test_loader_resumes_mid_epoch(self, zone):
        ds = PairDataset(zone, "v0", PairConfig(), (32, 32), seed=0, augment=AugmentConfig())
        loader = make_loader(ds, 8, shuffle=True, seed=0)
        set_loader_epoch(loader, 1)
        full = [b["query"] for b in loader]
        set_loader_epoch(loader, 1, start_batch=2)
        rest = [b["query"] for b in loader]
        assert len(rest) == len(full) - 2
        assert all(torch.equal(a, b) for a, b in zip(full[2:], rest, strict=True))

    def test_worker_processes_give_the_same_batches(self, zone):
        ds = PairDataset(zone, "v0", PairConfig(), (32, 32), seed=0, augment=AugmentConfig())
        batches = []
        for workers in (0, 2):
            loader = make_loader(ds, 8, shuffle=True, seed=0, num_workers=workers)
            set_loader_epoch(loader, 3)
            batches.append([b["query"] for b in loader])
        assert all(torch.equal(a, b) for a, b in zip(*batches, strict=True))

    def test_loader_does_not_touch_global_rng(self, zone):
        ds = PairDataset(zone, "v0", PairConfig(), (32, 32), seed=0)
        loader = make_loader(ds, 8, shuffle=True, seed=0)
        torch.manual_seed(123)
        before = torch.get_rng_state()
        for _ in loader:
            pass
        assert torch.equal(before, torch.get_rng_state())


def test_paired_dihedral_turns_both_sides_of_a_pair_alike():
    zone = synthetic_zone("train", n_locations=16, square_px=32, seed=3)
    plain = AugmentConfig(brightness=0, contrast=0, gamma=0, blur_probability=0, noise_std=0)
    turned = dataclasses.replace(plain, paired_dihedral=True)
    a = PairDataset(zone, "v0", PairConfig(), (32, 32), seed=0, augment=plain)
    b = PairDataset(zone, "v0", PairConfig(), (32, 32), seed=0, augment=turned)
    seen = set()
    for k in range(len(a)):
        ra, rb = a[k], b[k]
        turns = [t for t in range(8) if torch.equal(dihedral(ra["query"], t), rb["query"])]
        assert turns and torch.equal(dihedral(ra["map"], turns[0]), rb["map"]), k
        seen.add(turns[0])
    assert len(seen) >= 4  # the 8 symmetries are drawn, not one
    # the group: 4 quarter turns are the identity, a mirror twice is the identity
    x = torch.arange(9.0).reshape(1, 3, 3)
    assert torch.equal(dihedral(dihedral(x, 1), 3), x) and torch.equal(dihedral(dihedral(x, 4), 4), x)
    assert len({tuple(dihedral(x, t).flatten().tolist()) for t in range(8)}) == 8


def test_paired_crop_cuts_the_same_square_from_both_sides():
    from planet_nn.data.datasets import crop_box, sample_generator

    zone = synthetic_zone("train", n_locations=8, square_px=64, seed=4)
    cfg = AugmentConfig(brightness=0, contrast=0, gamma=0, blur_probability=0, noise_std=0, paired_crop=0.75)
    ds = PairDataset(zone, "v0", PairConfig(), (64, 64), seed=0, augment=cfg)
    sizes = set()
    for k in range(len(ds)):
        i0, i1, j0, j1 = crop_box(64, 0.75, sample_generator(0, 0, k, 3))
        assert 48 <= i1 - i0 <= 64 and i1 <= 64 and j1 <= 64 and i1 - i0 == j1 - j0
        sizes.add(i1 - i0)
        q, m = ds.images(k)
        q_raw = zone.topdown[int(ds.table.query[k])]
        x, y = ds.table.cand_xy_m[k]
        m_raw = orbital_square(zone, float(x), float(y), 64)
        np.testing.assert_array_equal(
            q[0],
            cv2.resize(q_raw[i0:i1, j0:j1], (64, 64), interpolation=cv2.INTER_LINEAR)
            if i1 - i0 < 64
            else q_raw,
        )
        np.testing.assert_array_equal(
            m[0],
            cv2.resize(m_raw[i0:i1, j0:j1], (64, 64), interpolation=cv2.INTER_LINEAR)
            if i1 - i0 < 64
            else m_raw,
        )
    assert len(sizes) > 1


def test_world_batches_keep_every_global_batch_inside_one_world():
    from planet_nn.data.datasets import WorldBatchSampler

    offsets = np.array([0, 10, 25, 27])  # three worlds of 10, 15 and 2 rows
    s = WorldBatchSampler(lambda: offsets, 4, seed=3)
    order = s.shard()
    assert len(order) == len(s) == (2 + 3 + 0) * 4  # partial batches (and the 2-row world) dropped
    world = np.searchsorted(offsets, order, side="right") - 1
    assert all(len(set(world[i : i + 4])) == 1 for i in range(0, len(order), 4))
    assert len(set(order)) == len(order)
    assert set(world) == {0, 1}
    s.set_epoch(1)
    assert s.shard() != order  # another epoch, other batches
    s.set_epoch(0)
    assert s.shard() == order  # a pure function of (seed, epoch): resume gives the same batches
    ranks = [WorldBatchSampler(lambda: offsets, 4, rank=r, world_size=2, seed=3) for r in (0, 1)]
    merged = [i for pair in zip(ranks[0].shard(), ranks[1].shard(), strict=True) for i in pair]
    assert merged == order and len(ranks[0]) == len(order) // 2
