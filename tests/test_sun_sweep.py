"""``planet-nn sunsweep``: each model's per-world results against the worlds' suns, one figure."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from planet_nn.errors import DataError, InputError
from planet_nn.sun_sweep import collect


def sweep_results(per_world: list[tuple[float, float, float]]) -> dict:
    """A sets evaluation's results.json with a per-world table of (sun elevation, R@1, Best N %)."""
    rows = [
        {
            "member": f"w{i:03d}",
            "orbital_sun": {"elevation_deg": el, "azimuth_deg": 90.0},
            "recall@1_5m": r,
            "best_n_10m_pct": b,
        }
        for i, (el, r, b) in enumerate(per_world)
    ]
    swept = {"model": {}, "random": {"best_n_10m_pct": 8.0}}
    reference = {"model": {}, "random": {"best_n_10m_pct": 30.0}}  # a one-world set: not plotted
    return {"sets": {"in": {"methods": reference}, "swept": {"methods": swept, "per_world": rows}}}


def write_run(tmp_path, name: str, data: dict) -> str:
    folder = tmp_path / name
    folder.mkdir()
    (folder / "results.json").write_text(json.dumps(data))
    return str(folder)


def test_sunsweep_draws_every_world_of_every_run_by_its_sun(tmp_path):
    a = write_run(tmp_path, "a", sweep_results([(53.0, 0.1, 8.0), (13.5, 0.5, 1.3), (28.8, 0.4, 1.5)]))
    b = write_run(tmp_path, "b", sweep_results([(36.6, 0.3, 2.0), (11.9, 0.2, 2.5)]))
    out = tmp_path / "fig" / "sweep.png"
    out.parent.mkdir()
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "planet_nn.cli",
            "sunsweep",
            a,
            b,
            "--labels",
            "one",
            "two",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    assert out.stat().st_size > 10_000  # a real PNG with two panels
    numbers = json.loads(out.with_suffix(".json").read_text())
    first, second = numbers["models"]
    assert first["label"] == "one" and first["sun_elevation_deg"] == [13.5, 28.8, 53.0]  # sorted by sun
    assert first["recall@1_5m"] == [0.5, 0.4, 0.1] and first["best_n_10m_pct"] == [1.3, 1.5, 8.0]
    assert second["sun_elevation_deg"] == [11.9, 36.6] and second["random_best_n_10m_pct"] == 8.0


def test_sunsweep_refuses_runs_without_per_world_suns_and_mismatched_labels(tmp_path):
    flat = write_run(tmp_path, "flat", {"sets": {"in": {"methods": {"model": {}}}}})
    with pytest.raises(DataError, match="no per-world rows"):
        collect([flat])
    ok = write_run(tmp_path, "ok", sweep_results([(20.0, 0.3, 2.0)]))
    with pytest.raises(InputError, match="one label per run"):
        collect([ok], ["a", "b"])
