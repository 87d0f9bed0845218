"""``planet-nn train`` / ``python train.py``: the command line of the training loop
(:mod:`planet_nn.train.loop`).

What a mistake can be is checked before torch is imported (2 s on the development machine):
the config and its overrides, ``--stop-at-step``, the run folder and the training data (a
missing folder, or an evaluation-only one, is one line at once); ``--resume`` onto another
config is checked by the loop, which reads the checkpoint.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from planet_nn.config import load_config
from planet_nn.data.roots import training_roots
from planet_nn.errors import ConfigError
from planet_nn.fileio import check_out_dir
from planet_nn.train.config import RunConfig


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", required=True, help="run config YAML, e.g. configs/model/v0_tiny.yaml")
    parser.add_argument("--out", default=None, help="run folder (default: runs/<config name>)")
    parser.add_argument("--resume", action="store_true", help="continue the run in --out from last.pt")
    parser.add_argument(
        "--stop-at-step", type=int, default=None, help="stop this process after step N (resumable later)"
    )
    parser.add_argument(
        "overrides", nargs="*", metavar="key=value", help="config overrides, e.g. train.steps=50"
    )


def run(args: argparse.Namespace) -> int:
    cfg = load_config(RunConfig, args.config, args.overrides)
    if args.stop_at_step is not None and args.stop_at_step < 1:
        raise ConfigError(f"--stop-at-step must be at least 1, got {args.stop_at_step}")
    out = check_out_dir(Path(args.out) if args.out else Path("runs") / Path(args.config).stem)
    if not cfg.data.synthetic:
        training_roots(cfg.data.root)  # held-out or missing data refused before the slow imports
    from planet_nn.train.loop import train

    path = train(cfg, out, resume=args.resume, stop_at_step=args.stop_at_step)
    if int(os.environ.get("RANK", "0")) == 0:
        print(path)
    return 0
