"""``planet-nn ensemble MODEL MODEL ... --out DIR``: several exported v0 models as one model folder.

The folder is what the rover runtime, the map index and the evaluation open as any exported
model (``planet_nn.search.ensemble.open_exported``): ``model_card.json`` (``"kind":
"ensemble"``, the members with their weights and fingerprints, the union of what they were
trained on, the circular mean of their training suns) and ``model_card.md``, beside a copy of
each member's export folder under ``members/m0``, ``members/m1``, ... so the folder travels
alone. The score is the weighted mean of the members' scores (docs/design.md "Ensembles").

Members must be v0 exports of one input size, window and objective (their scores are then on
one scale), with training suns within 45 deg of each other's mean azimuth, so that one sun
alignment serves them all. The folder is written beside ``--out`` and moved in when
complete: a failed run leaves nothing half made.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from planet_nn.base.sun import azimuth_gap_deg, mean_sun
from planet_nn.errors import InputError
from planet_nn.export.card_text import card_tail_lines
from planet_nn.fileio import atomic_open, write_json_atomic
from planet_nn.search.ensemble import EnsembleScorer, is_ensemble_card
from planet_nn.search.onnx_scorer import OnnxScorer, read_model_card

ALIGN_TOLERANCE_DEG = 45.0  # beyond it a sun alignment's quarter turns would differ between members


def mean_training_sun(suns: list[dict[str, float]]) -> dict[str, float]:
    """The members' training suns (card entries) as one: ``planet_nn.base.sun.mean_sun``, each
    member's own azimuth spread counted in the ensemble's."""
    pairs = [(float(s["elevation_deg"]), float(s["azimuth_deg"])) for s in suns]
    return mean_sun(pairs, [float(s.get("azimuth_spread_deg", 0.0)) for s in suns])


def check_members(cards: list[dict[str, Any]], names: list[str]) -> None:
    """InputError unless the members can be searched as one model (see the module doc)."""
    if len(cards) < 2:
        raise InputError("an ensemble needs at least two member models")
    first = cards[0]
    for card, name in zip(cards, names, strict=True):
        if is_ensemble_card(card):
            raise InputError(f"{name} is an ensemble already; give its members instead")
        if card.get("has_offset") or int(card["input"]["channels"]) != 1:
            raise InputError(f"{name} is a v1 model (4 views, offsets); an ensemble takes v0 models only")
        for key in ("input", "window_m", "objective"):
            if card.get(key) != first.get(key):
                raise InputError(
                    f"{name} has another {key} ({card.get(key)}) than {names[0]} ({first.get(key)}); "
                    "the members of an ensemble must share input size, window and objective"
                )
        if not isinstance(card.get("training_sun"), dict):
            raise InputError(f"{name}'s card records no training_sun; sun alignment could not serve it")
    mean = mean_training_sun([c["training_sun"] for c in cards])
    for card, name in zip(cards, names, strict=True):
        off = azimuth_gap_deg(card["training_sun"]["azimuth_deg"], mean["azimuth_deg"])
        if off > ALIGN_TOLERANCE_DEG:
            raise InputError(
                f"{name} was trained under a sun {off:.0f} deg from the members' mean azimuth; one sun "
                f"alignment serves members within {ALIGN_TOLERANCE_DEG:g} deg of it"
            )


def ensemble_card(cards: list[dict[str, Any]], sources: list[str], weights: list[float], name: str) -> dict:
    """The ensemble's ``model_card.json`` (before the members' fingerprints are added)."""
    first = cards[0]
    trained_on: list[str] = []
    for card in cards:
        roots = card.get("trained_on")
        for root in roots if isinstance(roots, list) else [roots]:
            if root not in trained_on:
                trained_on.append(root)
    return {
        "format": 1,
        "kind": "ensemble",
        "name": name,
        "architecture": (
            f"ensemble of {len(cards)} v0 models, score = weighted mean of the members' scores: "
            + "; ".join(f"[{i}] {c['architecture']}" for i, c in enumerate(cards))
        ),
        "input": first["input"],
        "window_m": first["window_m"],
        "objective": first.get("objective"),
        "has_offset": False,
        "query_dim": sum(int(c["query_dim"]) for c in cards),
        "projected_dim": sum(int(c["projected_dim"]) for c in cards),
        "training_sun": mean_training_sun([c["training_sun"] for c in cards]),
        "trained_on": trained_on,
        "training_data": [entry for c in cards for entry in (c.get("training_data") or [])],
        "members": [
            {
                "path": f"members/m{i}",
                "source": src,
                "name": c.get("name"),
                "weight": float(w),
                "checkpoint": c.get("checkpoint"),
                "training_sun": c["training_sun"],
                "heldout_summary": (c.get("heldout") or {}).get("summary", ""),
            }
            for i, (c, src, w) in enumerate(zip(cards, sources, weights, strict=True))
        ],
        "created_at": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "notes": "",
    }


def ensemble_markdown(card: dict[str, Any]) -> str:
    """The ensemble's model card for people (``planet-nn card`` redraws it too)."""
    inp, sun = card["input"], card["training_sun"]
    lines = [
        f"# Model card: {card['name']} (ensemble)",
        "",
        f"- Architecture: {card['architecture']}",
        f"- Input: {inp['channels']} x {inp['height']} x {inp['width']} px per side, float32 in [0, 1], NCHW",
        f"- Map window: {card['window_m']:g} m",
        f"- Query features: {card['query_dim']}; map-index vector: {card['projected_dim']} "
        "(the members' side by side)",
        f"- Training sun (mean of the members'; sun alignment turns maps to it): azimuth "
        f"{sun['azimuth_deg']:g} deg (spread +-{sun['azimuth_spread_deg']:g}), "
        f"elevation {sun['elevation_deg']:g} deg",
        f"- Trained on: {card['trained_on']}",
        "",
        "| member | weight | source | checkpoint |",
        "|---|---|---|---|",
        *[
            f"| {m['path']} | {m['weight']:.3g} | {m['source']} | {_checkpoint_path(m)} |"
            for m in card["members"]
        ],
        "",
        "Run it as any exported v0 model: `planet-nn localise --model DIR --map MAP.png --query "
        "QUERY.png` (onnxruntime only); it costs the sum of its members' time.",
        "",
    ]
    return "\n".join([*lines, *card_tail_lines(card)])


def _checkpoint_path(member: dict[str, Any]) -> str:
    return str((member.get("checkpoint") or {}).get("path", "-"))


def build_ensemble(
    members: list[str | Path], out: str | Path, weights: list[float] | None = None, name: str | None = None
) -> Path:
    """Write the ensemble of the exported ``members`` into ``out`` (which must not hold a model)."""
    sources = [str(m) for m in members]
    weights = [1.0] * len(members) if weights is None else [float(w) for w in weights]
    if len(weights) != len(members):
        raise InputError(f"--weights gives {len(weights)} weights for {len(members)} members")
    if not all(math.isfinite(w) and w > 0 for w in weights):
        raise InputError(f"--weights must be positive, got {weights}")
    for src in sources:
        if not Path(src).is_dir():
            raise InputError(f"member {src} is not a folder; give exported model folders (planet-nn export)")
    cards = [read_model_card(Path(src)) for src in sources]
    check_members(cards, sources)
    scorers = [OnnxScorer(src, threads=1) for src in sources]  # each graph against its card's sha256
    out = Path(out)
    if (out / "model_card.json").exists():
        raise InputError(f"{out} already holds a model (model_card.json); give a new folder")
    card = ensemble_card(cards, sources, weights, name or out.name)
    stage = out.parent / f".{out.name}.ensemble-tmp"
    shutil.rmtree(stage, ignore_errors=True)
    try:
        for entry, scorer, src in zip(card["members"], scorers, sources, strict=True):
            shutil.copytree(src, stage / entry["path"])
            entry["fingerprint"] = scorer.fingerprint()
        write_json_atomic(stage / "model_card.json", card)
        with atomic_open(stage / "model_card.md", "w") as f:
            f.write(ensemble_markdown(card))
        EnsembleScorer(stage, threads=1)  # the staged folder opens as a model before it lands
        out.mkdir(parents=True, exist_ok=True)
        for path in sorted(stage.iterdir()):
            path.replace(out / path.name)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("members", nargs="+", help="exported v0 model folders (planet-nn export)")
    parser.add_argument("--out", required=True, help="folder for the ensemble (must not hold a model)")
    parser.add_argument(
        "--weights", type=float, nargs="+", help="one positive weight per member (default: equal weights)"
    )
    parser.add_argument("--name", help="the ensemble's name in its card (default: the --out folder's name)")


def run(args: argparse.Namespace) -> int:
    out = build_ensemble(args.members, args.out, args.weights, args.name)
    card = json.loads((out / "model_card.json").read_text())
    print(json.dumps({"out": str(out), "members": [m["source"] for m in card["members"]]}))
    return 0
