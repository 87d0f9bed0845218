"""An export's weights back in torch (``models/onnx_weights.py``): against onnxruntime on every
shipped v0 model, and training on from them (``train.init_from``, ``model.freeze_norm_stats``)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from planet_nn.config import from_dict
from planet_nn.data.datasets import synthetic_zone
from planet_nn.errors import ConfigError, DataError
from planet_nn.export.onnx import export_onnx
from planet_nn.models.checkpoint import load_checkpoint
from planet_nn.models.config import PRESETS, ModelConfig
from planet_nn.models.onnx_weights import model_from_export, state_dict_from_export
from planet_nn.models.registry import build_model
from planet_nn.search.onnx_scorer import OnnxScorer
from planet_nn.train.config import RunConfig
from planet_nn.train.loop import train

pytestmark = pytest.mark.usefixtures("one_torch_thread")

REPO = Path(__file__).resolve().parents[1]
V0_MODELS = sorted(  # every shipped MatchNet (v0) export
    p.parent.name
    for p in (REPO / "models").glob("*/model_config.yaml")
    if yaml.safe_load(p.read_text())["name"] == "matchnet"
)


@pytest.mark.parametrize("name", V0_MODELS)
def test_the_recovered_model_computes_what_its_graphs_compute(name):
    folder = REPO / "models" / name
    model = model_from_export(folder)
    graphs = OnnxScorer(folder, threads=1)
    x = np.random.default_rng(0).random((5, model.cfg.in_channels, *model.cfg.input_hw), dtype=np.float32)
    with torch.no_grad():
        t = torch.from_numpy(x)
        f_q, p_map = model.encode_query(t[:1]), model.project_map(model.encode_map(t))
        scores = model.score_projected(f_q, p_map).numpy()
    np.testing.assert_allclose(f_q.numpy(), graphs.encode_query(x[:1]), atol=1e-5)
    np.testing.assert_allclose(p_map.numpy(), graphs.encode_map(x), atol=1e-5)
    np.testing.assert_allclose(
        scores, graphs.score_projected(graphs.encode_query(x[:1]), graphs.encode_map(x)), atol=1e-5
    )


def test_a_folder_without_its_graphs_or_of_another_config_is_refused(tmp_path):
    shipped = REPO / "models" / "v0_tiny"
    shutil.copytree(shipped, tmp_path / "m")
    (tmp_path / "m" / "head.onnx").unlink()
    with pytest.raises(DataError, match="no head.onnx"):
        model_from_export(tmp_path / "m")
    wider = build_model(from_dict(ModelConfig, {**PRESETS["v0_tiny"], "width": 0.5}))
    with pytest.raises(DataError, match="has shape"):
        state_dict_from_export(shipped, wider)


def test_frozen_norm_statistics_stay_while_their_scale_and_shift_learn():
    model = build_model(from_dict(ModelConfig, {**PRESETS["v0_tiny"], "freeze_norm_stats": True}))
    model.train()
    norms = [m for m in model.modules() if isinstance(m, torch.nn.BatchNorm2d)]
    assert norms and not any(m.training for m in norms) and model.training
    before = [m.running_mean.clone() for m in norms]
    q, c = torch.rand(4, 1, 64, 64), torch.rand(4, 1, 64, 64)
    model.match_score(model(q, c)).sum().backward()
    assert all(torch.equal(a, m.running_mean) for a, m in zip(before, norms, strict=True))
    assert norms[0].weight.grad is not None and norms[0].weight.grad.abs().sum() > 0


def test_training_starts_from_an_exports_weights(tmp_path):
    """One step at a tiny learning rate from an export leaves the weights next to the export's;
    the same step from a random init does not."""
    torch.manual_seed(5)
    contrastive = {**PRESETS["v0_tiny"], "objective": "contrastive"}  # as every shipped v0 model
    source = build_model(from_dict(ModelConfig, contrastive)).eval()
    export_onnx(source, tmp_path / "export")
    zones = synthetic_zone("train", n_locations=32, seed=0), synthetic_zone("val", n_locations=16, seed=1)
    t = {"steps": 1, "batch_size": 8, "lr": 1e-7, "min_lr": 0.0, "warmup_steps": 0, "val_every": 1}
    t.update({"ckpt_every": 1, "log_every": 1, "progress": False, "device": "cpu", "threads": 1})
    model = {**contrastive, "freeze_norm_stats": True}
    runs = {}
    for name, init in (("from_export", str(tmp_path / "export")), ("random", None)):
        cfg = from_dict(
            RunConfig,
            {"seed": 1, "model": model, "train": {**t, "init_from": init}, "data": {"max_val_pairs": 16}},
        )
        train(cfg, tmp_path / name, zones=zones)
        runs[name] = load_checkpoint(tmp_path / name / "last.pt")["model"]
    want = source.state_dict()
    conv = "map_tower.backbone.stem.conv.weight"  # a weight the export keeps under its own name
    assert torch.allclose(runs["from_export"][conv], want[conv], atol=1e-5)
    assert not torch.allclose(runs["random"][conv], want[conv], atol=1e-2)
    with pytest.raises(ConfigError, match="set model.freeze_norm_stats: true"):
        cfg = from_dict(
            RunConfig,
            {"seed": 1, "model": contrastive, "train": {**t, "init_from": str(tmp_path / "export")}},
        )
        train(cfg, tmp_path / "unfrozen", zones=zones)
    with pytest.raises(DataError, match="does not exist"):
        cfg = from_dict(
            RunConfig,
            {"seed": 1, "model": model, "train": {**t, "init_from": str(tmp_path / "nothing.pt")}},
        )
        train(cfg, tmp_path / "missing", zones=zones)
