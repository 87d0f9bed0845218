"""Per-image input standardisation (``model.input_norm: image`` and ``image_all``)."""

from __future__ import annotations

import json

import pytest
import torch

from planet_nn.export.onnx import export_onnx, validate_onnx
from planet_nn.models.config import preset
from planet_nn.models.registry import build_model
from planet_nn.models.siamese import standardise_per_image


def test_per_image_standardisation_ignores_gain_offset_and_unimaged_pixels():
    g = torch.Generator().manual_seed(0)
    x = torch.rand((2, 1, 32, 32), generator=g) * 0.5 + 0.1
    x[:, :, 10:20, 10:20] = 0.0  # not imaged
    y = standardise_per_image(x)
    seen = x > 0
    assert torch.all(y[~seen] == 0)
    for b in range(2):
        v = y[b][seen[b]]
        assert abs(float(v.mean())) < 1e-5 and abs(float(v.std(unbiased=False)) - 1) < 0.05
    brighter = torch.where(seen, 0.6 * x + 0.2, x)
    assert torch.allclose(standardise_per_image(brighter), y, atol=0.05)


def test_model_with_image_norm_scores_a_re_exposed_pair_alike():
    torch.manual_seed(0)
    model = build_model(preset("v0_tiny", objective="contrastive", pool_grid=2, input_norm="image")).eval()
    fixed = build_model(preset("v0_tiny", objective="contrastive", pool_grid=2)).eval()
    q, m = torch.rand((3, 1, 64, 64)), torch.rand((3, 1, 64, 64))
    with torch.no_grad():
        a = model.match_score(model(q, m))
        b = model.match_score(model(q * 0.5 + 0.25, m))
        c = fixed.match_score(fixed(q, m)) - fixed.match_score(fixed(q * 0.5 + 0.25, m))
    assert torch.allclose(a, b, atol=2e-3)
    assert float(c.abs().max()) > 10 * float((a - b).abs().max())  # the fixed norm is not invariant


def test_standardising_over_all_pixels_keeps_a_clipped_shadow_the_darkest():
    g = torch.Generator().manual_seed(1)
    x = torch.rand((2, 1, 32, 32), generator=g) * 0.4 + 0.3
    x[:, :, 4:12, 4:12] = 0.0  # a shadow clipped to 0 by the orbital sensor
    y = standardise_per_image(x, skip_zeros=False)
    for b in range(2):
        assert abs(float(y[b].mean())) < 1e-5 and abs(float(y[b].std(unbiased=False)) - 1) < 0.01
        assert float(y[b, :, 4:12, 4:12].max()) < float(y[b][x[b] > 0].min())  # darkest, not the mean
    assert torch.allclose(standardise_per_image(0.5 * x + 0.1, skip_zeros=False), y, atol=0.05)
    assert torch.all(standardise_per_image(x)[x == 0] == 0)  # the imaged-only norm maps it to the mean


@pytest.mark.parametrize("input_norm", ["fixed", "image", "image_all"])
def test_every_input_norm_exports_to_onnx_like_the_plain_forward(tmp_path, input_norm):
    torch.manual_seed(0)
    cfg = preset("v0_tiny", objective="contrastive", pool_grid=2, input_norm=input_norm)
    model = build_model(cfg).eval()
    export_onnx(model, tmp_path)
    diffs = validate_onnx(model, tmp_path)
    assert diffs["query_tower"] < 1e-4 and diffs["map_tower"] < 1e-4 and diffs["score"] < 1e-4
    architecture = json.loads((tmp_path / "model_card.json").read_text())["architecture"]
    assert ("standardised over all" in architecture) == (input_norm == "image_all")
