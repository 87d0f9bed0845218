"""ONNX export: exported graphs vs eager torch, batched vs single, the export command."""

from __future__ import annotations

import itertools
import json
import subprocess
import sys
import typing
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from torch import nn

from planet_nn.config import to_dict
from planet_nn.errors import PlanetNNError
from planet_nn.export.onnx import export_onnx, validate_onnx
from planet_nn.models.checkpoint import save_checkpoint
from planet_nn.models.config import ModelConfig, preset
from planet_nn.models.registry import build_model
from planet_nn.models.siamese import MatchOffsetNet
from planet_nn.search.onnx_scorer import OnnxScorer

CASES = [(p, o) for p in ("v0_tiny", "v1_tiny") for o in ("classifier", "contrastive")]


def tiny(preset_name: str, objective: str = "classifier", **kw):
    """The preset's own model through the registry, so the tests follow the architecture."""
    torch.manual_seed(0)
    return build_model(preset(preset_name, objective=objective, **kw)).eval()


@pytest.mark.parametrize(("preset_name", "objective"), CASES)
def test_exported_graphs_match_eager(tmp_path, preset_name, objective):
    model = tiny(preset_name, objective)
    paths = export_onnx(model, tmp_path)
    assert all(p.is_file() for p in paths.values())
    diffs = validate_onnx(model, tmp_path)
    print(preset_name, objective, diffs)
    assert diffs["query_tower"] < 1e-4 and diffs["map_tower"] < 1e-4 and diffs["score"] < 1e-4
    assert diffs["batched_vs_single"] < 1e-5
    if model.has_offset:
        assert diffs["offset"] < 1e-4
    card = json.loads((tmp_path / "model_card.json").read_text())
    assert card["name"] == model.cfg.name and card["projected_dim"] == model.projected_dim
    assert (tmp_path / "model_config.yaml").is_file() and "Architecture" in (
        tmp_path / "model_card.md"
    ).read_text()


@pytest.mark.parametrize("side", [96, 80])
def test_a_v0_input_whose_map_the_grid_does_not_divide_exports(tmp_path, side):
    """96 px leaves a 3 x 3 final map for the 2 x 2 pooling grid (80 px: 3 x 3 too, through
    the stem's rounding): the towers pool the same overlapping bins as the adaptive pooling
    they trained with, and the graphs match eager torch."""
    model = tiny("v0_tiny", "contrastive", input_hw=[side, side], pool_grid=2)
    fmap = model.query_tower.backbone.forward_map(torch.zeros(1, 1, side, side))
    assert fmap.shape[-1] % model.cfg.pool_grid != 0  # the case the exporter refuses to pool
    export_onnx(model, tmp_path)
    diffs = validate_onnx(model, tmp_path)
    print(side, diffs)
    assert diffs["query_tower"] < 1e-4 and diffs["map_tower"] < 1e-4 and diffs["score"] < 1e-4


def recipe_models() -> dict[str, ModelConfig]:
    """The model block of every training recipe in configs/model/, each distinct one once
    (named by its first recipe)."""
    from planet_nn.config import load_config
    from planet_nn.train.config import RunConfig

    found: dict[str, tuple[str, ModelConfig]] = {}
    for path in sorted((Path(__file__).resolve().parents[1] / "configs" / "model").glob("*.yaml")):
        model = load_config(RunConfig, path).model
        found.setdefault(json.dumps(to_dict(model), sort_keys=True), (path.stem, model))
    return dict(found.values())


RECIPE_MODELS = recipe_models()


@pytest.mark.parametrize("recipe", sorted(RECIPE_MODELS))
def test_every_recipes_model_exports(tmp_path, recipe):
    """A recipe whose model the exporter refuses fails here, not after its training (a 96 px
    v0 once trained for 74 minutes before the export refused its pooling). Random weights;
    the full-size v1 differs from eager by up to 1.7e-4, so the bound here is looser than the
    shipped models' 1e-4."""
    torch.manual_seed(0)
    model = build_model(RECIPE_MODELS[recipe]).eval()
    export_onnx(model, tmp_path)
    diffs = validate_onnx(model, tmp_path)
    print(recipe, diffs)
    assert max(diffs.values()) < 1e-3, (recipe, diffs)


def test_the_grid_pool_is_the_adaptive_pooling():
    from planet_nn.models.resnet_v2 import grid_pool

    g = torch.Generator().manual_seed(0)
    for h, w, grid in [(3, 3, 2), (2, 2, 2), (5, 7, 3), (7, 7, 8), (3, 5, 2)]:
        x = torch.randn(2, 4, h, w, generator=g)
        torch.testing.assert_close(grid_pool(x, grid), F.adaptive_avg_pool2d(x, grid))


def v1_variants() -> list[dict]:
    """Every v1 architecture the model config offers: each combination of its choice fields
    (objective, view layout, offset head: whichever exist) that the config accepts, at the
    default feature stage or, for a head that needs a finer one, at stage 1."""
    hints = typing.get_type_hints(ModelConfig)
    axes = {k: typing.get_args(hints[k]) for k in ("objective", "view_layout", "offset_head") if k in hints}
    variants = []
    for combo in itertools.product(*axes.values()):
        for stage in ({}, {"corr_stage": 1}):
            kw = dict(zip(axes, combo, strict=True)) | stage
            try:
                preset("v1_tiny", **kw)
            except PlanetNNError:
                continue
            variants.append(kw)
            break
    return variants


@pytest.mark.parametrize("variant", v1_variants(), ids=lambda kw: "-".join(map(str, kw.values())))
def test_every_v1_variant_exports_score_and_offset_like_the_plain_forward(tmp_path, variant):
    """ONNX (what the rover runs) against the eager model's plain forward on every pair."""
    torch.manual_seed(0)
    model = build_model(preset("v1_tiny", **variant)).eval()
    export_onnx(model, tmp_path)
    diffs = validate_onnx(model, tmp_path)
    print(variant, diffs)
    assert max(diffs.values()) < 1e-4
    scorer = OnnxScorer(tmp_path)
    views = np.random.default_rng(3).random((6, 4, *model.cfg.input_hw), dtype=np.float32)
    with torch.no_grad():
        plain = model(torch.from_numpy(views[:1]).expand(6, -1, -1, -1), torch.from_numpy(views))
    f_q, p = scorer.encode_query(views[:1]), scorer.encode_map(views)
    np.testing.assert_allclose(scorer.score_projected(f_q, p), model.match_score(plain).numpy(), atol=1e-4)
    np.testing.assert_allclose(scorer.offset_projected(f_q, p), plain["offset"].numpy(), atol=1e-4)


def test_runtime_scorer_ranks_like_the_plain_forward(tmp_path):
    """OnnxScorer's factorised scores equal the eager model's forward on every pair."""
    model = tiny("v0_tiny")
    export_onnx(model, tmp_path)
    scorer = OnnxScorer(tmp_path)
    rng = np.random.default_rng(1)
    query = rng.random((1, 1, 64, 64), dtype=np.float32)
    maps = rng.random((9, 1, 64, 64), dtype=np.float32)
    with torch.no_grad():
        plain = model.match_score(
            model(torch.from_numpy(query).expand(9, -1, -1, -1), torch.from_numpy(maps))
        )
    got = scorer.score_projected(scorer.encode_query(query), scorer.project_map(scorer.encode_map(maps)))
    np.testing.assert_allclose(got, plain.numpy(), rtol=1e-4, atol=1e-4)
    assert list(np.argsort(-got)) == list(np.argsort(-plain.numpy()))


def cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "planet_nn.cli", *map(str, args)], capture_output=True, text=True, cwd=cwd
    )


def test_export_command_end_to_end(tmp_path, write_checkpoint):
    model = tiny("v0_tiny")
    write_checkpoint(tmp_path / "best.pt", model)
    res = cli("export", "--checkpoint", tmp_path / "best.pt", "--out", tmp_path / "onnx")
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout.strip().splitlines()[-1])
    assert max(report["max_abs_diff"].values()) < 1e-4
    card = json.loads((tmp_path / "onnx" / "model_card.json").read_text())
    assert card["trained_on"] == "data/luna_tiny" and card["metrics"]["best"]["value"] == 0.75
    assert card["parity"] == report["max_abs_diff"]


def test_export_refuses_a_checkpoint_of_another_architecture(tmp_path):
    model = tiny("v0_tiny")
    other = tiny("v0_tiny", depth=34)
    config = {"seed": 0, "model": to_dict(model.cfg), "train": {}, "data": {}}
    save_checkpoint(tmp_path / "mixed.pt", {"config": config, "model": other.state_dict(), "step": 1})
    res = cli("export", "--checkpoint", tmp_path / "mixed.pt", "--out", tmp_path / "onnx")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "key 'query_tower.backbone.stages.0.blocks.2" in lines[0]
    (tmp_path / "junk.pt").write_bytes(b"\x00" * 100)
    res = cli("export", "--checkpoint", tmp_path / "junk.pt", "--out", tmp_path / "onnx")
    assert res.returncode == 2 and res.stderr.startswith("error: ") and "Traceback" not in res.stderr


class ViewBatchTower(nn.Module):
    """(B, 4, H, W) -> the 4 views as a batch of B * 4 one-channel images through one small
    conv net, pooled to a 1 x 2 layout (left / right half) in azimuth order: (B, 4 * 2 * C).
    The reshape the v1 towers may make. ``adaptive``: pool with ``F.adaptive_avg_pool2d``,
    which the TorchScript exporter cannot convert after such a reshape."""

    def __init__(self, input_hw: tuple[int, int], width: int = 8, adaptive: bool = False) -> None:
        super().__init__()
        self.hw, self.width, self.adaptive = tuple(input_hw), width, adaptive
        self.inner = nn.Sequential(nn.Conv2d(1, width, 3, 2, 1), nn.BatchNorm2d(width), nn.ReLU())
        self.num_features = 4 * 2 * width

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h, w = self.hw
        fmap = self.inner(x.reshape(-1, 1, h, w))  # (B * 4, C, h / 2, w / 2)
        if self.adaptive:
            pooled = F.adaptive_avg_pool2d(fmap, (1, 2))
        else:  # a mean over fixed blocks: the same numbers, static shapes
            pooled = fmap.reshape(-1, self.width, 1, h // 2, 2, w // 4).mean(dim=(3, 5))
        return pooled.reshape(-1, self.num_features)


def view_batch_model(adaptive: bool = False) -> MatchOffsetNet:
    """A MatchOffsetNet whose towers reshape their views into a batch (dims follow the towers)."""
    cfg = preset("v1_tiny")
    torch.manual_seed(0)
    model = MatchOffsetNet(cfg)
    model.query_tower = ViewBatchTower(cfg.input_hw, adaptive=adaptive)
    model.map_tower = ViewBatchTower(cfg.input_hw, adaptive=adaptive)
    model.query_dim = model.map_dim = model.match_dim = model.query_tower.num_features
    model.fc1 = nn.Linear(2 * model.query_dim, cfg.head_dim)
    return model.eval()


def test_towers_that_batch_their_views_export_with_a_dynamic_batch(tmp_path):
    model = view_batch_model()
    export_onnx(model, tmp_path)
    diffs = validate_onnx(model, tmp_path, n_map=3)  # 3 queries and 3 candidates, exported with 2
    print("view-batch towers", diffs)
    assert max(diffs.values()) < 1e-4
    scorer = OnnxScorer(tmp_path)
    rng = np.random.default_rng(2)
    views = rng.random((5, 4, *model.cfg.input_hw), dtype=np.float32)
    with torch.no_grad():
        ref = model(torch.from_numpy(views[:1]).expand(5, -1, -1, -1), torch.from_numpy(views))
    f_q = scorer.encode_query(views[:1])
    p = scorer.encode_map(views)
    np.testing.assert_allclose(scorer.score_projected(f_q, p), model.match_score(ref).numpy(), atol=1e-4)
    np.testing.assert_allclose(scorer.offset_projected(f_q, p), ref["offset"].numpy(), atol=1e-4)


def test_adaptive_pooling_after_a_view_reshape_is_one_clear_error(tmp_path):
    from planet_nn.errors import DataError

    with pytest.raises(DataError, match="adaptive_avg_pool2d.*fixed kernel"):
        export_onnx(view_batch_model(adaptive=True), tmp_path)
    assert not list(tmp_path.glob("*.onnx"))


def test_v1_export_command_writes_a_card_for_the_rover(tmp_path, write_checkpoint):
    model = tiny("v1_tiny")
    write_checkpoint(tmp_path / "best.pt", model)
    res = cli("export", "--checkpoint", tmp_path / "best.pt", "--out", tmp_path / "onnx")
    assert res.returncode == 0, res.stderr
    parity = json.loads(res.stdout.strip().splitlines()[-1])["max_abs_diff"]
    assert set(parity) == {"query_tower", "map_tower", "score", "offset", "batched_vs_single"}
    assert max(parity.values()) < 1e-4
    card = json.loads((tmp_path / "onnx" / "model_card.json").read_text())
    assert card["has_offset"] and card["views"]["order"] == ["front", "right", "rear", "left"]
    assert card["input"]["channels"] == 4 and [card["input"]["height"], card["input"]["width"]] == [
        *model.cfg.input_hw
    ]
    md = (tmp_path / "onnx" / "model_card.md").read_text()
    assert "--views FRONT RIGHT REAR LEFT --candidates" in md and "--map MAP.png" not in md
    assert "stays on the ground side" in md and "match ROC AUC 0.750" in md
    assert "Trained on: data/luna_tiny" in md
