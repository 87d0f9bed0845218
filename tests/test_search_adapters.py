"""One model loader (checkpoint or export folder), the torch view of an ONNX scorer, eval_mode."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from planet_nn.config import to_dict
from planet_nn.export.onnx import export_onnx
from planet_nn.models.checkpoint import save_checkpoint
from planet_nn.models.config import preset
from planet_nn.models.modes import eval_mode
from planet_nn.models.registry import build_model
from planet_nn.search.adapters import load_model, torch_api
from planet_nn.search.onnx_scorer import OnnxScorer


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("adapters")
    torch.manual_seed(0)
    cfg = preset("v0_tiny", input_hw=[32, 32], grey_to_rgb=True)  # pretrained weights need 3 channels
    model = build_model(cfg).eval()
    # the run named a pretrained file that is gone now: the checkpoint holds the weights
    saved_cfg = dataclasses.replace(cfg, pretrained=str(root / "gone.safetensors"))
    state = {"config": {"model": to_dict(saved_cfg)}, "model": model.state_dict(), "step": 1}
    save_checkpoint(root / "best.pt", state)
    export_onnx(model, root / "export")
    return root, model


def test_checkpoint_loads_without_its_pretrained_file(tiny):
    root, model = tiny
    loaded = load_model(root / "best.pt")
    assert not loaded.training
    assert loaded.cfg.pretrained is None
    for name, tensor in model.state_dict().items():
        assert torch.equal(loaded.state_dict()[name], tensor), name


def test_export_folder_loads_as_onnx_scorer_and_torch_api_matches_it(tiny):
    root, model = tiny
    scorer = load_model(root / "export")
    assert isinstance(scorer, OnnxScorer)
    x = np.random.default_rng(0).random((3, 1, 32, 32), dtype=np.float32)
    wrapped = torch_api(scorer)
    assert wrapped.fingerprint() == scorer.fingerprint()
    p_numpy = scorer.project_map(scorer.encode_map(x))
    p_torch = wrapped.project_map(wrapped.encode_map(torch.from_numpy(x)))
    assert isinstance(p_torch, torch.Tensor)
    np.testing.assert_array_equal(p_torch.numpy(), p_numpy)
    with torch.no_grad():
        eager = model.project_map(model.encode_map(torch.from_numpy(x))).numpy()
    np.testing.assert_allclose(p_numpy, eager, atol=1e-4)


def test_eval_mode_restores_the_mode_even_when_the_block_flips_it():
    module = torch.nn.Sequential(torch.nn.Dropout(0.5))
    with eval_mode(module):
        assert not module.training
    assert module.training
    module.eval()
    with eval_mode(module):
        module.train()  # torch.onnx.export does this to the wrapped model
    assert not module.training
    plain = object()
    with eval_mode(plain) as same:
        assert same is plain
