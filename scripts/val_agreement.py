"""Does a validation config rank models the way the held-out sets do?

    python scripts/val_agreement.py --val-names "two-sun val zones" "selection family" \
        --row NAME HELDOUT_EVAL VAL_EVAL VAL_EVAL --row ... --out docs/img/val_agreement.png

Each ``--row`` is one model: its held-out evaluation folder (``evaluate.py --config
configs/search/eval_heldout_tiny.yaml``) and one evaluation folder per validation config, in
the order of ``--val-names``. For every validation config it prints (JSON) the Spearman rank
correlation, over the models, between the config's Best N @ 5 m (% of the candidates, what
``scripts/select_ensemble.py`` minimises) and each held-out set's Best N @ 10 m (the issue's
target), and the mean of the held-out sets (the first set, in distribution, left out), and
draws one scatter panel per validation config; ``--subset NAME...`` adds the correlations over
those models alone (leaving out models far worse than the rest, which any config ranks
last). It reads finished evaluations only: it measures a validation config, it chooses nothing.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def model_rows(folder: str) -> dict[str, dict]:
    """{set name: the model's row} of a sets evaluation folder, in its sets' order."""
    sets = json.loads((Path(folder) / "results.json").read_text())["sets"]
    return {name: s["methods"]["model"] for name, s in sets.items()}


def spearman(a: list[float], b: list[float]) -> float:
    """Rank correlation of two equal-length sequences (ties get their mean rank)."""

    def ranks(x: list[float]) -> np.ndarray:
        x = np.asarray(x, np.float64)
        r = np.empty(len(x))
        r[np.argsort(x, kind="stable")] = np.arange(len(x))
        for v in np.unique(x):  # ties: the mean of the ranks they share
            r[x == v] = r[x == v].mean()
        return r

    ra, rb = ranks(a), ranks(b)
    return float(np.corrcoef(ra, rb)[0, 1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--val-names", nargs="+", required=True, help="one name per validation config")
    parser.add_argument("--row", nargs="+", action="append", required=True, metavar="ARG",
                        help="NAME HELDOUT_EVAL VAL_EVAL...: one model")  # fmt: skip
    parser.add_argument("--subset", nargs="+", default=[], help="also correlate over these only")
    parser.add_argument("--out", help="figure (PNG); none when left out")
    args = parser.parse_args()
    width = 2 + len(args.val_names)
    if len(args.row) < 3 or any(len(r) != width for r in args.row):
        sys.exit(f"give at least 3 --row, each NAME HELDOUT_EVAL and {len(args.val_names)} VAL_EVAL folders")
    names = [r[0] for r in args.row]
    heldout = [model_rows(r[1]) for r in args.row]
    held_sets = list(heldout[0])[1:]  # the first set is the in-distribution zone
    held = {s: [h[s]["best_n_10m_pct"] for h in heldout] for s in held_sets}
    held["mean of the held-out sets"] = np.mean([held[s] for s in held_sets], axis=0).tolist()
    report = {"models": names, "held_out_best_n_10m_pct": held, "validation": {}}
    for j, val_name in enumerate(args.val_names):
        val = [next(iter(model_rows(r[2 + j]).values()))["best_n_5m_pct"] for r in args.row]
        rho = {s: spearman(val, v) for s, v in held.items()}
        report["validation"][val_name] = {"best_n_5m_pct": val, "spearman": rho}
        if args.subset:
            pick = [names.index(n) for n in args.subset]
            sub = {s: spearman([val[i] for i in pick], [v[i] for i in pick]) for s, v in held.items()}
            report["validation"][val_name]["spearman_subset"] = sub
    print(json.dumps(report, indent=2))
    if args.out:
        draw(report, Path(args.out))
    return 0


def draw(report: dict, out: Path) -> None:
    """One panel per validation config: its Best N @ 5 m against the held-out mean @ 10 m.

    Points carry numbers and the names are listed under the panels: names of near models
    written beside their points overlapped."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    vals = report["validation"]
    y = report["held_out_best_n_10m_pct"]["mean of the held-out sets"]
    fig, axes = plt.subplots(1, len(vals), figsize=(5.2 * len(vals), 4.4), squeeze=False, sharey=True)
    for ax, (name, v) in zip(axes[0], vals.items(), strict=True):
        x = v["best_n_5m_pct"]
        ax.scatter(x, y, color="tab:blue")
        for i, (xi, yi) in enumerate(zip(x, y, strict=True)):
            ax.annotate(str(i + 1), (xi, yi), textcoords="offset points", xytext=(4, 3), fontsize=8)
        rho = v["spearman"]["mean of the held-out sets"]
        ax.set_title(f"{name}: Spearman {rho:+.2f}")
        ax.set_xlabel(f"{name}: Best N @ 5 m, % of the candidates")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("held-out sets: mean Best N @ 10 m, %")
    fig.suptitle("Does the validation config rank models as the held-out sets do? (lower is better)")
    names = [f"{i + 1}: {m}" for i, m in enumerate(report["models"])]
    rows = (len(names) + 1) // 2
    key = "\n".join("    ".join(f"{n:<48}" for n in names[r::rows]).rstrip() for r in range(rows))
    fig.text(0.01, 0.01, key, fontsize=7, family="monospace", va="bottom")
    fig.tight_layout(rect=(0, 0.035 * rows + 0.02, 1, 1))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
