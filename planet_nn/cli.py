"""``planet-nn``: world | generate | merge-shards | train | curves | index | candidates |
evaluate | compare | trend | sunsweep | export | ensemble | card | validate | localise | demo |
coregister | realism.

Each subcommand lives in its room as a module with ``add_arguments(parser)`` and
``run(args) -> int``; this file only dispatches, so importing it stays cheap. A
:class:`PlanetNNError` is printed as one line and exits 2, without a traceback, and so is
an OSError of a full disk or a read-only folder; ``--out`` is checked before any work.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from planet_nn.errors import PlanetNNError
from planet_nn.fileio import USER_OS_ERRORS, check_out_dir, check_out_file, os_error_message

# subcommand -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "world": ("planet_nn.world.build", "make a world: DEM, orbital map of each zone, preview"),
    "generate": ("planet_nn.data.generate", "render a LUNA-style dataset into shards"),
    "merge-shards": (
        "planet_nn.data.merge",
        "check the manifests of 'generate --shard K/N' runs and merge them into one manifest.json",
    ),
    "train": ("planet_nn.train.command", "train a Siamese model (plain loop)"),
    "curves": ("planet_nn.train.curves", "redraw a run's training curves (curves.png) from metrics.jsonl"),
    "index": ("planet_nn.search.index_command", "build, merge and query map indexes"),
    "candidates": (
        "planet_nn.search.candidates_command",
        "pre-render a zone's twin-world candidates for v1 (views on a grid, optional map index)",
    ),
    "evaluate": (
        "planet_nn.evaluation_sets",
        "Best-N evaluation against baselines (one zone, or sets side by side)",
    ),
    "compare": (
        "planet_nn.comparison",
        "two evaluations of the same queries, query by query (paired bootstrap of Best N)",
    ),
    "trend": (
        "planet_nn.trend",
        "several evaluations of the same sets in one figure (an ablation: R@1 and Best N against x)",
    ),
    "sunsweep": (
        "planet_nn.sun_sweep",
        "each model's result per world against its sun's elevation, in one figure",
    ),
    "export": ("planet_nn.export.command", "export a checkpoint to ONNX for the rover runtime"),
    "ensemble": ("planet_nn.export.ensemble", "several exported v0 models as one model folder (mean score)"),
    "card": ("planet_nn.export.card_heldout", "write a held-out evaluation into an exported model's card"),
    "validate": ("planet_nn.export.validate", "check an exported model folder: graphs, runtime, parity"),
    "localise": ("planet_nn.runtime.localise", "localise rover views on an orbital map (ONNX)"),
    "demo": ("planet_nn.demo", "from nothing to a localised rover with the shipped model"),
    "coregister": ("planet_nn.analysis.coregister", "the offset between two rasters of one place"),
    "realism": ("planet_nn.analysis.realism", "statistics of synthetic orbital maps against real NAC crops"),
}


def build_parser(selected: str | None = None) -> argparse.ArgumentParser:
    """The parser; only the ``selected`` subcommand's module is imported (torch is slow)."""
    parser = argparse.ArgumentParser(prog="planet-nn", description=__doc__.splitlines()[0].replace("``", ""))
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, (module_name, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module_name)
        if name != selected:
            continue
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise
            p.set_defaults(_missing=True)
            continue
        module.add_arguments(p)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    selected = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(selected)
    args = parser.parse_args(argv)
    if getattr(args, "_missing", False):
        print(f"error: the '{args.command}' command is not available in this build", file=sys.stderr)
        return 2
    try:
        module = importlib.import_module(args._module)
        if getattr(args, "out", None):  # before any work, for every command
            (check_out_file if getattr(module, "OUT_IS_FILE", False) else check_out_dir)(args.out)
        return int(module.run(args) or 0)
    except PlanetNNError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if exc.errno not in USER_OS_ERRORS:
            raise
        print(f"error: {os_error_message(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
