"""``planet-nn candidates``: pre-render a dataset zone's twin-world candidates for v1.

    planet-nn candidates --data data/luna_tiny --zone test --model MODEL --out cands.npz

renders the rig's 4 views every ``--step-m`` over the region where the zone's rover
locations lie (or ``--region``), at the dataset's fixed heading (or ``--yaw-deg``), at the
model's input size (``--model``, or ``--input-hw``), into the candidate file the runtime
reads (``planet-nn localise --views ... --candidates cands.npz``) and the v1 evaluation
uses. An interrupted run continues where it stopped; a finished file is reused. With
``--model`` the model's map side of every candidate is stored too, as a map index beside
it (``cands_index_<fingerprint>.npz``). See :mod:`planet_nn.search.candidates`.
"""

from __future__ import annotations

import argparse
import json
import time

from planet_nn.errors import InputError

OUT_IS_FILE = True  # --out names the candidate file (the CLI checks its folder before any work)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data", required=True, help="dataset folder written by 'planet-nn generate'")
    parser.add_argument("--zone", default="test", help="zone of the dataset (default test)")
    parser.add_argument("--out", required=True, help="candidate file to write (.npz)")
    parser.add_argument(
        "--step-m", type=float, default=5.0, help="spacing d of the uniform candidates, metres (default 5)"
    )
    parser.add_argument(
        "--region",
        type=float,
        nargs=4,
        metavar=("X0", "Y0", "X1", "Y1"),
        help="region to cover, metres (default: where the zone's rover locations lie)",
    )
    parser.add_argument(
        "--yaw-deg",
        type=float,
        help="heading of the front view, degrees clockwise from north (default: the dataset's fixed heading)",
    )
    parser.add_argument(
        "--model", help="v1 checkpoint (.pt) or exported folder: its input size and map index"
    )
    parser.add_argument(
        "--input-hw", type=int, nargs=2, metavar=("H", "W"), help="view size in px (default: the model's)"
    )
    parser.add_argument(
        "--part-size", type=int, default=64, help="candidates per resumable part (default 64)"
    )
    parser.add_argument(
        "--batch-size", type=int, default=32, help="candidates per map-tower forward (default 32)"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def run(args: argparse.Namespace) -> int:
    from planet_nn.search.adapters import load_model_as, model_input_hw
    from planet_nn.search.candidates import candidate_index, candidate_spec, ensure_candidates

    if args.batch_size < 1:
        raise InputError(f"--batch-size must be >= 1, got {args.batch_size}")
    if args.part_size < 1:
        raise InputError(f"--part-size must be >= 1, got {args.part_size}")
    hint = "the map side of a v0 model is orbital windows, indexed with 'planet-nn index build'"
    scorer = load_model_as(args.model, "v1", "--model", hint) if args.model else None
    hw = tuple(args.input_hw) if args.input_hw else None
    if scorer is not None:
        model_hw = model_input_hw(scorer)
        if hw is not None and hw != model_hw:
            raise InputError(
                f"--input-hw {list(hw)} differs from the model's input {list(model_hw)}; drop one"
            )
        hw = model_hw
    if hw is None:
        raise InputError("give --model (a v1 checkpoint or export) or --input-hw H W for the view size")
    spec = candidate_spec(args.data, args.zone, args.step_m, hw, args.region, args.yaw_deg)
    t0 = time.perf_counter()
    cands, rendered = ensure_candidates(args.out, spec, args.part_size, progress=not args.quiet)
    summary = {
        "candidates": str(args.out),
        "count": len(cands),
        "grid": cands.meta["grid"],
        "rendered": rendered,
        "seconds": round(time.perf_counter() - t0, 2),
    }
    if scorer is not None:
        index, path, built = candidate_index(
            scorer, cands, args.out, args.batch_size, progress=not args.quiet
        )
        summary.update(index=str(path), index_built=built)
    print(json.dumps(summary))
    return 0
