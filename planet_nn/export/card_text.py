"""Text that every ``model_card.md`` ends with, one model's card or an ensemble's."""

from __future__ import annotations

from typing import Any

# card key -> Markdown title of the held-out evaluations `planet-nn card` writes
HELDOUT_SECTIONS = {
    "heldout": "Held-out worlds and suns (issue 10)",
    "heldout_family": "Held-out families: four maps per condition (issue 10)",
    "real": "Real terrain and texture: the Tranquillitatis pit (evaluation only)",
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
