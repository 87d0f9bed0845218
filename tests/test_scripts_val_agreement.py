"""scripts/val_agreement.py: the rank correlation between validation and held-out results."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "scripts"))
from val_agreement import spearman  # noqa: E402


def test_spearman_ranks_and_ties():
    assert spearman([1.0, 2.0, 3.0, 4.0], [10.0, 20.0, 30.0, 40.0]) == pytest.approx(1.0)
    assert spearman([1.0, 2.0, 3.0], [9.0, 5.0, 1.0]) == pytest.approx(-1.0)
    assert spearman([1.0, 2.0, 3.0, 4.0], [1.0, 100.0, 2.0, 3.0]) == pytest.approx(0.4)  # ranks, not values
    assert spearman([1.0, 1.0, 2.0], [1.0, 2.0, 3.0]) == pytest.approx(
        0.866025, abs=1e-6
    )  # tied ranks 0.5, 0.5


def sets_results(folder: Path, rows: dict[str, tuple[float, float]]) -> str:
    """A sets evaluation's results.json: {set: (best_n_5m_pct, best_n_10m_pct)} of the model."""
    folder.mkdir(parents=True)
    sets = {
        n: {"methods": {"model": {"best_n_5m_pct": a, "best_n_10m_pct": b}}} for n, (a, b) in rows.items()
    }
    (folder / "results.json").write_text(json.dumps({"sets": sets}))
    return str(folder)


def test_the_script_correlates_each_val_config_and_draws(tmp_path):
    rows = []
    for i, held in enumerate([1.0, 3.0, 2.0, 4.0]):  # held-out mean order: m0 < m2 < m1 < m3
        h = sets_results(tmp_path / f"h{i}", {"in": (0.5, 0.5), "u1": (9.0, held), "u2": (9.0, held + 1.0)})
        good = sets_results(tmp_path / f"g{i}", {"val": (held * 2.0, 0.0)})  # the same order
        bad = sets_results(tmp_path / f"b{i}", {"val": (-held, 0.0)})  # the reverse
        rows += ["--row", f"m{i}", h, good, bad]
    out = tmp_path / "fig.png"
    cmd = [sys.executable, str(REPO / "scripts" / "val_agreement.py"), "--val-names", "good", "bad", *rows]
    proc = subprocess.run(
        [*cmd, "--subset", "m0", "m1", "m2", "--out", str(out)], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    assert report["held_out_best_n_10m_pct"]["mean of the held-out sets"] == [1.5, 3.5, 2.5, 4.5]
    assert report["validation"]["good"]["spearman"]["mean of the held-out sets"] == pytest.approx(1.0)
    assert report["validation"]["bad"]["spearman"]["u1"] == pytest.approx(-1.0)
    assert report["validation"]["good"]["spearman_subset"]["u2"] == pytest.approx(1.0)
    assert out.stat().st_size > 10_000
    few = subprocess.run([*cmd[:5], *rows[:5]], capture_output=True, text=True)
    assert few.returncode != 0 and "at least 3 --row" in few.stderr
