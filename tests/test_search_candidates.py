"""v1 on a real generated zone: ``planet-nn candidates`` (file, resume, fingerprints, index)
and the v1 evaluation table (``evaluate.py`` with a v1 config), the twin renderer for real."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import save_tiny_checkpoint
from test_data_generate import REPO, SMALL, TINY

from planet_nn.data.twin_views import TwinViewRenderer
from planet_nn.errors import DataError, InputError
from planet_nn.evaluation_v1 import VALIDITY
from planet_nn.search.candidates import (
    candidate_grid,
    candidate_index,
    candidate_spec,
    ensure_candidates,
    fixed_heading_deg,
    location_area,
    parts_dir,
)
from planet_nn.search.candidates_file import load_candidates

HW = (72, 128)
ENV = {**os.environ, "OMP_NUM_THREADS": "1"}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    """A real dataset of 4 test locations on an 80 m zone (rendered in a few seconds)."""
    from planet_nn.config import load_config
    from planet_nn.data.config import DataConfig
    from planet_nn.data.generate import generate

    root = tmp_path_factory.mktemp("data")
    generate(load_config(DataConfig, TINY, [*SMALL, "zones={test: 4}"]), root, progress=False)
    return root


def _v1_model(seed: int):
    from planet_nn.models.config import preset
    from planet_nn.models.registry import build_model

    torch.manual_seed(seed)
    return build_model(preset("v1_tiny")).eval()


def test_candidate_file_round_trip_and_index(dataset, tmp_path):
    spec = candidate_spec(dataset, "test", 7.0, HW)
    x0, y0, x1, y1 = location_area(dataset, "test")  # about 29 m x 30 m: 4 x 4 cells of 7 m
    assert spec["region_m"] == [x0, y0, x1, y1] and spec["yaw_deg"] == 0.0
    path = tmp_path / "c.npz"
    cands, rendered = ensure_candidates(path, spec, part_size=2, progress=False)
    g = spec["grid"]
    assert rendered and len(cands) == g["rows"] * g["cols"] == 16 and not parts_dir(path).exists()
    assert cands.views.shape == (16, 4, *HW) and cands.views.dtype == np.uint8
    # row-major from the north-west corner, inside the rover locations' area
    assert cands.xy_m[0, 0] < cands.xy_m[1, 0] and cands.xy_m[0, 1] > cands.xy_m[-1, 1]
    assert (cands.xy_m >= [x0, y0]).all() and (cands.xy_m <= [x1, y1]).all()
    # the views are the twin world's at each candidate, as the renderer gives them
    again = TwinViewRenderer(dataset, "test", HW).render(cands.xy_m[[0, 15]])
    np.testing.assert_array_equal(again, cands.views[[0, 15]])
    back = load_candidates(path)
    np.testing.assert_array_equal(back.views, cands.views)
    assert back.meta == cands.meta
    # the runtime reads the same file
    from planet_nn.runtime.localise import read_candidates

    got = read_candidates(path, HW)
    np.testing.assert_array_equal(got.views, cands.views)
    np.testing.assert_array_equal(got.xy_m, cands.xy_m)
    # a finished file is reused; the map index is built once per model and views
    assert ensure_candidates(path, spec, progress=False)[1] is False
    model = _v1_model(0)
    index, ipath, built = candidate_index(model, cands, path, progress=False)
    with torch.inference_mode():
        direct = model.project_map(model.encode_map(torch.from_numpy(cands.views[:3] / 255.0).float()))
    np.testing.assert_allclose(index.proj[:3], direct.numpy(), rtol=1e-4, atol=1e-5)
    assert (
        built and ipath.parent == tmp_path and candidate_index(model, cands, path, progress=False)[2] is False
    )
    other = candidate_index(_v1_model(1), cands, path, progress=False)
    assert other[1] != ipath and other[2]


def test_candidates_refuse_other_twin_files_and_specs(dataset, tmp_path):
    data = tmp_path / "data"
    shutil.copytree(dataset, data)
    path = tmp_path / "c.npz"
    spec = candidate_spec(data, "test", 10.0, HW)
    ensure_candidates(path, spec, progress=False)
    other_step = candidate_spec(data, "test", 15.0, HW)
    with pytest.raises(DataError, match=r"step_m 10.0 != 15.0"):
        ensure_candidates(path, other_step, progress=False)
    # the evaluation takes a file of another step or region, but not of another model size
    assert ensure_candidates(path, other_step, progress=False, keys=VALIDITY)[0].meta["step_m"] == 10.0
    with pytest.raises(DataError, match=r"input_hw \[72, 128\] != \[64, 96\]"):
        ensure_candidates(path, candidate_spec(data, "test", 10.0, (64, 96)), progress=False, keys=VALIDITY)
    with (data / "rig.yaml").open("a") as f:  # the cameras the twin views were rendered with changed
        f.write("# edited\n")
    with pytest.raises(DataError, match="twin files"):
        ensure_candidates(path, candidate_spec(data, "test", 10.0, HW), progress=False)


def test_fixed_heading_and_bad_regions(dataset):
    assert fixed_heading_deg(np.array([90.0, 90.0, 450.0]), "z") == 90.0
    with pytest.raises(InputError, match="headings vary"):
        fixed_heading_deg(np.array([0.0, 0.0, 30.0]), "z")
    with pytest.raises(InputError, match="holds no 5 m cell"):
        candidate_spec(dataset, "test", 5.0, HW, region=(10.0, 10.0, 12.0, 40.0))
    xy, rows, cols = candidate_grid((0.0, 0.0, 20.0, 10.0), 5.0)
    assert (rows, cols) == (2, 4) and xy[0].tolist() == [2.5, 7.5]


def test_candidates_command_resumes_after_sigkill(dataset, tmp_path):
    out = tmp_path / "c.npz"
    cmd = [sys.executable, "-m", "planet_nn.cli", "candidates", "--data", str(dataset), "--out", str(out)]
    cmd += ["--input-hw", *map(str, HW), "--step-m", "3", "--part-size", "5", "--quiet"]
    proc = subprocess.Popen(cmd, cwd=REPO, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    first, second = parts_dir(out) / "part_00000.npz", parts_dir(out) / "part_00001.npz"
    deadline = time.time() + 120
    while not second.exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert second.exists() and not out.exists(), "killed while rendering"
    # mark the first part: a resumed run must take it as it is, not render it again
    part = dict(np.load(first))
    part["views"] = np.zeros_like(part["views"])
    np.savez(first, **part)
    ckpt = tmp_path / "v1.pt"  # the resumed run also stores this model's map index
    save_tiny_checkpoint(ckpt, _v1_model(0))
    done = subprocess.run(
        [*cmd, "--model", str(ckpt)], cwd=REPO, env=ENV, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    assert summary["index_built"] and Path(summary["index"]).parent == tmp_path
    cands = load_candidates(out)
    assert summary["count"] == len(cands) == 81 and not parts_dir(out).exists()  # 9 x 9 cells of 3 m
    assert not cands.views[:5].any() and cands.views[5:].reshape(76, -1).std(1).min() > 1
    np.testing.assert_array_equal(
        TwinViewRenderer(dataset, "test", HW).render(cands.xy_m[-2:]), cands.views[-2:]
    )


def test_evaluate_v1_writes_one_table_with_v0_and_baselines(dataset, tmp_path):
    ckpt = tmp_path / "v1.pt"
    save_tiny_checkpoint(ckpt, _v1_model(0))
    out = tmp_path / "e"
    cmd = [sys.executable, "evaluate.py", "--config", "configs/search/eval_v1_tiny.yaml", "--out", str(out)]
    cmd += ["--checkpoint", str(ckpt), "--v0-model", "models/v0_tiny", "--quiet", f"dataset={dataset}"]
    cmd += ["methods=[model, ncc, random]", "grid.step_m=10.0", "overlay_queries=1"]
    cmd += ["regions=[{name: zone, size_m: null, num_queries: 3}]", "v1.step_m=5.0"]
    cmd += ["v1.hybrid.top_n=2", "v1.hybrid.max_iterations=2", "v1.hybrid_queries=2", "v1.tracks_queries=1"]
    proc = subprocess.run(cmd, cwd=REPO, env=ENV, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    res = json.loads((out / "results.json").read_text())
    region = res["regions"]["zone"]
    assert [r["method"] for r in region["table"]] == [
        "v0",
        "v1_first",
        "v1_offset",
        "v1_hybrid",
        "ncc",
        "random",
    ]
    table = {r["method"]: r for r in region["table"]}
    # every method on the same queries: the v0 protocol's and the v1 rows'
    assert region["query_ids"] == region["grid_protocol"]["query_ids"] and len(region["query_ids"]) == 3
    truth = np.array(region["query_xy_m"])
    for method, pq in region["per_query"].items():
        xy = np.array(pq["xy_m"])
        err = np.hypot(*(xy - truth[: len(xy)]).T)
        np.testing.assert_allclose(err, pq["error_m"], atol=1e-9)
        assert table[method]["within_10m"] == np.mean(err <= 10.0) and table[method]["n_queries"] == len(xy)
        assert table[method]["error_median_m"] == pytest.approx(np.median(err))
    assert res["candidates"]["rendered_now"] and res["candidates"]["render_seconds"] > 0
    cands = load_candidates(out / "candidates_test.npz")
    first = np.array(region["per_query"]["v1_first"]["xy_m"])
    assert all(np.isclose(cands.xy_m, p).all(1).any() for p in first), "the first pass picks a candidate"
    n_first = region["v1_candidates"]  # those inside the area the queries come from
    assert 0 < n_first <= len(cands) and table["v1_first"]["rendered_per_query"] == 0
    assert table["v1_first"]["scored_per_query"] == n_first
    # the hybrid search rendered new candidates (1 + 4 per step) inside the loop, and says so
    hybrid = region["hybrid"]
    assert len(hybrid) == table["v1_hybrid"]["n_queries"] == 2
    for h in hybrid:
        steps = sum(min(len(t["path_xy_m"]), 2) for t in h["tracks"])  # renders happen once per step
        assert h["n_rendered"] == 5 * steps and h["n_scored"] == n_first + h["n_rendered"]
        assert h["seconds"] > 0 and h["xy_m"] == h["tracks"][0]["estimate_xy_m"]
    assert table["v1_hybrid"]["rendered_per_query"] == np.mean([h["n_rendered"] for h in hybrid])
    text = (out / "table.md").read_text()
    for label in ("v0 (top-down vs orbital)", "v1 first pass", "v1 + offset", "v1 hybrid", "| ncc |"):
        assert label in text
    for fig in ("error_cdf_zone.png", "tracks_zone.png", "best_n.png", "overlay_zone.png"):
        assert (out / fig).stat().st_size > 0, fig
