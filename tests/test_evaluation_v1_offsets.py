"""The v1 evaluation's offset-corrected Best N, computed lazily, against the plain definition."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from planet_nn.evaluation_v1 import offset_best_n
from planet_nn.metrics import best_n
from planet_nn.models.config import preset
from planet_nn.models.registry import build_model


@pytest.fixture(scope="module")
def disparity_model():
    torch.manual_seed(0)
    cfg = preset(
        "v1_tiny",
        objective="contrastive",
        view_layout="strip",
        strip_cols=2,
        offset_head="disparity",
        corr_stage=1,
        disp_grid=(2, 3),
        input_hw=[32, 48],
    )
    return build_model(cfg).eval()


@pytest.mark.parametrize("radius_m", [0.5, 3.0, 8.0])
def test_lazy_offset_best_n_equals_best_n_over_every_corrected_candidate(disparity_model, radius_m):
    model = disparity_model
    g = torch.Generator().manual_seed(2)
    views = torch.rand(23, 4, 32, 48, generator=g)
    rng = np.random.default_rng(3)
    xy = rng.uniform(0, 20, (23, 2))
    with torch.inference_mode():
        f_q = model.encode_query(views[:1])
        proj = model.project_map(model.encode_map(views))
        scores = model.score_projected(f_q, proj).float().numpy()
        corrected = xy + model.offset_projected(f_q, proj).double().numpy()
    for truth in rng.uniform(0, 20, (6, 2)):
        want = best_n(scores, corrected, truth, [radius_m])[0]
        got = offset_best_n(model, f_q, proj, scores, xy, truth, radius_m, chunk=4)
        assert (np.isnan(want) and np.isnan(got)) or want == got
