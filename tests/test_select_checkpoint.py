"""scripts/select_checkpoint.py on a real run folder: real checkpoints exported to ONNX, real
dataset folders, the real sets evaluation in subprocesses."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml
from dataset_files import small_eval_base, write_dataset, write_suite

from planet_nn.models.config import preset
from planet_nn.models.registry import build_model

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "scripts" / "select_checkpoint.py"


def sets_config(root: Path, name: str, dataset: Path) -> Path:
    # the tiny checkpoints were trained on nothing, so their cards name no sun: give it
    (root / "base.yaml").write_text(yaml.safe_dump(small_eval_base(model_sun_azimuth_deg=90.0)))
    sets = {
        "base": str(root / "base.yaml"),
        "out": str(root / "unused"),
        "num_queries": 6,
        "sets": [{"name": name, "dataset": str(dataset), "zone": "val"}],
    }
    path = root / f"{name}.yaml"
    path.write_text(yaml.safe_dump(sets))
    return path


def select(*args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SCRIPT), *map(str, args)], capture_output=True, text=True, cwd=REPO, timeout=600
    )


@pytest.fixture(scope="module")
def run_and_configs(tmp_path_factory):
    """A run folder with two kept checkpoints (different weights) and two validation configs:
    a plain dataset and a two-world suite."""
    from conftest import save_tiny_checkpoint

    root = tmp_path_factory.mktemp("select_ckpt")
    write_dataset(root / "plain", seed=1, locations=6, zones=("val",))
    write_suite(root / "family", {"w000": 2, "w001": 3}, locations=6, zones=("val",))
    configs = [sets_config(root, "plain_val", root / "plain"), sets_config(root, "family", root / "family")]
    run = root / "run"
    run.mkdir()
    for seed, step in ((0, 100), (1, 200)):
        torch.manual_seed(seed)
        save_tiny_checkpoint(run / f"step_{step:06d}.pt", build_model(preset("v0_tiny")), step=step)
    return run, configs, root


def test_the_lowest_mean_over_the_configs_is_chosen_and_a_rerun_reuses_everything(run_and_configs):
    run, configs, root = run_and_configs
    work = root / "work"
    proc = select(run, "--config", *configs, "--work", work)
    assert proc.returncode == 0, proc.stderr
    selection = json.loads((work / "selection.json").read_text())
    # each checkpoint's mean, recomputed from its evaluations' own results.json files
    means = {}
    for step in ("step_000100", "step_000200"):
        per_config = []
        for config in configs:
            res = json.loads((work / step / config.stem / "results.json").read_text())
            rows = [s["methods"]["model"]["best_n_5m_pct"] for s in res["sets"].values()]
            per_config.append(sum(rows) / len(rows))
        means[step] = sum(per_config) / len(per_config)
        assert (work / step / "model" / "model_card.json").is_file()
    assert selection["chosen"] == min(means, key=means.get)
    assert {r["step"]: r["best_n_5m_pct"] for r in selection["rows"]} == pytest.approx(means)
    assert json.loads(proc.stdout.strip().splitlines()[-1])["chosen"] == selection["chosen"]
    stamps = {p: p.stat().st_mtime_ns for p in work.rglob("results.json")}
    again = select(run, "--config", *configs, "--work", work)
    assert again.returncode == 0, again.stderr
    assert {p: p.stat().st_mtime_ns for p in work.rglob("results.json")} == stamps  # nothing redone
    last = [json.loads(p.stdout.strip().splitlines()[-1]) for p in (proc, again)]
    assert last[0] == last[1]


def test_held_out_configs_and_empty_runs_are_refused(run_and_configs, tmp_path):
    run, configs, root = run_and_configs
    held = select(run, "--config", REPO / "configs" / "search" / "eval_heldout_tiny.yaml", "--work", tmp_path)
    assert held.returncode != 0 and "held-out config" in held.stderr
    write_dataset(tmp_path / "locked", seed=4, locations=6, zones=("val",), eval_only=True)
    locked = sets_config(tmp_path, "locked_val", tmp_path / "locked")
    refused = select(run, "--config", configs[0], locked, "--work", tmp_path / "w")
    assert refused.returncode != 0 and "evaluation-only data" in refused.stderr
    assert not (tmp_path / "w").exists()  # refused before anything was exported or evaluated
    (tmp_path / "empty").mkdir()
    empty = select(tmp_path / "empty", "--config", configs[0], "--work", tmp_path / "w")
    assert empty.returncode != 0 and "no step_*.pt" in empty.stderr


def test_search_overrides_reach_every_evaluation_and_its_folder_name(run_and_configs):
    run, configs, root = run_and_configs
    work = root / "work_refined"
    proc = select(run, "--config", configs[0], "--work", work, "--search", "refine_top=2")
    assert proc.returncode == 0, proc.stderr
    for step in ("step_000100", "step_000200"):
        folder = work / step / f"{configs[0].stem}_refine_top-2"
        res = json.loads((folder / "results.json").read_text())
        assert res["config"]["base_overrides"].count("refine_top=2") == 1
        member = json.loads((folder / "plain_val" / "plain" / "results.json").read_text())
        assert member["config"]["refine_top"] == 2  # the search that ran, not only its name
    assert json.loads((work / "selection.json").read_text())["search"] == ["refine_top=2"]
    bad = select(run, "--config", configs[0], "--work", root / "w_bad", "--search", "refine_top")
    assert bad.returncode != 0 and "key=value" in bad.stderr
