"""Reuse of a sets evaluation's member results: a crashed or stopped run loses one member.

A table over sets (``planet_nn.evaluation_sets``) evaluates each member dataset into its own
folder. Beside the member's ``results.json`` goes ``evaluated.json``, the stamp of what made
it: the member's resolved evaluation config, the model (source and fingerprint), the sha256
of the member's ``manifest.json`` (its shards and zone files) and of planet_nn's own Python
sources. A later run whose stamp is equal reads the stored ``results.json`` instead of
evaluating again; anything different (a config value, the model, the data, the code)
evaluates afresh. The stamp is written after ``results.json``, both atomically, so a member
that crashed half-way has no matching stamp.
"""

from __future__ import annotations

import hashlib
import json
from functools import cache
from pathlib import Path
from typing import Any

from planet_nn.fileio import sha256_file, write_json_atomic

STAMP_FILE = "evaluated.json"


@cache
def source_fingerprint() -> str:
    """sha256 over planet_nn's Python sources (relative path and bytes of each, sorted): the
    code that computed a result. Cached: the sources do not change under a running process."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()


def member_stamp(config: dict[str, Any], model: dict[str, str] | None, member: str | Path) -> dict[str, Any]:
    """What a member's ``results.json`` depends on, as plain JSON values.

    ``config``: the member's resolved EvalConfig as a dict; ``model``: ``results.json``'s
    ``model`` record (None for baselines only); ``member``: its dataset folder.
    """
    manifest = Path(member) / "manifest.json"
    stamp = {
        "config": config,
        "model": model,
        "manifest_sha256": sha256_file(manifest) if manifest.is_file() else None,
        "code_sha256": source_fingerprint(),
    }
    return json.loads(json.dumps(stamp))  # tuples as lists: compared with what is read back


def stored_result(out: str | Path, stamp: dict[str, Any]) -> dict[str, Any] | None:
    """The member's stored ``results.json`` when ``out``'s stamp equals ``stamp``, else None."""
    out = Path(out)
    try:
        if json.loads((out / STAMP_FILE).read_text()) != stamp:
            return None
        return json.loads((out / "results.json").read_text())
    except (OSError, ValueError):  # absent or unreadable: evaluate again
        return None


def write_stamp(out: str | Path, stamp: dict[str, Any]) -> None:
    """Mark ``out/results.json`` as made by ``stamp`` (after the results are written)."""
    write_json_atomic(Path(out) / STAMP_FILE, stamp)
