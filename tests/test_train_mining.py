"""Hard negatives mined from the zone map: the tables, the pairs that carry them, the loss, the loop."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import torch
import torch.nn.functional as F
from test_train_loop import tiny_cfg

from planet_nn.config import from_dict, to_dict
from planet_nn.data.datasets import PairDataset, resize_stack, synthetic_zone
from planet_nn.data.pairs import PairConfig, centre_bounds, orbital_square, sample_pairs
from planet_nn.errors import ConfigError, DataError
from planet_nn.models.checkpoint import load_checkpoint
from planet_nn.models.config import PRESETS
from planet_nn.models.losses import info_nce_loss
from planet_nn.models.modes import eval_mode
from planet_nn.models.registry import build_model
from planet_nn.train.config import HardNegativeConfig, RunConfig
from planet_nn.train.loop import train
from planet_nn.train.metrics_log import read_jsonl
from planet_nn.train.mining import HardNegativeMiner, mine_zone, window_centres

pytestmark = pytest.mark.usefixtures("one_torch_thread")

CONTRASTIVE = {**PRESETS["v0_tiny"], "objective": "contrastive", "pool_grid": 2}


@pytest.fixture(scope="module")
def zone():
    return synthetic_zone("train", n_locations=24, seed=4)


def run_cfg(**data) -> RunConfig:
    """The loop tests' tiny run, contrastive, with ``data`` added."""
    cfg = to_dict(tiny_cfg())
    cfg["model"] = CONTRASTIVE
    cfg["data"].update(data)
    return from_dict(RunConfig, cfg)


class TestPairs:
    def test_positives_carry_one_of_their_querys_mined_centres(self, zone):
        cfg = PairConfig(pairs_per_location=4)
        rng = np.random.default_rng(0)
        mined = rng.uniform(0, 250, (len(zone), 3, 2))
        plain = sample_pairs(zone, "v0", cfg, seed=2, epoch=1)
        t = sample_pairs(zone, "v0", cfg, seed=2, epoch=1, mined=mined)
        for f in ("query", "label", "cand_row", "cand_xy_m", "kind"):  # the rest is unchanged
            assert np.array_equal(getattr(plain, f), getattr(t, f))
        assert plain.hard_xy_m is None
        pos = t.label == 1
        assert np.isnan(t.hard_xy_m[~pos]).all() and not np.isnan(t.hard_xy_m[pos]).any()
        for q, xy in zip(t.query[pos], t.hard_xy_m[pos], strict=True):
            assert any(np.array_equal(xy, m) for m in mined[q])
        # all K are used over the table, not always the first
        pairs = zip(t.query[pos], t.hard_xy_m[pos], strict=True)
        first = np.array([np.array_equal(xy, mined[q, 0]) for q, xy in pairs])
        assert 0.1 < first.mean() < 0.7

    def test_a_table_of_another_zone_is_refused(self, zone):
        with pytest.raises(DataError, match="mined negatives must be"):
            sample_pairs(zone, "v0", PairConfig(), seed=0, mined=np.zeros((len(zone) + 1, 2, 2)))
        with pytest.raises(ValueError, match="v0 pairs only"):
            sample_pairs(zone, "v1", PairConfig(), seed=0, mined=np.zeros((len(zone), 2, 2)))

    def test_dataset_items_hold_the_mined_square_and_its_validity(self, zone):
        ds = PairDataset(zone, "v0", PairConfig(pairs_per_location=2), (64, 64), seed=0)
        assert "hard_map" not in ds[0]
        mined = np.tile(np.array([[[30.0, 40.0]], [[np.nan, np.nan]]]), (len(zone) // 2, 1, 1))
        ds.set_mined(mined)
        ds.set_epoch(0)
        side = zone.topdown.shape[-1]
        seen = set()
        for k in range(len(ds)):
            item = ds[k]
            q, label = int(ds.table.query[k]), int(ds.table.label[k])
            valid = bool(item["hard_valid"])
            assert valid == (label == 1 and q % 2 == 0)
            want = resize_stack(orbital_square(zone, 30.0, 40.0, side), (64, 64)) if valid else None
            if valid:
                np.testing.assert_allclose(item["hard_map"].numpy(), want / 255.0, atol=1e-6)
            else:
                assert float(item["hard_map"].abs().max()) == 0.0
            seen.add(valid)
        assert seen == {True, False}


class TestMining:
    def test_mined_windows_are_the_best_scoring_far_ones(self, zone):
        torch.manual_seed(0)
        model = build_model(run_cfg().model)
        cfg = HardNegativeConfig(grid_m=10.0, top_k=5)
        with eval_mode(model):
            mined, rank = mine_zone(model, zone, cfg, (64, 64), torch.device("cpu"), progress=False)
            centres = window_centres(zone, cfg.grid_m)
            side = zone.topdown.shape[-1]

            def embed_map(xy):
                crops = np.stack([orbital_square(zone, float(x), float(y), side) for x, y in xy])
                x = torch.from_numpy(resize_stack(crops, (64, 64))).float()[:, None] / 255.0
                return model.map_embedding(model.encode_map(x))

            with torch.no_grad():
                e_win = embed_map(centres)
                for q in (0, 7, 23):
                    x = torch.from_numpy(resize_stack(zone.topdown[q], (64, 64))).float()[None] / 255.0
                    e_q = model.query_embedding(model.encode_query(x))[0]
                    s = (e_win @ e_q).numpy()
                    far = np.abs(centres - zone.xy_m[q]).max(axis=1) >= zone.square_m
                    best = np.sort(s[far])[::-1][:5]
                    got = [s[np.flatnonzero((centres == m).all(axis=1))[0]] for m in mined[q]]
                    np.testing.assert_allclose(sorted(got, reverse=True), best, rtol=1e-4, atol=1e-5)
                    truth = float(embed_map(zone.xy_m[q : q + 1])[0] @ e_q)
                    assert rank[q] == pytest.approx(100.0 * (s[far] > truth).sum() / far.sum(), abs=0.5)
        cheb = np.abs(mined - zone.xy_m[:, None, :]).max(axis=2)
        assert cheb.min() >= zone.square_m  # never overlapping the location's square
        x0, y0, x1, y1 = centre_bounds(zone)
        assert mined[..., 0].min() >= x0 and mined[..., 0].max() <= x1 + 1e-6
        assert mined[..., 1].min() >= y0 and mined[..., 1].max() <= y1 + 1e-6
        assert ((0 <= rank) & (rank <= 100)).all()

    def test_due_on_start_then_every_n_epochs_once(self, zone):
        miner = HardNegativeMiner(HardNegativeConfig(start_epoch=1, every_epochs=2), [zone], (64, 64), "cpu")
        assert [e for e in range(7) if miner.due(e)] == [1, 3, 5]
        miner.epoch = 3
        assert not miner.due(3) and miner.due(5)


class TestLoss:
    def test_extra_negatives_join_every_positive_row(self):
        torch.manual_seed(0)
        q, m, h = (F.normalize(torch.randn(n, 8), dim=1) for n in (4, 4, 3))
        label = torch.tensor([1, 0, 1, 1])
        loss, _ = info_nce_loss(q, m, label, 0.1, h)
        logits = q @ torch.cat([m, h]).T / 0.1
        want = F.cross_entropy(logits[[0, 2, 3]], torch.tensor([0, 2, 3]))
        assert float(loss) == pytest.approx(float(want), rel=1e-6)
        # a mined negative identical to a query's positive makes that query's row harder
        harder, _ = info_nce_loss(q, m, label, 0.1, m[:1])
        plain, _ = info_nce_loss(q, m, label, 0.1)
        assert float(harder) > float(plain)

    def test_hard_maps_need_a_contrastive_model(self):
        model = build_model(from_dict(RunConfig, {"model": PRESETS["v0_tiny"]}).model)
        x = torch.rand(2, 1, 64, 64)
        with pytest.raises(Exception, match="contrastive"):
            model(x, x, x)
        with pytest.raises(ConfigError, match="contrastive"):
            from_dict(RunConfig, {"model": PRESETS["v0_tiny"], "data": {"hard_negatives": {}}})


def test_training_mines_logs_and_resumes_exactly(tmp_path):
    zones = synthetic_zone("train", n_locations=32, seed=0), synthetic_zone("val", n_locations=16, seed=1)
    cfg = run_cfg(hard_negatives={"start_epoch": 1, "grid_m": 10.0, "top_k": 4})
    train(cfg, tmp_path / "full", zones=zones)
    records = read_jsonl(tmp_path / "full" / "metrics.jsonl")
    mines = [r for r in records if r["split"] == "mine"]
    assert [r["epoch"] for r in mines] == [1.0, 2.0]  # 4 steps per epoch, 10 steps
    assert all(0.0 <= r["mine_rank_pct"] <= 100.0 for r in mines)
    # the curves gain a third panel, the training zone's rank of the truth per round
    assert cv2.imread(str(tmp_path / "full" / "curves.png")).shape[1] == 1500
    state = load_checkpoint(tmp_path / "full" / "last.pt")["mined"]
    assert state["epoch"] == 2 and tuple(state["tables"][0].shape) == (32, 4, 2)

    train(cfg, tmp_path / "split", zones=zones, stop_at_step=6)  # mid-epoch, after a mining round
    train(cfg, tmp_path / "split", resume=True, zones=zones)

    def losses(run):
        return [(r["step"], r["loss"]) for r in read_jsonl(run / "metrics.jsonl") if r["split"] == "train"]

    assert losses(tmp_path / "full") == losses(tmp_path / "split")
    a = load_checkpoint(tmp_path / "full" / "last.pt")["model"]
    b = load_checkpoint(tmp_path / "split" / "last.pt")["model"]
    assert all(torch.equal(a[k], b[k]) for k in a)
