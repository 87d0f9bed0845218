"""``planet-nn card MODEL --heldout EVAL``: put a held-out evaluation into an exported model's card.

The held-out table is measured on the exported graphs (``evaluate.py --config
configs/search/eval_heldout_tiny.yaml --onnx MODEL``), so it can only be written after the
export. This command reads that sets evaluation (``EVAL/results.json`` and ``table.md``) and
writes it into ``MODEL/model_card.json`` under ``heldout`` ({command, sun_align, sets: {set:
{method: metrics}}, targets, summary, table_md}) and into ``model_card.md`` as its section
"Held-out worlds and suns", redrawn from the card (:func:`planet_nn.export.card_text.card_markdown`).
``--section heldout_family`` writes the held-out families' evaluation
(``configs/search/eval_heldout_family_tiny.yaml``) beside it instead, ``--section real`` the
real-terrain one (``configs/search/eval_real_pit.yaml``), ``--section heading`` rovers that do not
face north (``configs/search/eval_heading_tiny.yaml``). ``heldout`` stays the
primary: its ``mirror``, ``refine_top`` / ``refine_divisions`` (from the evaluation's
``base_overrides``) and ``rotation_looks_deg`` (from its ``rotation_looks`` record) are how
the runtime searches the model by default. The graphs and their
sha256 are not touched.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from planet_nn.errors import DataError
from planet_nn.export.card_text import HELDOUT_SECTIONS, card_markdown
from planet_nn.fileio import atomic_open, write_json_atomic


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("model", help="exported model folder (planet-nn export)")
    parser.add_argument("--heldout", required=True, help="its sets evaluation folder (evaluate --onnx)")
    parser.add_argument("--command", required=True, help="the evaluation's command, as the card shows it")
    parser.add_argument("--summary", default="", help="a paragraph above the table: ranges, what it shows")
    parser.add_argument(
        "--section",
        default="heldout",
        choices=sorted(HELDOUT_SECTIONS),
        help="the card key to write (default heldout; heldout_family: the held-out families' table; "
        "real: the real-terrain table; heading: rovers that do not face north)",
    )


def heldout_section(evaluation: str | Path, command: str, summary: str) -> dict[str, Any]:
    """The card's ``heldout`` entry from a sets evaluation folder."""
    folder = Path(evaluation)
    try:
        results = json.loads((folder / "results.json").read_text())
        table = (folder / "table.md").read_text().strip()
    except (OSError, ValueError) as exc:
        raise DataError(f"{folder}: no readable results.json and table.md of an evaluation ({exc})") from None
    if not isinstance(results.get("sets"), dict):
        raise DataError(f"{folder} is not a sets evaluation (no 'sets'); evaluate with a sets config")
    overrides = results.get("config", {}).get("base_overrides") or []
    settings = dict(o.split("=", 1) for o in overrides if "=" in o)
    # heading alignment only where it was on: older entries stay key for key as they were
    heading = {"heading_align": True} if settings.get("heading_align") == "true" else {}
    looks = results.get("rotation_looks")  # the evaluation's record (search/looks.py)
    rotation = {"rotation_looks_deg": looks["angles_deg"]} if looks else {}
    return {
        "command": command,
        **heading,
        "sun_align": settings.get("sun_align") == "true",
        "mirror": settings.get("mirror") == "true",
        "refine_top": int(settings.get("refine_top", 0)),
        "refine_divisions": int(settings.get("refine_divisions", 3)),
        **rotation,
        "sets": {name: s["methods"] for name, s in results["sets"].items()},
        "targets": results.get("targets", {}),
        "summary": summary,
        "table_md": table,
    }


def attach_heldout(
    model_dir: str | Path, evaluation: str | Path, command: str, summary: str = "", section: str = "heldout"
) -> Path:
    """Write the held-out evaluation into the model's card (JSON and Markdown) under ``section``
    (a key of ``HELDOUT_SECTIONS``); returns the folder."""
    from planet_nn.export.ensemble import ensemble_markdown
    from planet_nn.search.ensemble import is_ensemble_card

    model_dir = Path(model_dir)
    card_path = model_dir / "model_card.json"
    try:
        card = json.loads(card_path.read_text())
    except (OSError, ValueError) as exc:
        raise DataError(f"{card_path}: not a readable model card; export the model first ({exc})") from None
    card[section] = heldout_section(evaluation, command, summary)
    write_json_atomic(card_path, card)
    with atomic_open(model_dir / "model_card.md", "w") as f:
        f.write(ensemble_markdown(card) if is_ensemble_card(card) else card_markdown(card))
    return model_dir


def run(args: argparse.Namespace) -> int:
    out = attach_heldout(args.model, args.heldout, args.command, args.summary, args.section)
    print(f"wrote the held-out evaluation into {out / 'model_card.json'} ({args.section}) and model_card.md")
    return 0
