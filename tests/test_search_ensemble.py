"""Ensembles of exported v0 models: `planet-nn ensemble`, EnsembleScorer, and the runtime on one.

Members are the shipped models (real ONNX graphs on real onnxruntime)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from planet_nn.base.mapgeo import MapGeo
from planet_nn.errors import DataError, InputError
from planet_nn.export.ensemble import build_ensemble
from planet_nn.search.adapters import load_model
from planet_nn.search.ensemble import EnsembleScorer, open_exported
from planet_nn.search.onnx_scorer import OnnxScorer

REPO = Path(__file__).resolve().parents[1]
MEMBERS = [REPO / "models" / "v0_tiny", REPO / "models" / "v0_tiny_worlds"]


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "planet_nn.cli", *map(str, args)], capture_output=True, text=True
    )


@pytest.fixture(scope="module")
def ensemble(tmp_path_factory) -> Path:
    """The two shipped one-sun models, weighted 1 : 3, written by the command."""
    out = tmp_path_factory.mktemp("ens") / "pair"
    proc = cli("ensemble", *MEMBERS, "--out", out, "--weights", 1, 3)
    assert proc.returncode == 0, proc.stderr
    return out


def images(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return cv2.GaussianBlur(rng.random((n * 64, 64), dtype=np.float32), (0, 0), 2).reshape(n, 1, 64, 64)


def test_scores_are_the_weighted_mean_of_the_members(ensemble):
    scorer = load_model(ensemble)
    assert isinstance(scorer, EnsembleScorer)
    members = [OnnxScorer(m) for m in MEMBERS]
    query, maps = images(1, 0), images(9, 1)
    f_q, p = scorer.encode_query(query), scorer.project_map(scorer.encode_map(maps))
    assert f_q.shape == (1, sum(m.query_dim for m in members))
    assert p.shape == (9, sum(m.projected_dim for m in members))
    each = [m.score_projected(m.encode_query(query), m.encode_map(maps)) for m in members]
    np.testing.assert_allclose(scorer.score_projected(f_q, p), 0.25 * each[0] + 0.75 * each[1], atol=1e-5)
    with pytest.raises(InputError, match="rebuild the index"):
        scorer.score_projected(f_q, p[:, :-1])


def test_the_card_records_members_and_the_mean_training_sun(ensemble):
    card = json.loads((ensemble / "model_card.json").read_text())
    assert card["kind"] == "ensemble" and [m["weight"] for m in card["members"]] == [1.0, 3.0]
    assert [m["source"] for m in card["members"]] == [str(m) for m in MEMBERS]
    suns = [json.loads((m / "model_card.json").read_text())["training_sun"] for m in MEMBERS]
    assert card["training_sun"]["azimuth_deg"] == pytest.approx(
        np.mean([s["azimuth_deg"] for s in suns]), abs=1e-3
    )
    md = (ensemble / "model_card.md").read_text()
    assert md.startswith("# Model card:") and "models/v0_tiny_worlds" in md and "(ensemble)" in md
    report = json.loads(cli("validate", "--model", ensemble).stdout)
    assert report["kind"] == "ensemble" and len(report["members"]) == 2


def test_the_folder_travels_alone(ensemble, tmp_path):
    moved = tmp_path / "elsewhere"
    shutil.copytree(ensemble, moved)
    a, b = open_exported(ensemble), open_exported(moved)
    assert a.fingerprint() == b.fingerprint() != OnnxScorer(MEMBERS[0]).fingerprint()


def test_a_replaced_or_corrupt_member_is_refused(ensemble, tmp_path):
    swapped = tmp_path / "swapped"
    shutil.copytree(ensemble, swapped)
    shutil.rmtree(swapped / "members" / "m1")
    shutil.copytree(REPO / "models" / "v0_tiny_worlds24", swapped / "members" / "m1")
    with pytest.raises(DataError, match="fingerprint"):
        EnsembleScorer(swapped)
    corrupt = tmp_path / "corrupt"
    shutil.copytree(ensemble, corrupt)
    with open(corrupt / "members" / "m0" / "head.onnx", "r+b") as f:
        f.seek(100)
        f.write(b"\x00\x01\x02")
    with pytest.raises(DataError, match="sha256"):
        EnsembleScorer(corrupt)


def edited_copy(src: Path, dst: Path, **card_fields) -> Path:
    shutil.copytree(src, dst)
    card = json.loads((dst / "model_card.json").read_text())
    (dst / "model_card.json").write_text(json.dumps({**card, **card_fields}))
    return dst


@pytest.mark.parametrize(
    ("refusal", "message"),
    [
        ("one member", "at least two"),
        ("v1 member", "v1 model"),
        ("other sun", "one sun alignment"),
        ("other window", "another window_m"),
        ("weights", "2 members"),
        ("negative weight", "positive"),
        ("taken", "already holds a model"),
        ("nested", "ensemble already"),
    ],
)
def test_members_that_cannot_be_searched_as_one_are_refused(ensemble, tmp_path, refusal, message):
    members, weights, out = list(MEMBERS), None, tmp_path / "out"
    if refusal == "one member":
        members = members[:1]
    elif refusal == "v1 member":
        members[1] = REPO / "models" / "v1_tiny"
    elif refusal == "other sun":
        sun = {"azimuth_deg": 270.0, "elevation_deg": 30.0}
        members[1] = edited_copy(members[1], tmp_path / "west", training_sun=sun)
    elif refusal == "other window":
        members[1] = edited_copy(members[1], tmp_path / "wide", window_m=80.0)
    elif refusal == "weights":
        weights = [1.0]
    elif refusal == "negative weight":
        weights = [1.0, -1.0]
    elif refusal == "taken":
        out = ensemble
    elif refusal == "nested":
        members[1] = ensemble
    with pytest.raises(InputError, match=message):
        build_ensemble(members, out, weights)
    assert not (tmp_path / "out").exists()  # nothing half made


def test_localise_ranks_every_window_by_the_members_mean(ensemble, tmp_path):
    """`planet-nn localise` on the ensemble, in a process without torch, against each member."""
    rng = np.random.default_rng(3)
    image = cv2.GaussianBlur(rng.random((240, 240)).astype(np.float32), (0, 0), 3)
    image = cv2.normalize(image, None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)
    cv2.imwrite(str(tmp_path / "map.png"), image)
    geo = MapGeo(x_min_m=0.0, y_max_m=120.0, res_m=0.5, width_px=240, height_px=240)
    geo.save(tmp_path / "map.json")
    cv2.imwrite(str(tmp_path / "query.png"), cv2.resize(geo.crop(image, 60.0, 60.0, 50.0), (200, 200)))
    code = (
        "import sys; from planet_nn.cli import main; rc = main(sys.argv[1:]); "
        "print('TORCH_IMPORTED', 'torch' in sys.modules); sys.exit(rc)"
    )
    scores = []
    for i, model in enumerate([ensemble, *MEMBERS]):
        args = [
            "localise",
            "--model",
            model,
            "--map",
            tmp_path / "map.png",
            "--query",
            tmp_path / "query.png",
        ]
        args += ["--step-m", 10, "--top", 64, "--out", tmp_path / f"out{i}"]
        proc = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        assert "TORCH_IMPORTED False" in proc.stdout
        top = json.loads((tmp_path / f"out{i}" / "localise.json").read_text())["top"]
        scores.append({(t["x_m"], t["y_m"]): t["score"] for t in top})
    assert len(scores[0]) == 64 and scores[0].keys() == scores[1].keys() == scores[2].keys()
    for place, score in scores[0].items():
        assert score == pytest.approx(0.25 * scores[1][place] + 0.75 * scores[2][place], abs=1e-4)


def test_card_writes_the_heldout_section_into_an_ensembles_card(ensemble, tmp_path):
    from test_export_card_heldout import TABLE, evaluation_folder

    from planet_nn.export.card_heldout import attach_heldout

    model = tmp_path / "model"
    shutil.copytree(ensemble, model)
    attach_heldout(model, evaluation_folder(tmp_path), "python evaluate.py ...", "Chosen on val zones.")
    md = (model / "model_card.md").read_text()
    assert md.startswith("# Model card: pair (ensemble)") and TABLE in md and "Chosen on val zones." in md
    assert json.loads((model / "model_card.json").read_text())["heldout"]["sun_align"] is True
    EnsembleScorer(model)  # the members are untouched
