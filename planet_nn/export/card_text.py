"""The text of ``model_card.md``, drawn from ``model_card.json`` (no torch: ``planet-nn card``
redraws it without the model): :func:`card_markdown` for one model, and
:func:`card_tail_lines`, the end every card has, one model's or an ensemble's."""

from __future__ import annotations

import json
from typing import Any

# card key -> Markdown title of the held-out evaluations `planet-nn card` writes
HELDOUT_SECTIONS = {
    "heldout": "Held-out worlds and suns (issue 10)",
    "heldout_family": "Held-out families: four maps per condition (issue 10)",
    "real": "Real terrain and texture: the Tranquillitatis pit (evaluation only)",
    "heading": "Rovers that do not face north (evaluation only)",
}


def card_tail_lines(card: dict[str, Any]) -> list[str]:
    """The end of every ``model_card.md``: its notes and the held-out sections the card has."""
    lines: list[str] = []
    if card.get("notes"):
        lines += ["## Notes", "", card["notes"], ""]
    for key, title in HELDOUT_SECTIONS.items():
        heldout = card.get(key) or {}
        if "table_md" in heldout:  # written by `planet-nn card MODEL --heldout EVAL [--section KEY]`
            summary = f" {heldout['summary']}" if heldout.get("summary") else ""
            lines += [f"## {title}", "", f"`{heldout['command']}`{summary}", "", heldout["table_md"], ""]
    return lines


def card_markdown(card: dict[str, Any]) -> str:
    """The model card for people."""
    inp = card["input"]
    v1 = bool(card["has_offset"])
    offset = " and offset (dx east, dy north), metres" if v1 else ""
    parity = json.dumps(card["parity"]) if card.get("parity") else "not checked"
    side = (
        f"- Each side: 4 views ({', '.join(card['views']['order'])}) of {inp['width']} x {inp['height']} "
        "px, given as (B, 4, H, W), one channel per view; query = the rover's camera views, map side = "
        f"{card['map_side']}; offsets trained within {card['match_radius_m']:g} m"
        if v1 and "views" in card
        else f"- Map window: {card['window_m']:g} m"
    )
    run = (
        "Run it with `planet-nn localise --model DIR --views FRONT RIGHT REAR LEFT --candidates "
        "CANDIDATES.npz [--yaw-deg DEG]` (onnxruntime only): the top N candidates, each with its "
        "predicted offset and the estimate candidate + offset."
        if v1
        else "Run it with `planet-nn localise --model DIR --map MAP.png --query QUERY.png` "
        "(onnxruntime only)."
    )
    lines = [
        f"# Model card: {card['name']}",
        "",
        f"- Architecture: {card['architecture']}",
        f"- Input: {inp['channels']} x {inp['height']} x {inp['width']} px per side, float32 in [0, 1], NCHW",
        side,
        f"- Query features: {card['query_dim']}; map-index vector: {card['projected_dim']}",
        f"- Outputs of head.onnx: score (higher = match){offset}",
        f"- Trained on: {card.get('trained_on', 'not recorded')}",
        f"- Training sun (orbital; sun alignment turns maps to it): {_sun_line(card.get('training_sun'))}",
        *_training_lines(card.get("training_data")),
        *_metric_lines(card.get("metrics"), v1),
        f"- ONNX vs eager max abs diff: {parity}",
        f"- Files: {', '.join(card['files'])} (opset {card['opset']}); config in model_config.yaml",
        "",
        run,
        "",
    ]
    if card.get("limits"):
        lines += ["## Limits", "", *[f"- {x}" for x in card["limits"]], ""]
    return "\n".join([*lines, *card_tail_lines(card)])


def _metric_lines(metrics: dict[str, Any] | None, v1: bool) -> list[str]:
    """The recorded metrics; for v1 the val ROC AUC and offset error on matches spelled out."""
    if not metrics:
        return ["- Metrics: not recorded"]
    lines = []
    val = metrics.get("val") or {}
    if v1 and "auc" in val:
        off = f", offset error on matching pairs {val['offset_err_m']:.2f} m" if "offset_err_m" in val else ""
        pairs = f" ({val['pairs']} pairs)" if "pairs" in val else ""
        lines.append(f"- Validation at the checkpoint{pairs}: match ROC AUC {val['auc']:.3f}{off}")
    return [*lines, f"- Metrics: {json.dumps(metrics)}"]


def _sun_line(sun: dict[str, float] | None) -> str:
    if not sun:
        return "not recorded"
    return (
        f"azimuth {sun['azimuth_deg']:g} deg (spread +-{sun.get('azimuth_spread_deg', 0):g}), "
        f"elevation {sun['elevation_deg']:g} deg"
    )


def _training_lines(data: list[dict[str, Any]] | None) -> list[str]:
    lines = []
    for entry in data or []:
        if "worlds" not in entry:
            continue
        members = entry.get("members")
        which = f" ({', '.join(members)})" if members else ""
        lines.append(f"  - {entry['root']}: {entry['worlds']} worlds{which} drawn from")
        for key, (lo, hi) in entry["ranges"].items():
            lines.append(f"    - {key}: {lo:g}" + (f" to {hi:g}" if hi != lo else ""))
    return lines
