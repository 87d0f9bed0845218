"""``planet-nn card MODEL --heldout EVAL``: a held-out evaluation written into an exported card."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
TABLE = "| set | method | R@1 5 m |\n|---|---|---|\n| unseen world | model | 0.42 |"


def evaluation_folder(tmp_path: Path, overrides: tuple[str, ...] = ("sun_align=true",)) -> Path:
    """A sets evaluation as evaluate.py writes it: results.json and table.md."""
    folder = tmp_path / "eval"
    folder.mkdir(parents=True)
    results = {
        "config": {"base_overrides": list(overrides), "sets": []},
        "sets": {"unseen world": {"dataset": "d", "methods": {"model": {"recall@1_5m": 0.42}}}},
        "targets": {"unseen world": {"all_ok": False, "recall_ratio": 0.7}},
    }
    (folder / "results.json").write_text(json.dumps(results))
    (folder / "table.md").write_text(TABLE + "\n")
    return folder


def card_command(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "planet_nn.cli", "card", *args], capture_output=True, text=True
    )


def test_card_takes_the_heldout_table_and_leaves_the_graphs_as_they_were(tmp_path):
    from planet_nn.search.onnx_scorer import OnnxScorer

    model = tmp_path / "model"
    shutil.copytree(REPO / "models" / "v0_tiny", model)
    graphs = {p.name: p.read_bytes() for p in model.glob("*.onnx")}
    command = "python evaluate.py --config configs/search/eval_heldout_tiny.yaml --onnx MODEL"
    proc = card_command(str(model), "--heldout", str(evaluation_folder(tmp_path)), "--command", command,
                        "--summary", "Seen by no training config.")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    card = json.loads((model / "model_card.json").read_text())
    held = card["heldout"]
    assert held["sets"]["unseen world"]["model"]["recall@1_5m"] == 0.42
    assert held["targets"]["unseen world"]["recall_ratio"] == 0.7
    assert held["sun_align"] is True and held["command"] == command
    assert held["mirror"] is False and (held["refine_top"], held["refine_divisions"]) == (0, 3)
    md = (model / "model_card.md").read_text()
    assert (
        md.count("## Held-out worlds and suns") == 1 and TABLE in md and "Seen by no training config." in md
    )
    assert md.startswith("# Model card:") and "## Notes" in md  # the rest of the card redrawn too
    assert {p.name: p.read_bytes() for p in model.glob("*.onnx")} == graphs
    OnnxScorer(model)  # the graphs still match the card's sha256
    again = card_command(
        str(model), "--heldout", str(evaluation_folder(tmp_path / "x")), "--command", command
    )
    assert again.returncode == 0
    assert (model / "model_card.md").read_text().count("## Held-out worlds and suns") == 1  # replaced


def test_card_without_an_evaluation_is_one_line_exit_2(tmp_path):
    model = tmp_path / "model"
    shutil.copytree(REPO / "models" / "v0_tiny", model)
    before = (model / "model_card.json").read_bytes()
    proc = card_command(str(model), "--heldout", str(tmp_path / "nothing"), "--command", "c")
    assert proc.returncode == 2 and "no readable results.json" in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert (model / "model_card.json").read_bytes() == before  # nothing written


@pytest.mark.parametrize(
    ("section", "config", "title"),
    [
        ("heldout_family", "eval_heldout_family_tiny", "## Held-out families"),
        ("real", "eval_real_pit", "## Real terrain and texture"),
        ("heading", "eval_heading_tiny", "## Rovers that do not face north"),
    ],
)
def test_another_table_goes_beside_the_heldout_one(tmp_path, section, config, title):
    model = tmp_path / "model"
    shutil.copytree(REPO / "models" / "v0_tiny_distil48_mirror", model)
    before = json.loads((model / "model_card.json").read_text())
    command = f"python evaluate.py --config configs/search/{config}.yaml --onnx MODEL"
    proc = card_command(str(model), "--heldout", str(evaluation_folder(tmp_path)), "--command", command,
                        "--section", section)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    card = json.loads((model / "model_card.json").read_text())
    assert card["heldout"] == before["heldout"]  # the primary table, and its mirror, stay
    assert card[section]["command"] == command and card[section]["mirror"] is False
    others = {k: v for k, v in before.items() if k != section}
    assert {k: v for k, v in card.items() if k != section} == others  # every other key as it was
    md = (model / "model_card.md").read_text()
    assert md.count("## Held-out worlds and suns") == 1 and md.count(title) == 1
    assert md.index("## Held-out worlds and suns") < md.index(title) and TABLE in md
    bad = card_command(str(model), "--heldout", str(tmp_path / "eval"), "--command", "c", "--section", "x")
    assert bad.returncode == 2 and "--section" in bad.stderr


def test_a_refined_evaluation_sets_the_runtime_s_refinement(tmp_path):
    from planet_nn.search.refine import measured_refinement

    model = tmp_path / "model"
    shutil.copytree(REPO / "models" / "v0_tiny", model)
    refined = ("sun_align=true", "mirror=true", "refine_top=5", "refine_divisions=5")
    evaluation = evaluation_folder(tmp_path, refined)
    proc = card_command(str(model), "--heldout", str(evaluation), "--command", "c")
    assert proc.returncode == 0, proc.stderr
    card = json.loads((model / "model_card.json").read_text())
    assert card["heldout"]["mirror"] is True and measured_refinement(card) == (5, 5)
    assert measured_refinement({}) == (0, 3)  # a card without held-out results: no refinement


def test_a_heading_aligned_evaluation_is_what_localise_auto_follows(tmp_path):
    from planet_nn.export.card_heldout import heldout_section
    from planet_nn.search.sun_rotation import measured_with_heading_alignment

    aligned = heldout_section(
        evaluation_folder(tmp_path / "a", ("sun_align=true", "heading_align=true")), "c", ""
    )
    plain = heldout_section(evaluation_folder(tmp_path / "p"), "c", "")
    assert aligned["heading_align"] is True and "heading_align" not in plain  # older entries as they were
    assert measured_with_heading_alignment({"heldout": plain, "heading": aligned})
    assert not measured_with_heading_alignment({"heldout": plain, "name": "m"})
    shipped = json.loads((REPO / "models" / "v0_tiny_distil48_mirror" / "model_card.json").read_text())
    assert measured_with_heading_alignment(shipped)
    for name in ("v0_tiny", "v0_tiny_worlds"):  # measured facing north only: auto leaves them alone
        assert not measured_with_heading_alignment(
            json.loads((REPO / "models" / name / "model_card.json").read_text())
        )


def test_rotation_looks_measured_are_what_localise_follows(tmp_path):
    from planet_nn.export.card_heldout import heldout_section
    from planet_nn.search.looks import measured_rotation_looks

    folder = evaluation_folder(tmp_path / "r", ("sun_align=true", "mirror=true", "rotation_looks_deg=[12]"))
    results = json.loads((folder / "results.json").read_text())
    results["rotation_looks"] = {"angles_deg": [12.0], "turns_deg": [0.0, 12.0, -12.0], "looks": 3}
    (folder / "results.json").write_text(json.dumps(results))
    looked = heldout_section(folder, "c", "")
    plain = heldout_section(evaluation_folder(tmp_path / "p"), "c", "")
    # older entries stay as they were
    assert looked["rotation_looks_deg"] == [12.0] and "rotation_looks_deg" not in plain
    assert measured_rotation_looks({"heldout": looked}) == (12.0,)
    assert measured_rotation_looks({"heldout": plain}) == ()
