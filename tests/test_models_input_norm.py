"""Per-image input standardisation (``model.input_norm: image``)."""

from __future__ import annotations

import torch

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
