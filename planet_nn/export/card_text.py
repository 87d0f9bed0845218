"""Text that every ``model_card.md`` ends with, one model's card or an ensemble's."""

from __future__ import annotations

from typing import Any


def card_tail_lines(card: dict[str, Any]) -> list[str]:
    """The end of every ``model_card.md``: its notes and the held-out section, when the card has them."""
    lines: list[str] = []
    if card.get("notes"):
        lines += ["## Notes", "", card["notes"], ""]
    heldout = card.get("heldout") or {}
    if "table_md" in heldout:  # written by `planet-nn card MODEL --heldout EVAL`
        summary = f" {heldout['summary']}" if heldout.get("summary") else ""
        lines += ["## Held-out worlds and suns (issue 10)", "", f"`{heldout['command']}`{summary}"]
        lines += ["", heldout["table_md"], ""]
    return lines
