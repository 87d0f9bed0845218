"""Check an exported model folder: ``planet-nn validate --model DIR [--checkpoint CKPT]``.

For the folder written by ``planet-nn export`` (see :mod:`planet_nn.export.onnx`):

1. ``model_card.json`` is readable and each graph matches the sha256 it records;
2. ``onnx.checker`` accepts each of ``query_tower.onnx``, ``map_tower.onnx``, ``head.onnx``;
3. onnxruntime runs each graph on the shapes the card declares (``input`` channels, height,
   width; ``query_dim``; ``projected_dim``) and every output has the declared shape and is finite;
4. with ``--checkpoint`` (the one check that imports torch),
   :func:`planet_nn.export.onnx.validate_onnx` compares onnxruntime with eager torch, and every
   max abs difference must be at most ``--atol``.

A folder that fails is a :class:`DataError`: the CLI prints one line and exits 2.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.errors import DataError, InputError
from planet_nn.search.ensemble import is_ensemble_card
from planet_nn.search.onnx_scorer import FILES, check_graph_sha, graph_path, read_model_card, session_options

# ONNX vs eager bound of the export tests (tests/test_export_onnx.py): float32 rounding only
PARITY_ATOL = 1e-4


def check_graphs(folder: Path, card: dict[str, Any]) -> dict[str, str]:
    """``onnx.checker``, then sha256 against the card; {file: sha256}."""
    import onnx

    hashes = {}
    for name in FILES:
        path = graph_path(folder, Path(name).stem)
        try:
            onnx.checker.check_model(onnx.load(str(path)), full_check=True)
        except Exception as exc:  # noqa: BLE001 - protobuf and onnx raise their own types
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise DataError(f"{path} is not a valid ONNX graph: {first}") from None
        hashes[name] = check_graph_sha(path, card)
    return hashes


def run_declared_shapes(folder: Path, card: dict[str, Any], n_map: int = 3, seed: int = 0) -> dict[str, list]:
    """Run the three graphs on random inputs of the card's shapes; {output: shape}.

    Raises a DataError when a graph does not run, an output has another shape or is not finite.
    """
    import onnxruntime as ort

    c, h, w = (int(card["input"][k]) for k in ("channels", "height", "width"))
    dq, dp = int(card["query_dim"]), int(card["projected_dim"])
    rng = np.random.default_rng(seed)
    opts = session_options()
    jobs = [
        ("query_tower.onnx", {"query": rng.random((2, c, h, w), dtype=np.float32)}, [(2, dq)]),
        ("map_tower.onnx", {"map": rng.random((n_map, c, h, w), dtype=np.float32)}, [(n_map, dp)]),
        (
            "head.onnx",
            {
                "f_query": rng.standard_normal((1, dq), dtype=np.float32),
                "p_map": rng.standard_normal((n_map, dp), dtype=np.float32),
            },
            [(n_map,), (n_map, 2)] if card.get("has_offset") else [(n_map,)],
        ),
    ]
    shapes: dict[str, list] = {}
    for name, feeds, want in jobs:
        path = folder / name
        try:
            sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
            outputs = sess.run(None, feeds)
        except Exception as exc:  # noqa: BLE001 - onnxruntime raises its own types
            first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
            raise DataError(f"onnxruntime cannot run {path} on the card's shapes: {first}") from None
        got = [tuple(o.shape) for o in outputs]
        if got != want:
            raise DataError(f"{path} returns shapes {got}, the model card declares {want}")
        for out_name, value in zip((o.name for o in sess.get_outputs()), outputs, strict=True):
            if not np.isfinite(value).all():
                raise DataError(f"{path} output '{out_name}' is not finite on random inputs")
            shapes[out_name] = list(value.shape)
    return shapes


def validate_folder(
    model_dir: str | os.PathLike, checkpoint: str | os.PathLike | None = None, atol: float = PARITY_ATOL
) -> dict[str, Any]:
    """Every check of the module docstring; the report as a dict (DataError on the first failure)."""
    folder = Path(model_dir)
    card = read_model_card(folder)
    if is_ensemble_card(card):
        return validate_ensemble(folder, card, checkpoint)
    report: dict[str, Any] = {"model": str(folder), "name": card.get("name")}
    report["sha256"] = check_graphs(folder, card)
    report["output_shapes"] = run_declared_shapes(folder, card)
    if checkpoint is not None:
        # torch only for the parity check: without --checkpoint the check runs where torch is not
        from planet_nn.export.onnx import validate_onnx
        from planet_nn.models.checkpoint import load_checkpoint_model

        model, _ = load_checkpoint_model(checkpoint)
        if (model.query_dim, model.projected_dim) != (int(card["query_dim"]), int(card["projected_dim"])):
            raise DataError(f"{checkpoint} is another model than {folder} (query / map-index dims differ)")
        diffs = validate_onnx(model, folder)
        report["max_abs_diff"], report["atol"] = diffs, atol
        worst = max(diffs, key=diffs.get)
        if not diffs[worst] <= atol:
            raise DataError(
                f"{folder} differs from eager {checkpoint}: {worst} max abs diff "
                f"{diffs[worst]:.3g} > {atol:g}"
            )
    return report


def validate_ensemble(
    folder: Path, card: dict[str, Any], checkpoint: str | os.PathLike | None
) -> dict[str, Any]:
    """Every member folder checked as an exported model, then the ensemble opened (the members'
    fingerprints against its card) and scored on random inputs (finite, one score a candidate)."""
    from planet_nn.search.ensemble import EnsembleScorer

    if checkpoint is not None:
        raise InputError(
            f"{folder} is an ensemble; check a member against its checkpoint: --model {folder}/members/m0"
        )
    members = [validate_folder(folder / str(m["path"])) for m in card["members"]]
    scorer = EnsembleScorer(folder, threads=1)
    c, (h, w) = scorer.in_channels, scorer.input_hw
    rng = np.random.default_rng(0)
    f_q = scorer.encode_query(rng.random((1, c, h, w), dtype=np.float32))
    scores = scorer.score_projected(f_q, scorer.encode_map(rng.random((3, c, h, w), dtype=np.float32)))
    if scores.shape != (3,) or not np.isfinite(scores).all():
        raise DataError(f"{folder}: the ensemble's scores on random inputs are {scores} (want 3 finite)")
    return {"model": str(folder), "name": card.get("name"), "kind": "ensemble", "members": members}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", required=True, help="exported model folder (planet-nn export --out)")
    parser.add_argument("--checkpoint", help="training checkpoint it came from: adds ONNX vs eager parity")
    help_atol = f"largest ONNX vs eager max abs difference allowed (default {PARITY_ATOL:g})"
    parser.add_argument("--atol", type=float, default=PARITY_ATOL, help=help_atol)


def run(args: argparse.Namespace) -> int:
    if not args.atol > 0:
        raise InputError(f"--atol must be positive, got {args.atol}")
    print(json.dumps(validate_folder(args.model, args.checkpoint, args.atol)))
    return 0
