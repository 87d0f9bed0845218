"""``planet-nn trend``: several sets evaluations of one config in one figure and its numbers."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from planet_nn.errors import DataError, InputError
from planet_nn.trend import collect

SETS = ("in-distribution", "unseen world")


def sets_results(recall: float, best_10m_pct: float, baselines: bool) -> dict:
    """A results.json of a sets evaluation: every set's model row from the two numbers."""
    methods = {"model": {"recall@1_5m": recall, "best_n_10m_pct": best_10m_pct}}
    if baselines:
        methods["ncc"] = {"recall@1_5m": 0.1, "best_n_10m_pct": 20.0}
        methods["random"] = {"recall@1_5m": 0.02, "best_n_10m_pct": 8.0}
    return {
        "config": {"target_recall_ratio": 0.8, "target_best_n_10m_pct": 2.5},
        "sets": {name: {"methods": methods} for name in SETS},
    }


def write_run(tmp_path, name: str, data: dict):
    folder = tmp_path / name
    folder.mkdir()
    (folder / "results.json").write_text(json.dumps(data))
    return str(folder)


def test_trend_draws_each_run_against_its_x_with_baselines_of_the_last_run_that_scored_them(tmp_path):
    a = write_run(tmp_path, "a", sets_results(0.4, 5.0, baselines=True))
    b = write_run(tmp_path, "b", sets_results(0.6, 2.0, baselines=False))  # model-only
    out = tmp_path / "fig" / "trend.png"
    out.parent.mkdir()
    cmd = [sys.executable, "-m", "planet_nn.cli", "trend", a, b, "--x", "8", "16", "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    numbers = json.loads(out.with_suffix(".json").read_text())
    assert numbers["x"] == [8.0, 16.0]
    for name in SETS:
        assert numbers["sets"][name]["recall@1_5m"] == [0.4, 0.6]
        assert numbers["sets"][name]["best_n_10m_pct"] == [5.0, 2.0]
        assert numbers["sets"][name]["baselines"]["ncc"]["best_n_10m_pct"] == 20.0
    assert numbers["targets"] == {"target_recall_ratio": 0.8, "target_best_n_10m_pct": 2.5}


def test_trend_refuses_runs_that_are_not_of_one_config(tmp_path):
    a = write_run(tmp_path, "a", sets_results(0.4, 5.0, baselines=True))
    other = sets_results(0.5, 3.0, baselines=True)
    del other["sets"]["unseen world"]
    b = write_run(tmp_path, "b", other)
    with pytest.raises(DataError, match="lacks the set"):
        collect([a, b], [1, 2], "model")
    with pytest.raises(InputError, match="one x per run"):
        collect([a, a], [1], "model")
    with pytest.raises(DataError, match="no 'sad' rows"):
        collect([a], [1], "sad")
    region_run = write_run(tmp_path, "region", {"regions": {}})
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "planet_nn.cli",
            "trend",
            region_run,
            "--x",
            "1",
            "--out",
            str(tmp_path / "t.png"),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "not a sets evaluation" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1  # one line, no traceback
