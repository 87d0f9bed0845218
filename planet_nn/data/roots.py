"""Which dataset folders a ``data.root`` names, and which of them training may read.

A *suite* is a folder holding ``suite.json`` and one ordinary dataset folder per member
(each with its own ``manifest.json``)::

    SUITE/suite.json   {"format": "planet_nn.suite/1", "members": ["w000", ...],
                        "eval_only": bool, "config_hash": str,
                        "worlds": [{"name": "w000", ...drawn parameters...}, ...]}
    SUITE/w000/        a dataset folder as ``planet-nn generate`` writes it

A plain dataset's ``manifest.json`` may carry ``"eval_only": true`` as well (absent means
false). Evaluation-only data (the held-out worlds and suns) must never reach training:
:func:`training_roots` refuses it with a :class:`~planet_nn.errors.DataError`. Reading
suites (members, the eval-only flag) is :mod:`planet_nn.data.suite`'s job; this module
decides what training reads.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from planet_nn.data import suite as suite_files
from planet_nn.errors import DataError


def world_params(root: str | Path) -> list[dict[str, Any]]:
    """One dict of drawn parameters per dataset folder behind ``root`` (``{}`` if unknown)."""
    root = Path(root)
    if not suite_files.is_suite(root):
        return [{"name": root.name}]
    suite = suite_files.read_suite(root)
    by_name = {w.get("name"): w for w in suite.get("worlds", []) if isinstance(w, dict)}
    return [by_name.get(m, {"name": m}) for m in suite["members"]]


def training_roots(root: str | Sequence[str]) -> list[Path]:
    """The dataset folders training reads from ``data.root`` (a folder, a suite or a list).

    A DataError when any of them is evaluation-only: held-out worlds stay held out.
    """
    roots = [root] if isinstance(root, (str, Path)) else list(root)
    if not roots:
        raise DataError("data.root is an empty list; name at least one dataset folder or suite")
    folders: list[Path] = []
    for r in roots:
        members = suite_files.member_roots(r)
        if suite_files.is_eval_only(r):  # a suite is evaluation-only when it or any member says so
            raise DataError(
                f"{r} is evaluation-only (eval_only: true) and training must never see it; "
                "train on a training dataset or suite (e.g. data.root=/work/data/luna_worlds_tiny)"
            )
        folders += members
    return folders


def describe_roots(root: str | Sequence[str]) -> list[dict[str, Any]]:
    """What a ``data.root`` held, for a model card: per root its folder, worlds and ranges.

    For a suite, every numeric parameter its worlds were drawn with becomes ``[min, max]``
    (nested ones, such as ``orbital_sun.elevation_deg``, by dotted name). Members of a suite
    named one by one (``configs/model/v1_tiny.yaml``) make one entry for that suite, with
    the ranges of those members only.
    """
    roots = [root] if isinstance(root, (str, Path)) else list(root)
    out: list[dict[str, Any] | str] = []  # an entry, or the suite whose named members go there
    groups: dict[str, tuple[dict[str, Any], list[str]]] = {}  # suite -> (its suite.json, members named)
    for r in roots:
        if suite_files.is_suite(r):
            suite = suite_files.read_suite(r)
            out.append(_suite_entry(str(r), suite.get("worlds", []), len(suite["members"])))
            continue
        parent, member = str(Path(r).parent), Path(r).name
        if parent not in groups and suite_files.is_suite(parent):
            groups[parent] = (suite_files.read_suite(parent), [])  # read once per suite
        if parent not in groups or member not in groups[parent][0]["members"]:
            out.append({"root": str(r)})
            continue
        if not groups[parent][1]:  # the suite's entry goes where its first member was named
            out.append(parent)
        groups[parent][1].append(member)
    return [e if isinstance(e, dict) else _member_entry(e, *groups[e]) for e in out]


def _member_entry(root: str, suite: dict[str, Any], members: list[str]) -> dict[str, Any]:
    """The entry of the members of suite ``root`` that a data.root names one by one."""
    worlds = [w for name in members for w in suite.get("worlds", []) if w.get("name") == name]
    return _suite_entry(root, worlds, len(members), members)


def _suite_entry(
    root: str, worlds: list[dict[str, Any]], count: int, members: list[str] | None = None
) -> dict[str, Any]:
    """A model card's entry for worlds of one suite: how many, which, and each drawn range."""
    values: dict[str, list[float]] = {}
    for world in worlds:
        for key, v in _flatten(world):
            values.setdefault(key, []).append(v)
    entry: dict[str, Any] = {"root": root, "worlds": count}
    if members is not None:
        entry["members"] = members
    entry["ranges"] = {k: [min(v), max(v)] for k, v in sorted(values.items())}
    return entry


def _flatten(d: dict[str, Any], prefix: str = ""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _flatten(v, f"{prefix}{k}.")
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            yield f"{prefix}{k}", float(v)


def training_sun(root: str | Sequence[str]) -> dict[str, float] | None:
    """The orbital sun that lit a ``data.root``'s maps: the circular mean of the azimuths and
    the mean elevation over its datasets' ``world.yaml`` (degrees), plus the azimuth spread
    (largest distance from the mean). A model card records it so the search can turn a map
    lit from elsewhere toward it (``planet_nn.search.sun_align``). None when not on disk.
    """
    import yaml

    from planet_nn.base.sun import mean_sun

    roots = [root] if isinstance(root, (str, Path)) else list(root or [])
    suns = []
    try:
        for r in roots:
            for folder in suite_files.member_roots(r):
                sun = yaml.safe_load((Path(folder) / "world.yaml").read_text())["sun"]
                suns.append((float(sun["elevation_deg"]), float(sun["azimuth_deg"])))
    except (OSError, KeyError, TypeError, ValueError, yaml.YAMLError, DataError):
        return None
    return mean_sun(suns) if suns else None


def checkpoint_training_sun(ckpt: dict[str, Any]) -> dict[str, float] | None:
    """The orbital sun of a training checkpoint's data (:func:`training_sun` of its
    ``config.data.root``): what an exported card records and sun alignment turns maps toward.
    None when not on disk."""
    data = ckpt.get("config", {}).get("data")
    return training_sun(data.get("root")) if isinstance(data, dict) else None
