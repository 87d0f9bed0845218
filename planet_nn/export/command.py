"""``planet-nn export``: the command line of the ONNX export (:mod:`planet_nn.export.onnx`).

What a mistake can be is checked before torch is imported (2 s on the development machine):
``--window-m``, ``--opset``, an ``--out`` that already holds a model, and a checkpoint path
that is no file; a checkpoint that cannot be read is the exporter's to say.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from planet_nn.errors import DataError, InputError
from planet_nn.search.onnx_scorer import FILES

OPSETS = (13, 20)  # opsets the exporter is run with here (torch's TorchScript exporter stops at 20)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--checkpoint", required=True, help="training checkpoint (best.pt / last.pt)")
    parser.add_argument("--out", required=True, help="folder for the ONNX graphs and the model card")
    parser.add_argument(
        "--opset", type=int, default=17, help=f"ONNX opset, {OPSETS[0]} to {OPSETS[1]} (default 17)"
    )
    parser.add_argument("--force", action="store_true", help="overwrite a model already exported in --out")
    parser.add_argument("--window-m", type=float, default=50.0, help="map window side in metres (model card)")
    parser.add_argument("--no-verify", action="store_true", help="skip the onnxruntime vs eager check")
    parser.add_argument(
        "--notes", default="", help="free text for the model card: data provenance, evaluation, caveats"
    )


def run(args: argparse.Namespace) -> int:
    if not args.window_m > 0:
        raise InputError(f"--window-m must be positive, got {args.window_m}")
    if not OPSETS[0] <= args.opset <= OPSETS[1]:
        raise InputError(f"--opset must be in {OPSETS[0]}..{OPSETS[1]}, got {args.opset}")
    out = Path(args.out)
    held = [name for name in (*FILES, "model_card.json") if (out / name).exists()]
    if held and not args.force:
        raise InputError(f"{out} already holds an exported model ({held[0]}); pass --force to overwrite it")
    if not Path(args.checkpoint).is_file():
        raise DataError(f"checkpoint {args.checkpoint} does not exist; check the path or train a model first")
    from planet_nn.export.onnx import export_checkpoint

    print(json.dumps(export_checkpoint(args), default=str))
    return 0
