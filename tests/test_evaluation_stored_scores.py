"""Ensembles ranked from stored scores: equal to evaluating the ensemble itself.

Real exported models on real onnxruntime, real dataset folders, the real sets evaluation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from dataset_files import small_eval_base, write_dataset, write_suite

from planet_nn.config import load_config
from planet_nn.errors import DataError, InputError
from planet_nn.evaluation_sets import EvalSetsConfig, evaluate_sets
from planet_nn.export.ensemble import build_ensemble
from planet_nn.search.adapters import load_model_as
from planet_nn.stored_scores import TurnsDiffer, ensemble_sets, read_evaluation

REPO = Path(__file__).resolve().parents[1]
MEMBERS = [REPO / "models" / "v0_tiny", REPO / "models" / "v0_tiny_worlds"]


@pytest.fixture(scope="module")
def sets_config(tmp_path_factory) -> Path:
    """A plain dataset and a two-world suite, the model alone, candidates every 5 m."""
    import yaml

    root = tmp_path_factory.mktemp("stored")
    write_dataset(root / "one", seed=1, locations=6, zones=("val",))
    write_suite(root / "fam", {"w000": 2, "w001": 3}, locations=6, zones=("val",))
    (root / "base.yaml").write_text(yaml.safe_dump(small_eval_base(sun_align=True)))
    sets = {
        "base": str(root / "base.yaml"),
        "out": str(root / "unused"),
        "num_queries": 6,
        "sets": [
            {"name": "one", "dataset": str(root / "one"), "zone": "val"},
            {"name": "a family", "dataset": str(root / "fam"), "zone": "val"},
        ],
    }
    (root / "sets.yaml").write_text(yaml.safe_dump(sets))
    return root / "sets.yaml"


def evaluate(sets_config: Path, model: Path, out: Path, *overrides: str) -> dict:
    cfg = load_config(EvalSetsConfig, sets_config, [f"out={out}", *overrides])
    return evaluate_sets(cfg, scorer=load_model_as(model, "v0", "--onnx"), progress=False)


@pytest.fixture(scope="module")
def evaluated(sets_config, tmp_path_factory) -> dict[str, Path]:
    """Each member, and their 1 : 3 ensemble, evaluated for real on the sets config."""
    root = tmp_path_factory.mktemp("evals")
    ens = build_ensemble([str(m) for m in MEMBERS], root / "ensemble", weights=[1.0, 3.0])
    runs = {"a": MEMBERS[0], "b": MEMBERS[1], "ens": Path(ens)}
    for name, model in runs.items():
        evaluate(sets_config, model, root / name)
    return {name: root / name for name in runs}


def model_rows(results_dir: Path) -> dict[str, dict]:
    import json

    sets = json.loads((results_dir / "results.json").read_text())["sets"]
    return {name: s["methods"]["model"] for name, s in sets.items()}


def test_stored_scores_give_the_ensembles_own_rows(evaluated):
    a, b = read_evaluation(evaluated["a"]), read_evaluation(evaluated["b"])
    assert set(a.sets) == {"one", "a family"} and set(a.sets["a family"]) == {"w000", "w001"}
    combined = ensemble_sets([a, b], weights=[1.0, 3.0])
    truth = model_rows(evaluated["ens"])
    assert combined == truth  # every number, bit for bit
    # one evaluation alone gives that model's own rows; other weights give other rankings
    assert ensemble_sets([a]) == model_rows(evaluated["a"])
    scores = [read_evaluation(evaluated[k]).sets["one"]["one"].scores for k in ("a", "b", "ens")]
    assert not np.array_equal(scores[0], scores[1])


def test_evaluations_of_other_queries_or_turns_do_not_combine(evaluated, sets_config, tmp_path):
    a = read_evaluation(evaluated["a"])
    # the same model told its sun came from the west: every map turned twice, the stored scores not
    evaluate(sets_config, MEMBERS[1], tmp_path / "west", 'base_overrides=["model_sun_azimuth_deg=270"]')
    west = read_evaluation(tmp_path / "west")
    assert {m.turn for m in west.sets["one"].values()} == {"2 quarter turns"}
    with pytest.raises(TurnsDiffer, match="evaluate this ensemble itself"):
        ensemble_sets([a, west])
    evaluate(sets_config, MEMBERS[1], tmp_path / "fewer", "num_queries=3")
    with pytest.raises(InputError, match="other queries or candidates"):
        ensemble_sets([a, read_evaluation(tmp_path / "fewer")])
    with pytest.raises(InputError, match="one positive weight"):
        ensemble_sets([a, a], weights=[1.0, -1.0])
    with pytest.raises(InputError, match="one positive weight"):
        ensemble_sets([a, a], weights=[-1.0, -1.0])  # positive once normalised, refused all the same
    evaluate(
        sets_config, MEMBERS[1], tmp_path / "unkept", "num_queries=2", 'base_overrides=["keep_scores=false"]'
    )
    assert not list((tmp_path / "unkept").rglob("scores_*.npz"))
    with pytest.raises(DataError, match="kept no scores"):
        read_evaluation(tmp_path / "unkept")
    with pytest.raises(DataError, match="no finished evaluation"):
        read_evaluation(tmp_path)
    with pytest.raises(DataError, match="one-zone evaluation"):
        read_evaluation(evaluated["a"] / "one" / "one")  # a set member's own folder


def test_select_ensemble_chooses_from_stored_scores_and_confirms(evaluated, sets_config, tmp_path):
    """The script on the evaluations made above (it resumes from them): its choice, evaluated
    for real at the end, gives the number the stored scores gave."""
    import json
    import shutil
    import subprocess
    import sys

    work = tmp_path / "work"
    for i, name in enumerate(("a", "b")):
        shutil.copytree(evaluated[name], work / str(i) / "eval")
    script = [sys.executable, str(REPO / "scripts" / "select_ensemble.py"), "--config", str(sets_config)]
    args = [*script, "--work", str(work), "--min-gain", "-100", "--tune-weights", *map(str, MEMBERS)]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    selection = json.loads((work / "selection.json").read_text())
    assert selection["chosen"] and set(selection["chosen"]) == {str(m) for m in MEMBERS}  # any gain counts
    tried = [json.loads(line) for line in proc.stdout.splitlines()[:-1]]
    assert all(t["how"] == "stored scores" for t in tried) and len(tried) >= 2 + 1 + 4
    chosen = [t for t in tried if (t["members"], t["weights"]) == (selection["chosen"], selection["weights"])]
    assert chosen and selection["evaluated"]["best_n_5m_pct"] == chosen[-1]["best_n_5m_pct"]
    model = Path(selection["model"])
    card = json.loads((model / "model_card.json").read_text())
    assert [m["weight"] for m in card["members"]] == selection["weights"]
    refused = subprocess.run(
        [*script[:-1], "configs/search/eval_heldout_tiny.yaml", "--work", str(work), "x"],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert refused.returncode != 0 and "held-out config" in refused.stderr
