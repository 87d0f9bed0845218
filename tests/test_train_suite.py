"""Training on several worlds (suites, lists of roots), refusing evaluation-only data, and the
training-curve figure; on real dataset folders and real subprocesses."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from dataset_files import write_dataset, write_suite
from test_train_cli import SMALL as TRAIN_SMALL

from planet_nn.data.datasets import ConcatPairDataset, pair_dataset, synthetic_zone
from planet_nn.data.pairs import PairConfig
from planet_nn.data.roots import training_roots, world_params
from planet_nn.data.suite import is_eval_only
from planet_nn.errors import DataError

REPO = Path(__file__).resolve().parents[1]
SMALL = [a for a in TRAIN_SMALL if not a.startswith("data.synthetic")]  # real folders instead


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "planet_nn.cli", *args],
        capture_output=True,
        text=True,
        cwd=REPO,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
        timeout=300,
    )


def test_roots_expand_suites_and_lists(tmp_path):
    suite = write_suite(tmp_path / "family", {"w000": 1, "w001": 2})
    single = write_dataset(tmp_path / "one", seed=3, eval_only=False)
    assert training_roots(str(suite)) == [suite / "w000", suite / "w001"]
    assert training_roots([str(single), str(suite)]) == [single, suite / "w000", suite / "w001"]
    assert [w["seed"] for w in world_params(suite)] == [1, 2]
    assert not is_eval_only(suite) and not is_eval_only(single)
    with pytest.raises(DataError, match="empty list"):
        training_roots([])


def test_eval_only_data_is_refused(tmp_path):
    held_suite = write_suite(tmp_path / "heldout_world", {"w000": 5}, eval_only=True)
    held_one = write_dataset(tmp_path / "heldout_sun", seed=6, eval_only=True)
    ok = write_dataset(tmp_path / "ok", seed=7)
    assert is_eval_only(held_suite) and is_eval_only(held_suite / "w000") and is_eval_only(held_one)
    for root in (str(held_suite), [str(ok), str(held_one)]):
        with pytest.raises(DataError, match="evaluation-only"):
            training_roots(root)
    # a member marked eval-only inside a suite that is not marked is still refused
    mixed = write_suite(tmp_path / "mixed", {"a": 8, "b": 9})
    manifest = json.loads((mixed / "b" / "manifest.json").read_text())
    (mixed / "b" / "manifest.json").write_text(json.dumps({**manifest, "eval_only": True}))
    with pytest.raises(DataError, match="evaluation-only"):
        training_roots(str(mixed))


def test_concat_pairs_stay_inside_their_world():
    zones = [synthetic_zone("train", n_locations=12, square_px=32, seed=s) for s in (0, 1)]
    ds = pair_dataset(zones, "v0", PairConfig(), (32, 32), seed=0, max_pairs=10)
    assert isinstance(ds, ConcatPairDataset) and len(ds) == 10  # 5 pairs from each world
    assert [len(p) for p in ds.parts] == [5, 5]
    for k in range(len(ds)):
        part, local = (0, k) if k < 5 else (1, k - 5)
        q, _ = ds.parts[part].images(local)
        np.testing.assert_array_equal(ds[k]["query"].numpy() > 0, q > 0)
        assert int(ds[k]["index"]) == k
    ds.set_epoch(1)
    assert len(ds) == 10


def test_train_cli_on_a_suite_and_a_list_and_refuses_held_out(tmp_path, one_line_error):
    family = write_suite(tmp_path / "family", {"w000": 1, "w001": 2})
    extra = write_dataset(tmp_path / "extra", seed=3)
    held = write_suite(tmp_path / "heldout", {"w000": 4}, eval_only=True)
    cfg = "configs/model/v0_tiny.yaml"

    out = tmp_path / "run"
    roots = f"data.root=[{family}, {extra}]"
    proc = run_cli("train", "--config", cfg, "--out", str(out), "train.steps=2", roots, *SMALL)
    assert proc.returncode == 0, proc.stderr
    val = [json.loads(ln) for ln in (out / "metrics.jsonl").read_text().splitlines() if '"val"' in ln]
    assert val and val[-1]["pairs"] == 16  # max_val_pairs split over the 3 worlds: 6 + 5 + 5
    png = out / "curves.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    png.unlink()
    proc = run_cli("curves", str(out))
    assert proc.returncode == 0, proc.stderr
    assert png.is_file() and Path(proc.stdout.strip()) == png
    overlay = tmp_path / "overlay.png"
    for _ in range(2):  # an overlay is redrawn over the one a README command made before
        proc = run_cli("curves", str(out), str(out), "--out", str(overlay), "--labels", "a", "b")
        assert proc.returncode == 0, proc.stderr
    assert overlay.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    for root in (str(held), f"[{extra}, {held}]"):
        err = one_line_error(
            run_cli("train", "--config", cfg, "--out", str(tmp_path / "no"), f"data.root={root}", *SMALL)
        )
        assert "evaluation-only" in err and "heldout" in err
    assert not (tmp_path / "no" / "last.pt").exists()

    err = one_line_error(run_cli("curves", str(tmp_path / "missing_run")))
    assert "missing_run" in err


def test_describe_roots_gives_the_drawn_ranges(tmp_path):
    from planet_nn.data.roots import describe_roots

    suite = write_suite(tmp_path / "family", {"w000": 1, "w001": 5})
    single = write_dataset(tmp_path / "one", seed=3)
    d = describe_roots([str(suite), str(single)])
    assert d[0]["worlds"] == 2 and d[0]["ranges"]["seed"] == [1.0, 5.0]
    assert d[1] == {"root": str(single)}


def test_describe_roots_groups_members_named_one_by_one_with_their_own_ranges(tmp_path):
    """A recipe that names some members of a suite (configs/model/v1_tiny.yaml) gets one card
    entry for them, with the ranges of those members only."""
    from planet_nn.data.roots import describe_roots

    suite = write_suite(tmp_path / "family", {"w000": 1, "w001": 5, "w002": 9})
    single = write_dataset(tmp_path / "one", seed=3)
    d = describe_roots([str(suite / "w000"), str(single), str(suite / "w001")])
    stray = describe_roots([str(suite / "not_a_member")])
    assert stray == [{"root": str(suite / "not_a_member")}]
    assert d[0] == {
        "root": str(suite),
        "worlds": 2,
        "members": ["w000", "w001"],
        "ranges": {"seed": [1.0, 5.0]},
    }
    assert d[1] == {"root": str(single)}
    assert len(d) == 2
