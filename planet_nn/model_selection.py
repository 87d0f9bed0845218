"""What the selection scripts share: run ``planet-nn`` in a subprocess, evaluate a model on a
validation config once (a finished evaluation is reused, so a stopped selection resumes), and
refuse any config that reads held-out data.

``scripts/select_ensemble.py`` chooses ensemble members with these, and
``scripts/select_checkpoint.py`` a run's checkpoint. Choosing on a held-out set would make
its results a measure of the choice, not of the model (issue 10), so both refuse one.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from planet_nn.errors import InputError


def model_only(mirror: bool = False, search: tuple[str, ...] = ()) -> str:
    """The ``base_overrides`` of a selection evaluation: the model alone, sun-aligned, with the
    test-time mirror when ``mirror`` and the eval-config overrides ``search`` (``key=value``,
    e.g. ``sun_align_rotation=exact``); no figures (a selection reads results.json only)."""
    mirrored = ['"mirror=true"'] if mirror else []
    extra = [f'"{item}"' for item in search]
    parts = ['"sun_align=true"', *mirrored, *extra, '"methods=[model]"', '"figures=false"']
    return f"base_overrides=[{','.join(parts)}]"


def run_cli(args: list[str]) -> None:
    """``planet-nn ARGS`` in a subprocess; an InputError carries its stderr when it fails."""
    proc = subprocess.run([sys.executable, "-m", "planet_nn.cli", *args], capture_output=True, text=True)
    if proc.returncode != 0:
        raise InputError(f"failed: planet-nn {' '.join(args)}\n{proc.stderr.strip()}")


def evaluated(model: str | Path, config: str | Path, out: Path, overrides: str | None = None) -> Path:
    """``out``, holding ``model``'s finished evaluation on ``config`` (run if needed), with
    ``overrides`` as base_overrides (default :func:`model_only`)."""
    if not (out / "results.json").is_file():
        args = ["evaluate", "--config", str(config), "--onnx", str(model), "--out", str(out), "--quiet"]
        run_cli([*args, overrides or model_only()])
    return out


def refuse_held_out(config: str | Path) -> None:
    """An InputError unless every set of the sets config ``config`` reads data a trainer may
    see: a held-out config by its name, or any evaluation-only dataset (``eval_only``)."""
    from planet_nn.config import load_config
    from planet_nn.data.suite import is_eval_only
    from planet_nn.evaluation_sets import EvalSetsConfig

    if "heldout" in Path(config).name:
        raise InputError(f"{config} is a held-out config; select on a validation config")
    for s in load_config(EvalSetsConfig, config).sets:
        if is_eval_only(s.dataset):
            raise InputError(
                f"{config}: set '{s.name}' reads evaluation-only data ({s.dataset}); select on val data"
            )
