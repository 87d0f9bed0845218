"""Where the real-texture gap lies: the pit's orbital map against the procedural test zone's.

    python bench/real_gap.py [--real data/real_tranquillitatis_pit] [--procedural data/luna_tiny]
                             [--model models/v0_tiny] [--out runs/real_gap]

Prints one JSON object:

- ``stats``: grey-level mean / std (0..1) of the orbital map, of the true orbital crops and of
  the top-down queries, and the mean NCC of each query with its own true crop (how much of
  the map the rover's rendering shows at all), for both datasets;
- ``variants``: v0 (ONNX), NCC and random on the pit's test zone with the orbital map as it
  is; with its no-data (the pit, 0) set to the mean grey; and then with its grey levels
  mapped onto the procedural map's (``linear``: same mean and std; ``histogram``: same
  histogram). Only the map side changes: the queries are rendered by the same renderer in
  both datasets. Each also on the queries whose true window is clear of the pit. A measured
  answer to "is it the pit, or the map's photometry?".
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np


def ncc(a: np.ndarray, b: np.ndarray) -> float:
    a = a.astype(np.float64).ravel() - a.mean()
    b = b.astype(np.float64).ravel() - b.mean()
    return float((a * b).sum() / np.sqrt((a * a).sum() * (b * b).sum() + 1e-12))


def stats(zone) -> dict:
    m = zone.orbital_map[zone.orbital_map > 0].astype(np.float64) / 255  # 0: no-data (the pit)
    pairs = [ncc(q, c) for q, c in zip(zone.topdown, zone.orbital, strict=True)]
    return {
        "map_mean": round(float(m.mean()), 3),
        "map_std": round(float(m.std()), 3),
        "crop_std_mean": round(float(np.mean([c.std() / 255 for c in zone.orbital])), 3),
        "query_mean": round(float(zone.topdown.mean() / 255), 3),
        "query_std_mean": round(float(np.mean([q.std() / 255 for q in zone.topdown])), 3),
        "true_pair_ncc_mean": round(float(np.mean(pairs)), 3),
    }


def remap(image: np.ndarray, reference: np.ndarray, how: str) -> np.ndarray:
    """``image``'s valid (> 0) grey levels mapped onto ``reference``'s: linear or by histogram."""
    valid, ref = image > 0, reference[reference > 0].astype(np.float64)
    src = image[valid].astype(np.float64)
    if how == "linear":
        out = (src - src.mean()) / src.std() * ref.std() + ref.mean()
    else:
        ranks = np.argsort(np.argsort(src, kind="stable"), kind="stable") / max(len(src) - 1, 1)
        out = np.sort(ref)[np.round(ranks * (len(ref) - 1)).astype(np.int64)]  # the same quantile
    result = image.copy()
    result[valid] = np.clip(np.round(out), 1, 255).astype(np.uint8)
    return result


def _pct(best_n: float | None, n_candidates: int) -> float | None:
    return None if best_n is None else round(100 * best_n / n_candidates, 1)


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--real", default="data/real_tranquillitatis_pit")
    parser.add_argument("--procedural", default="data/luna_tiny")
    parser.add_argument("--model", default="models/v0_tiny")
    parser.add_argument("--out", default="runs/real_gap")
    parser.add_argument("--queries", type=int, default=150)
    args = parser.parse_args()

    import torch

    torch.set_num_threads(1)
    from planet_nn.config import load_config
    from planet_nn.data.shards import load_zone
    from planet_nn.evaluation import evaluate
    from planet_nn.search.adapters import load_model, torch_api
    from planet_nn.search.config import EvalConfig, RegionConfig

    real, proc = load_zone(args.real, "test"), load_zone(args.procedural, "test")
    report = {"stats": {"procedural": stats(proc), "real": stats(real)}, "variants": {}}
    scorer = torch_api(load_model(args.model))
    base = load_config(EvalConfig, Path(__file__).resolve().parents[1] / "configs/search/eval_tiny.yaml")
    nodata = real.orbital_map == 0
    filled_map = real.orbital_map.copy()
    filled_map[nodata] = int(round(real.orbital_map[~nodata].mean()))
    maps = {
        "as_is": real.orbital_map,
        "nodata_filled": filled_map,
        "filled_linear": remap(filled_map, proc.orbital_map, "linear"),
        "filled_histogram": remap(filled_map, proc.orbital_map, "histogram"),
    }
    d10 = base.distances_m.index(10.0)
    for how, image in maps.items():
        cfg = dataclasses.replace(
            base,
            dataset=args.real,
            out=str(Path(args.out) / how),
            methods=["model", "ncc", "random"],
            regions=[RegionConfig(name="zone", size_m=None, num_queries=args.queries)],
            index_dir=None,
            overlay_queries=1,
        )
        res = evaluate(cfg, scorer=scorer, zone=dataclasses.replace(real, orbital_map=image), progress=False)
        res = res["regions"]["zone"]
        n = res["n_candidates"]
        # queries whose true 50 m window holds no no-data pixel (clear of the pit)
        clear = np.array(
            [not real.orbital_geo.crop(nodata, x, y, base.grid.window_m).any() for x, y in res["query_xy_m"]]
        )
        row = {"candidates": n, "queries": len(clear), "clear_of_pit": int(clear.sum())}
        for m, v in res["methods"].items():
            pq = res["per_query"][m]
            best10 = np.array([b[d10] for b in pq["best_n"]], np.float64)
            err = np.array(pq["top1_error_m"])
            row[m] = {
                "R@1_5m": round(v["recall@1_5m"], 3),
                "best_n_10m_pct": _pct(v["best_n_mean"][d10], n),
                "median_top1_m": round(v["top1_error_median_m"], 1),
                "clear_R@1_5m": round(float(np.mean(err[clear] <= 5.0)), 3),
                "clear_best_n_10m_pct": round(100 * float(np.nanmean(best10[clear])) / n, 1),
            }
        report["variants"][how] = row
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
