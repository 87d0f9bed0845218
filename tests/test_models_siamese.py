"""MatchNet / MatchOffsetNet: forward, gradients, batching, factorised score, bad input."""

from __future__ import annotations

import pytest
import torch

from planet_nn.errors import ConfigError, DataError, InputError
from planet_nn.models.config import ModelConfig, preset
from planet_nn.models.registry import MODEL_BUILDERS, build_model
from planet_nn.models.weights import load_state_dict_checked

# every registered model x both objectives x global / 2 x 2 grid pooling, at tiny sizes
CASES = [
    (name, objective, pool_grid)
    for name in sorted(MODEL_BUILDERS)
    for objective in ("classifier", "contrastive")
    for pool_grid in (1, 2)
]


def tiny_config(name: str, objective: str = "classifier", **kw) -> ModelConfig:
    base = "v0_tiny" if name == "matchnet" else "v1_tiny"
    kw.setdefault("input_hw", [32, 32] if name == "matchnet" else [32, 48])  # smallest sizes: fast
    return preset(base, objective=objective, **kw)


def tiny_batch(cfg: ModelConfig, b: int = 4, seed: int = 0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    h, w = cfg.input_hw
    return {
        "query": torch.rand(b, cfg.in_channels, h, w, generator=g),
        "map": torch.rand(b, cfg.in_channels, h, w, generator=g),
        "label": torch.tensor([1, 0] * (b // 2)),
        "offset_m": torch.randn(b, 2, generator=g) * 3,
    }


@pytest.mark.parametrize(("name", "objective", "pool_grid"), CASES)
class TestEveryModel:
    def test_forward_finite_and_shapes(self, name, objective, pool_grid):
        cfg = tiny_config(name, objective, pool_grid=pool_grid)
        torch.manual_seed(0)
        model = build_model(cfg)
        batch = tiny_batch(cfg)
        out = model(batch["query"], batch["map"])
        key = "logits" if objective == "classifier" else "score"
        assert out[key].shape == ((4, 2) if key == "logits" else (4,))
        assert ("offset" in out) == (name == "matchoffsetnet")
        if "offset" in out:
            assert out["offset"].shape == (4, 2)
        for v in out.values():
            assert torch.isfinite(v).all()
        assert model.match_score(out).shape == (4,)

    def test_every_parameter_gets_a_gradient(self, name, objective, pool_grid):
        cfg = tiny_config(name, objective, pool_grid=pool_grid)
        torch.manual_seed(0)
        model = build_model(cfg).train()
        batch = tiny_batch(cfg)
        loss, metrics = model.loss(model(batch["query"], batch["map"]), batch)
        assert torch.isfinite(loss) and metrics["loss"] == pytest.approx(float(loss.detach()))
        loss.backward()
        no_grad = [n for n, p in model.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0]
        assert no_grad == []

    def test_batch_of_4_equals_4_singles(self, name, objective, pool_grid):
        cfg = tiny_config(name, objective, pool_grid=pool_grid)
        torch.manual_seed(0)
        model = build_model(cfg).eval()
        batch = tiny_batch(cfg)
        with torch.no_grad():
            full = model(batch["query"], batch["map"])
            singles = [model(batch["query"][i : i + 1], batch["map"][i : i + 1]) for i in range(4)]
        for key, value in full.items():
            stacked = torch.cat([s[key] for s in singles])
            torch.testing.assert_close(value, stacked, rtol=1e-4, atol=1e-5)

    def test_factorised_score_equals_plain_forward(self, name, objective, pool_grid):
        cfg = tiny_config(name, objective, pool_grid=pool_grid)
        torch.manual_seed(0)
        model = build_model(cfg).eval()
        batch = tiny_batch(cfg, b=6)
        with torch.no_grad():
            query = batch["query"][:1]
            plain = model(query.expand(6, -1, -1, -1), batch["map"])
            f_q = model.encode_query(query)
            p_m = model.project_map(model.encode_map(batch["map"]))
            assert p_m.shape == (6, model.projected_dim)
            torch.testing.assert_close(
                model.score_projected(f_q, p_m), model.match_score(plain), rtol=1e-4, atol=1e-5
            )
            torch.testing.assert_close(
                model.score_projected(f_q[0], p_m), model.match_score(plain), rtol=1e-4, atol=1e-5
            )
            if model.has_offset:
                torch.testing.assert_close(
                    model.offset_projected(f_q, p_m), plain["offset"], rtol=1e-4, atol=1e-5
                )
            else:
                with pytest.raises(InputError, match="no offset"):
                    model.offset_projected(f_q, p_m)


def test_score_projected_chunks_match_one_shot(monkeypatch):
    import planet_nn.models.siamese as siamese

    cfg = tiny_config("matchnet")
    torch.manual_seed(0)
    model = build_model(cfg).eval()
    f_q, p_m = torch.randn(1, model.query_dim), torch.randn(10, model.projected_dim)
    with torch.no_grad():
        one = model.score_projected(f_q, p_m)
        monkeypatch.setattr(siamese, "SCORE_CHUNK_ROWS", 3)
        chunked = model.score_projected(f_q, p_m)
    torch.testing.assert_close(one, chunked)


def test_shared_towers_have_one_backbone_and_fewer_parameters():
    separate = build_model(tiny_config("matchnet"))
    shared = build_model(tiny_config("matchnet", shared_towers=True))
    assert shared.map_tower is None and separate.map_tower is not None
    n = lambda m: sum(p.numel() for p in m.parameters())  # noqa: E731
    assert n(shared) < n(separate)


def test_channels_last_gives_the_same_scores():
    cfg = tiny_config("matchnet")
    torch.manual_seed(0)
    model = build_model(cfg).eval()
    batch = tiny_batch(cfg)
    with torch.no_grad():
        ref = model.match_score(model(batch["query"], batch["map"]))
        model = model.to(memory_format=torch.channels_last)
        q = batch["query"].to(memory_format=torch.channels_last)
        m = batch["map"].to(memory_format=torch.channels_last)
        got = model.match_score(model(q, m))
    torch.testing.assert_close(got, ref, rtol=1e-4, atol=1e-4)


def test_freeze_backbone_keeps_extractor_fixed_and_trains_the_rest():
    cfg = tiny_config("matchoffsetnet", freeze_backbone=True)
    model = build_model(cfg).train()
    assert not model.query_tower.backbone.training  # BatchNorm statistics frozen too
    batch = tiny_batch(cfg)
    loss, _ = model.loss(model(batch["query"], batch["map"]), batch)
    loss.backward()
    for name, p in model.named_parameters():
        if ".backbone." in name:
            assert p.grad is None, name
        else:
            assert p.grad is not None, name


def test_grey_to_rgb_builds_a_three_channel_backbone():
    cfg = tiny_config("matchnet", grey_to_rgb=True)
    model = build_model(cfg).eval()
    assert model.query_tower.backbone.stem.conv.weight.shape[1] == 3
    batch = tiny_batch(cfg)
    assert torch.isfinite(model.match_score(model(batch["query"], batch["map"]))).all()


def test_contrastive_loss_uses_in_batch_negatives():
    cfg = tiny_config("matchnet", "contrastive")
    model = build_model(cfg)
    e = torch.nn.functional.normalize(torch.randn(4, cfg.embed_dim), dim=1)
    label = torch.tensor([1, 1, 0, 0])
    perfect, m1 = model.loss({"embed_query": e, "embed_map": e, "score": (e * e).sum(1)}, {"label": label})
    shuffled, _ = model.loss(
        {"embed_query": e, "embed_map": e.roll(1, 0), "score": e[:, 0]}, {"label": label}
    )
    assert m1["acc"] == 1.0 and float(perfect) < float(shuffled)


class TestBadInput:
    def setup_method(self):
        self.cfg = tiny_config("matchnet", input_hw=[64, 64])
        self.model = build_model(self.cfg).eval()

    def test_wrong_size(self):
        with pytest.raises(InputError, match=r"query image has shape \(2, 1, 50, 64\).*\(B, 1, 64, 64\)"):
            self.model.encode_query(torch.rand(2, 1, 50, 64))

    def test_wrong_channels(self):
        with pytest.raises(InputError, match="map image has shape"):
            self.model.encode_map(torch.rand(2, 3, 64, 64))

    def test_nan(self):
        x = torch.rand(1, 1, 64, 64)
        x[0, 0, 3, 3] = float("nan")
        with pytest.raises(InputError, match="NaN"):
            self.model(x, torch.rand(1, 1, 64, 64))

    def test_integer_image(self):
        with pytest.raises(InputError, match="float"):
            self.model.encode_query(torch.zeros(1, 1, 64, 64, dtype=torch.uint8))

    def test_unknown_model_name(self):
        with pytest.raises(ConfigError, match=r"'resnet_matcher' is unknown.*matchnet.*matchoffsetnet"):
            build_model(ModelConfig(name="resnet_matcher"))

    def test_out_of_range_config(self):
        with pytest.raises(ConfigError, match="depth"):
            ModelConfig(depth=20)
        with pytest.raises(ConfigError, match="grey_to_rgb"):
            ModelConfig(pretrained="w.pt")

    def test_checkpoint_of_another_architecture_names_the_first_key(self):
        other = build_model(tiny_config("matchnet", input_hw=[64, 64], depth=34)).state_dict()
        with pytest.raises(
            DataError, match=r"key 'query_tower\.backbone\.stages\.0\.blocks\.2\.norm1\.weight'"
        ):
            load_state_dict_checked(self.model, other, "ckpt.pt")
        wider = build_model(tiny_config("matchnet", input_hw=[64, 64], width=0.5)).state_dict()
        with pytest.raises(DataError, match=r"'query_tower\.backbone\.stem\.conv\.weight' has shape"):
            load_state_dict_checked(self.model, wider, "ckpt.pt")
        same = build_model(self.cfg).state_dict()
        load_state_dict_checked(self.model, same, "ckpt.pt")
        torch.testing.assert_close(self.model.state_dict()["fc2.weight"], same["fc2.weight"])


def test_freeze_backbone_helper_on_a_built_model():
    from planet_nn.models.weights import freeze_backbone

    model = build_model(tiny_config("matchnet"))
    n = freeze_backbone(model)
    assert n == sum(p.numel() for t in (model.query_tower, model.map_tower) for p in t.backbone.parameters())
    model.train()
    assert model.backbone_frozen and not model.map_tower.backbone.training and model.fc1.training


def test_grid_pooling_is_the_flattened_g_by_g_average_of_the_feature_map():
    from planet_nn.models.resnet_v2 import ResNetV2

    torch.manual_seed(0)
    net = ResNetV2(depth=18, width=0.25, in_channels=1, pool_grid=2).eval()
    assert net.num_features == 4 * ResNetV2(depth=18, width=0.25, in_channels=1).num_features
    x = torch.rand(2, 1, 128, 128, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        f, fmap = net.forward_features(x), net.forward_map(x)  # fmap (2, C, 4, 4)
    C = fmap.shape[1]
    north_west = fmap[:, :, :2, :2].mean(dim=(2, 3))  # the first grid cell: rows 0-1, cols 0-1
    assert f.shape == (2, 4 * C)
    assert torch.allclose(f.view(2, C, 2, 2)[:, :, 0, 0], north_west, atol=1e-6)


def test_strip_layout_keeps_the_views_in_azimuth_order():
    """Turning the rover a quarter (views rolled by one) rolls the feature panorama by one view."""
    cfg = tiny_config(
        "matchoffsetnet", "contrastive", view_layout="strip", strip_rows=2, strip_cols=3, input_hw=[64, 96]
    )
    model = build_model(cfg).eval()
    x = torch.rand(2, 4, *cfg.input_hw, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        f = model.encode_query(x)
        f_rolled = model.encode_query(torch.roll(x, 1, dims=1))
    chs = model.query_tower.backbone.num_features
    assert f.shape == (2, chs * 2 * 4 * 3) == (2, model.query_dim)
    panorama = f.reshape(2, chs, 2, 4 * 3)  # (B, D', rows, views x cols)
    rolled = f_rolled.reshape(2, chs, 2, 4 * 3)
    assert torch.allclose(torch.roll(panorama, 3, dims=3), rolled, atol=1e-5)
    assert not torch.allclose(panorama, rolled, atol=1e-3)


def test_strip_layout_and_offset_mlp_train_and_factorise():
    cfg = tiny_config("matchoffsetnet", "classifier", view_layout="strip", strip_cols=2, offset_hidden=8)
    model = build_model(cfg)
    batch = tiny_batch(cfg)
    out = model(batch["query"], batch["map"])
    loss, metrics = model.loss(out, batch)
    loss.backward()
    assert model.query_tower.stem is None and model.query_tower.backbone.stem.conv.in_channels == 1
    assert metrics["offset_zero_err_m"] > 0
    model.eval()
    with torch.no_grad():
        f_q, f_m = model.encode_query(batch["query"][:1]), model.encode_map(batch["map"])
        p = model.project_map(f_m)
        full = model(batch["query"][:1].expand_as(batch["map"]), batch["map"])
        assert torch.allclose(model.offset_projected(f_q, p), full["offset"], atol=1e-4)
        assert torch.allclose(model.score_projected(f_q, p), model.match_score(full), atol=1e-4)


def test_strip_layout_is_refused_for_v0():
    with pytest.raises(ConfigError, match="view_layout"):
        tiny_config("matchnet", view_layout="strip")


@pytest.mark.parametrize(
    ("objective", "stage", "head"),
    [
        ("classifier", 4, "correlation"),
        ("contrastive", 4, "correlation"),
        ("contrastive", 2, "correlation"),
        ("contrastive", 1, "disparity"),
        ("classifier", 2, "disparity"),
    ],
)
def test_correlation_offset_head_factorises_over_stored_features(objective, stage, head):
    cfg = tiny_config(
        "matchoffsetnet",
        objective,
        view_layout="strip",
        strip_cols=2,
        offset_head=head,
        corr_cols=1,
        corr_stage=stage,
        disp_grid=(2, 3) if stage == 1 else (1, 3),  # an 8 x 12 (stage 1) or 4 x 6 map per view
        disp_cols=2,
    )
    model = build_model(cfg)
    batch = tiny_batch(cfg)
    loss, _ = model.loss(model(batch["query"], batch["map"]), batch)
    loss.backward()
    assert model.offset_corr.mlp[0].weight.grad.abs().sum() > 0
    model.eval()
    with torch.no_grad():
        f_q, f_m = model.encode_query(batch["query"][:1]), model.encode_map(batch["map"])
        p = model.project_map(f_m)
        offset_part = f_m[:, model.offset_start :]
        assert p.shape[1] == model.projected_dim
        assert torch.equal(p[:, model.projected_parts["features"]], offset_part)
        assert (stage == 4) == (model.match_dim == model.query_dim)
        full = model(batch["query"][:1].expand_as(batch["map"]), batch["map"])
        assert torch.allclose(model.offset_projected(f_q, p), full["offset"], atol=1e-5)
        assert torch.allclose(model.score_projected(f_q, p), model.match_score(full), atol=1e-4)


def _disparity_model(**kw):
    kw = {"corr_stage": 1, "disp_grid": (2, 3), "disp_cols": 3, "disp_rows": 1, **kw}
    cfg = tiny_config(
        "matchoffsetnet", "contrastive", view_layout="strip", strip_cols=2, offset_head="disparity", **kw
    )
    return build_model(cfg).eval()


@pytest.mark.parametrize("shift", [-2, 1, 2])
def test_disparity_head_reads_a_known_shift_of_every_view(shift):
    """Map features that are the query's moved ``shift`` columns right in each view: every
    cell's expected horizontal shift is ``shift`` (in units of disp_cols), the vertical 0."""
    model = _disparity_model()
    head = model.offset_corr
    c, h, v, w = head.chs, head.rows, head.views, head.cols
    g = torch.Generator().manual_seed(1)
    q = torch.randn(1, c, h, v, w, generator=g)
    m = torch.roll(q, shifts=shift, dims=4)  # m[..., j] = q[..., j - shift] within each view
    with torch.no_grad():
        head.log_temperature.fill_(-6.0)  # a near-hard argmax
        cells = head.cell_shifts(q.flatten(1), m.flatten(1))[0]  # (3, bands, V, blocks)
    assert cells.shape == (3, head.bands, v, head.blocks)
    # a cell whose every column sees the moved features (not the columns rolled round)
    inner = cells[:, :, :, 1]
    torch.testing.assert_close(inner[0], torch.full_like(inner[0], shift / head.dc), atol=0.05, rtol=0)
    torch.testing.assert_close(inner[1], torch.zeros_like(inner[1]), atol=0.05, rtol=0)
    assert bool((inner[2] > 0.5).all())


def test_disparity_grid_must_divide_the_view_feature_map():
    with pytest.raises(ConfigError, match="disp_grid"):
        _disparity_model(disp_grid=(3, 4))  # 8 x 12 per view at stage 1


def test_disparity_head_needs_a_fine_stage():
    with pytest.raises(ConfigError, match="corr_stage"):
        tiny_config("matchoffsetnet", view_layout="strip", offset_head="disparity", corr_stage=4)


def test_strip_must_divide_the_feature_map():
    with pytest.raises(ConfigError, match="must divide"):
        build_model(tiny_config("matchoffsetnet", view_layout="strip", strip_rows=3))
