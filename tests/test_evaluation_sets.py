"""The held-out table: pooling, targets and the sun slice (pure parts), and the end-to-end run."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from planet_nn.errors import ConfigError, InputError
from planet_nn.evaluation_sets import (
    EvalSetConfig,
    EvalSetsConfig,
    _sun_slice,
    _targets,
    evaluate_sets,
    format_tables,
    pool_queries,
    set_members,
)

D = [0.0, 5.0, 10.0]


def _summary(best_5, best_10, n_cand=100, err=3.0):
    best = np.stack([np.zeros(len(best_5)), best_5, best_10], 1).astype(float)
    return pool_queries(best, best / n_cand, np.full(len(best_5), err), D)


def test_pool_reports_ranks_percent_recall_and_median():
    s = _summary(np.array([1.0, 1.0, 3.0, np.nan]), np.array([1.0, 1.0, 2.0, 4.0]), n_cand=200)
    assert s["n_queries"] == 4 and s["best_n_5m"] == pytest.approx(5 / 3)
    assert s["best_n_10m_pct"] == pytest.approx(100 * 2 / 200)
    assert s["recall@1_5m"] == 0.5 and s["top1_error_median_m"] == 3.0


def test_targets_compare_each_held_out_set_with_the_first():
    cfg = EvalSetsConfig(sets=[EvalSetConfig("in"), EvalSetConfig("out_a"), EvalSetConfig("out_b")])
    ones = np.ones(10)
    pooled = {
        "in": {"methods": {"model": _summary(ones, ones)}},
        # R@1 0.9 of in-distribution, Best N @10 m 2% of 100, beats random: met
        "out_a": {
            "methods": {
                "model": _summary(np.r_[np.ones(9), 5.0], 2 * ones),
                "random": _summary(50 * ones, 20 * ones),
            }
        },
        # R@1 half of in-distribution and Best N @10 m 5%: missed
        "out_b": {"methods": {"model": _summary(np.r_[np.ones(5), 9 * np.ones(5)], 5 * ones)}},
    }
    t = _targets(cfg, pooled)
    assert t["out_a"]["all_ok"] and t["out_a"]["beats"] == {"random": True}
    assert not t["out_b"]["all_ok"] and t["out_b"]["recall_ratio"] == pytest.approx(0.5)
    text = format_tables({"sets": {k: {**v, "sun_slice": []} for k, v in pooled.items()}, "targets": t})
    assert "| out_a | model | 10 |" in text and "met" in text and "missed: R@1 ratio 0.50" in text


def test_a_second_reference_gets_no_targets_and_divides_every_held_out_r_at_1():
    cfg = EvalSetsConfig(
        sets=[EvalSetConfig("in"), EvalSetConfig("in4", reference=True), EvalSetConfig("out")]
    )
    ones = np.ones(10)
    pooled = {
        "in": {"methods": {"model": _summary(ones, ones)}},  # R@1 1.0
        "in4": {"methods": {"model": _summary(np.r_[np.ones(5), 9 * np.ones(5)], ones)}},  # R@1 0.5
        "out": {"methods": {"model": _summary(np.r_[np.ones(4), 9 * np.ones(6)], 2 * ones)}},  # R@1 0.4
    }
    t = _targets(cfg, pooled)
    assert set(t) == {"out"}  # a reference is not judged
    assert t["out"]["recall_ratio"] == pytest.approx(0.4) and not t["out"]["recall_ok"]  # against the first
    assert t["out"]["recall_ratio_by_reference"] == {"in": pytest.approx(0.4), "in4": pytest.approx(0.8)}
    text = format_tables({"sets": {k: {**v, "sun_slice": []} for k, v in pooled.items()}, "targets": t})
    assert "| set | R@1 5 m / in's | R@1 5 m / in4's |" in text and "| out | 0.40 | 0.80 |" in text
    assert "| in4 | model | 10 | 5.0 | 1.0 | 5.0 | 1.0 | 0.50 | 3.0 m |  |" in text  # a row, no verdict
    # with one reference there is no ratio table
    one = EvalSetsConfig(sets=[EvalSetConfig("in"), EvalSetConfig("out")])
    t1 = _targets(one, {k: pooled[k] for k in ("in", "out")})
    assert "recall_ratio_by_reference" not in t1["out"]
    assert "R@1 5 m / in's" not in format_tables({"sets": {}, "targets": t1})
    with pytest.raises(ConfigError, match="references come first"):
        EvalSetsConfig(sets=[EvalSetConfig("in"), EvalSetConfig("out"), EvalSetConfig("in4", reference=True)])


def test_sun_slice_bins_by_elevation():
    best = np.stack([np.zeros(4), [1.0, 1.0, 1.0, 9.0], [1.0, 1.0, 1.0, 9.0]], 1)
    err = np.array([1.0, 2.0, 3.0, 40.0])
    # two members of two queries each; R@1 at 5 m: 1 on the first, 0.5 on the second
    members = {"best_n": best, "frac": best / 10, "err": err}
    model = {k: [v[:2], v[2:]] for k, v in members.items()}
    rows = _sun_slice(model, np.array([12.0, 15.0, 30.0, 50.0]), [10.0, 20.0, 40.0, 60.0], D)
    assert [r["n_queries"] for r in rows] == [2, 1, 1]
    assert [r["recall@1_5m"] for r in rows] == [1.0, 1.0, 0.0]
    # a hit on the world that misses half is +0.5 on it; a hit on the world that never misses, 0
    assert [r["recall@1_5m_vs_world"] for r in rows] == [0.0, 0.5, -0.5]


def test_config_checks():
    with pytest.raises(ConfigError):
        EvalSetsConfig(sets=[])
    with pytest.raises(ConfigError):
        EvalSetsConfig(sets=[EvalSetConfig("a"), EvalSetConfig("a")])
    with pytest.raises(ConfigError):
        EvalSetsConfig(sets=[EvalSetConfig("a")], sun_bins_deg=[20.0, 10.0])
    with pytest.raises(ConfigError, match="num_queries"):
        EvalSetConfig("a", num_queries=0)


def test_a_set_takes_some_members_of_a_suite_in_its_order(tmp_path):
    from dataset_files import write_dataset, write_suite

    write_suite(tmp_path / "fam", {"w000": 1, "w001": 2, "w002": 3}, locations=2, zones=("val",))
    names = [m.name for m in set_members(EvalSetConfig("a", str(tmp_path / "fam"), "val", ["w002", "w000"]))]
    assert names == ["w000", "w002"]
    assert len(set_members(EvalSetConfig("a", str(tmp_path / "fam"), "val"))) == 3
    with pytest.raises(InputError, match="no member w009"):
        set_members(EvalSetConfig("a", str(tmp_path / "fam"), "val", ["w000", "w009"]))
    write_dataset(tmp_path / "one", seed=1, locations=2, zones=("val",))
    with pytest.raises(InputError, match="no member w000"):  # a plain dataset is its own one member
        set_members(EvalSetConfig("a", str(tmp_path / "one"), "val", ["w000"]))
    with pytest.raises(ConfigError):
        EvalSetConfig("a", members=[])


def test_evaluate_py_over_sets_pools_a_suite_and_slices_by_sun(tmp_path, write_checkpoint):
    """``evaluate.py`` with a ``sets:`` config, on real dataset folders and a real checkpoint."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    import yaml
    from dataset_files import write_dataset, write_suite

    from planet_nn.models.config import preset
    from planet_nn.models.registry import build_model

    repo = Path(__file__).resolve().parents[1]
    write_dataset(tmp_path / "in", seed=1, locations=8, zones=("test",), sun_deg=(30.0, 90.0))
    write_suite(
        tmp_path / "held",
        {"w000": 2, "w001": 3},
        eval_only=True,
        locations=8,
        zones=("test",),
        sun_deg=(15.0, 240.0),
    )
    suite = json.loads((tmp_path / "held" / "suite.json").read_text())  # what w001 was drawn with
    suite["worlds"][1].update(orbital_sun={"elevation_deg": 15.0, "azimuth_deg": 240.0}, crater_density_x=5.0)
    (tmp_path / "held" / "suite.json").write_text(json.dumps(suite))
    ckpt = tmp_path / "model.pt"
    write_checkpoint(ckpt, build_model(preset("v0_tiny", objective="contrastive", pool_grid=2)))
    base = {
        "methods": ["model", "ncc", "random"],
        "grid": {"window_m": 50.0, "step_m": 25.0},
        "zone_margin_m": 25.0,
        "figures": False,
    }
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(base))
    sets = {
        "base": str(tmp_path / "base.yaml"),
        "out": str(tmp_path / "out"),
        "num_queries": 6,
        "sets": [
            {"name": "in", "dataset": str(tmp_path / "in")},
            {"name": "held out", "dataset": str(tmp_path / "held"), "num_queries": 4},  # its own
        ],
    }
    (tmp_path / "sets.yaml").write_text(yaml.safe_dump(sets))
    proc = subprocess.run(
        [
            sys.executable,
            "evaluate.py",
            "--config",
            str(tmp_path / "sets.yaml"),
            "--checkpoint",
            str(ckpt),
            "--quiet",
            'base_overrides=["sun_align=true", "model_sun_azimuth_deg=90"]',
        ],
        capture_output=True,
        text=True,
        cwd=repo,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    res = json.loads((tmp_path / "out" / "results.json").read_text())
    held = res["sets"]["held out"]
    assert held["members"] == ["w000", "w001"] and held["methods"]["model"]["n_queries"] == 4  # 2 + 2
    assert [r["n_queries"] for r in held["sun_slice"]] == [4, 0, 0]  # all under the 15 deg sun
    assert [r["n_queries"] for r in res["sets"]["in"]["sun_slice"]] == [0, 6, 0]
    assert set(res["targets"]["held out"]["beats"]) == {"ncc", "random"}
    assert (tmp_path / "out" / "held_out" / "w001" / "results.json").is_file()
    # the sun alignment: the held-out map's sun from 240 deg is turned twice, the 90 deg one not
    assert held["sun_quarter_turns"] == [2, 2] and res["sets"]["in"]["sun_quarter_turns"] == [0]
    assert "held out [2]" in (tmp_path / "out" / "table.md").read_text()
    table = (tmp_path / "out" / "table.md").read_text()
    assert "| held out | ncc | 4 |" in table and "| held out | 10-20 deg | 4 |" in table
    # per world, beside what each was drawn with (a one-dataset set has no such rows)
    assert [r["n_queries"] for r in held["per_world"]] == [2, 2] and "per_world" not in res["sets"]["in"]
    assert "| held out | w000 | - | - | 2 |" in table
    assert "| held out | w001 | 15.0 deg from 240 deg | 5.00x K | 2 |" in table
    # which model made these numbers: its path and the sha256 of its weights, also per member
    from planet_nn.search.adapters import load_model
    from planet_nn.search.torch_index import scorer_hash

    assert res["model"] == {"source": str(ckpt), "fingerprint": scorer_hash(load_model(ckpt))}
    member = json.loads((tmp_path / "out" / "held_out" / "w001" / "results.json").read_text())
    assert member["model"] == res["model"]


def test_queries_are_sliced_by_their_suns_azimuth_from_the_maps(tmp_path):
    """A real sets evaluation (the shipped ONNX model on onnxruntime, real dataset folders):
    each member's queries land in the bin of |rover sun azimuth - its map's sun azimuth|."""
    import json
    from pathlib import Path

    import yaml
    from dataset_files import small_eval_base, write_suite

    from planet_nn.search.adapters import load_model_as

    write_suite(tmp_path / "fam", {"w000": 1, "w001": 2}, locations=6, zones=("val",), sun_deg=(30.0, 90.0))
    sidecar = tmp_path / "fam" / "w001" / "zones" / "val_orbital.json"
    record = json.loads(sidecar.read_text())
    record["sun"]["azimuth_deg"] = 55.0  # this map lit 35 deg from where its rover's sun stands
    sidecar.write_text(json.dumps(record))
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(small_eval_base()))
    cfg = EvalSetsConfig(
        base=str(tmp_path / "base.yaml"),
        out=str(tmp_path / "out"),
        num_queries=6,
        sets=[EvalSetConfig("fam", str(tmp_path / "fam"), "val")],
        sun_offset_bins_deg=[0.0, 10.0, 30.0, 40.0],
    )
    model = load_model_as(Path(__file__).resolve().parents[1] / "models" / "v0_tiny", "v0", "--onnx")
    res = evaluate_sets(cfg, scorer=model, progress=False)
    rows = res["sets"]["fam"]["sun_offset_slice"]
    assert [r["sun_azimuth_offset_deg"] for r in rows] == [[0.0, 10.0], [10.0, 30.0], [30.0, 40.0]]
    assert [r["n_queries"] for r in rows] == [3, 0, 3]  # w000 under its map's sun, w001 35 deg off
    per_world = {w["member"]: w for w in res["sets"]["fam"]["per_world"]}
    assert rows[2]["recall@1_5m"] == per_world["w001"]["recall@1_5m"]
    assert rows[0]["recall@1_5m_vs_world"] == rows[2]["recall@1_5m_vs_world"] == 0.0  # one world a bin
    table = (tmp_path / "out" / "table.md").read_text()
    assert "| fam | 30-40 deg | 3 | " in table and "rover sun azimuth from the map's" in table
    # every rover faces north: all in the first heading bin, and no heading table
    assert [r["n_queries"] for r in res["sets"]["fam"]["heading_slice"]] == [6, 0, 0]
    assert "cameras off the image axes" not in table
    assert "| R@1 vs its world |" in table


def test_cameras_off_the_axes_fold_the_heading_to_0_45_deg():
    from planet_nn.evaluation_sets import _camera_axis_offsets

    off = _camera_axis_offsets([0.0, 37.0, 120.0, 200.0, 315.0, -44.0, 90.0])
    np.testing.assert_allclose(off, [0.0, 37.0, 30.0, 20.0, 45.0, 44.0, 0.0], atol=1e-9)
    assert (off < 45.0).all()  # 45 deg off counts in the bin below 45


def test_a_rerun_reads_back_members_evaluated_alike_and_evaluates_changed_ones(tmp_path, capsys):
    """A real sets evaluation (the shipped ONNX model, real dataset folders) run again: each
    member with the same config, model and data is read back, not evaluated; a changed config
    value, a changed dataset, a half-written member and ``fresh`` each evaluate afresh."""
    import json
    from pathlib import Path

    import yaml
    from dataset_files import small_eval_base, write_suite

    from planet_nn.search.adapters import load_model_as

    write_suite(tmp_path / "fam", {"w000": 1, "w001": 2}, locations=6, zones=("val",), sun_deg=(30.0, 90.0))
    (tmp_path / "base.yaml").write_text(yaml.safe_dump(small_eval_base()))
    out = tmp_path / "out"
    cfg = EvalSetsConfig(
        base=str(tmp_path / "base.yaml"),
        out=str(out),
        num_queries=6,
        sets=[EvalSetConfig("fam", str(tmp_path / "fam"), "val")],
    )
    model = load_model_as(Path(__file__).resolve().parents[1] / "models" / "v0_tiny", "v0", "--onnx")
    members = {m: out / "fam" / m / "results.json" for m in ("w000", "w001")}

    def written() -> dict[str, int]:
        return {m: p.stat().st_mtime_ns for m, p in members.items()}

    first = evaluate_sets(cfg, scorer=model, progress=False)
    before = written()
    assert all((out / "fam" / m / "evaluated.json").is_file() for m in members)
    capsys.readouterr()
    again = evaluate_sets(cfg, scorer=model, progress=False)
    assert written() == before and capsys.readouterr().out.count("reused") == 2
    assert json.dumps(again["sets"], sort_keys=True) == json.dumps(first["sets"], sort_keys=True)
    # a different member config (the seed that picks the queries): both evaluated again
    evaluate_sets(dataclasses.replace(cfg, base_overrides=["seed=1"]), scorer=model, progress=False)
    after_seed = written()
    assert all(after_seed[m] != before[m] for m in members)
    # w001's data changed (its manifest): only w001 again
    manifest = tmp_path / "fam" / "w001" / "manifest.json"
    manifest.write_text(manifest.read_text().replace("{", '{"note": "regenerated", ', 1))
    evaluate_sets(dataclasses.replace(cfg, base_overrides=["seed=1"]), scorer=model, progress=False)
    now = written()
    assert now["w000"] == after_seed["w000"] and now["w001"] != after_seed["w001"]
    # a member whose stamp is gone (crashed before it was written), and fresh=True
    (out / "fam" / "w000" / "evaluated.json").unlink()
    evaluate_sets(dataclasses.replace(cfg, base_overrides=["seed=1"]), scorer=model, progress=False)
    assert written()["w000"] != now["w000"]
    now = written()
    evaluate_sets(
        dataclasses.replace(cfg, base_overrides=["seed=1"]), scorer=model, progress=False, fresh=True
    )
    assert all(written()[m] != now[m] for m in members)
