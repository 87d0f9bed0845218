"""``export/onnx_validate.py`` / ``planet-nn validate`` on a real exported model (real onnxruntime)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from planet_nn.errors import DataError
from planet_nn.export.validate import PARITY_ATOL, validate_folder
from planet_nn.models.config import preset
from planet_nn.models.registry import build_model

REPO = Path(__file__).resolve().parents[1]


def script(name: str, *args) -> subprocess.CompletedProcess:
    cmd = [sys.executable, str(REPO / "export" / name), *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def tiny_model(seed: int) -> torch.nn.Module:
    torch.manual_seed(seed)
    return build_model(preset("v0_tiny", objective="classifier", input_hw=[64, 64])).eval()


@pytest.fixture(scope="module")
def exported(tmp_path_factory, write_checkpoint):
    """(folder, checkpoint): a tiny MatchNet exported by ``python export/onnx_export.py``."""
    root = tmp_path_factory.mktemp("validate")
    write_checkpoint(root / "best.pt", tiny_model(0))
    res = script("onnx_export.py", "--checkpoint", root / "best.pt", "--out", root / "onnx", "--no-verify")
    assert res.returncode == 0, res.stderr
    return root / "onnx", root / "best.pt"


def test_validate_script_passes_an_intact_export_with_parity(exported):
    folder, ckpt = exported
    res = script("onnx_validate.py", "--model", folder, "--checkpoint", ckpt)
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout.strip().splitlines()[-1])
    assert report["atol"] == PARITY_ATOL and 0 <= max(report["max_abs_diff"].values()) <= PARITY_ATOL
    assert report["output_shapes"]["score"] == [3]
    card = json.loads((folder / "model_card.json").read_text())
    assert report["output_shapes"]["f_query"] == [2, card["query_dim"]]
    assert report["sha256"] == {name: entry["sha256"] for name, entry in card["files"].items()}


def test_corrupt_graph_is_one_line_exit_2(exported, tmp_path, one_line_error):
    folder, _ = exported
    bad = shutil.copytree(folder, tmp_path / "bad")
    data = bytearray((bad / "head.onnx").read_bytes())
    (bad / "head.onnx").write_bytes(bytes(data[: len(data) // 3]))
    one_line_error(script("onnx_validate.py", "--model", bad), "head.onnx", "not a valid ONNX graph")


def test_graph_swapped_for_another_valid_one_is_refused(exported, tmp_path):
    folder, _ = exported
    bad = shutil.copytree(folder, tmp_path / "swapped")
    shutil.copy(bad / "query_tower.onnx", bad / "map_tower.onnx")  # a valid graph, not the recorded one
    with pytest.raises(DataError, match="map_tower.onnx does not match the sha256"):
        validate_folder(bad)


def test_checkpoint_of_other_weights_fails_parity(exported, tmp_path, write_checkpoint, one_line_error):
    folder, _ = exported
    write_checkpoint(tmp_path / "other.pt", tiny_model(1))  # same architecture, other weights
    other = str(tmp_path / "other.pt")
    cmd = ["-m", "planet_nn.cli", "validate", "--model", str(folder), "--checkpoint", other]
    res = subprocess.run(
        [sys.executable, *cmd],
        capture_output=True,
        text=True,
        timeout=300,
    )
    one_line_error(res, "differs from eager", "max abs diff")


def test_validate_passes_a_v1_export_with_offset_parity(tmp_path, write_checkpoint):
    """A v1_tiny export: shapes of score and offset, ONNX vs eager within the bound."""
    from planet_nn.export.onnx import export_onnx

    torch.manual_seed(0)
    model = build_model(preset("v1_tiny")).eval()
    export_onnx(model, tmp_path / "onnx")
    write_checkpoint(tmp_path / "best.pt", model)
    report = validate_folder(tmp_path / "onnx", tmp_path / "best.pt")
    assert report["output_shapes"]["offset"] == [3, 2] and report["output_shapes"]["score"] == [3]
    assert set(report["max_abs_diff"]) >= {"offset", "batched_vs_single"}
    assert max(report["max_abs_diff"].values()) <= PARITY_ATOL
