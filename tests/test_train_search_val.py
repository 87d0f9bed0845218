"""The evaluation's Best-N search over the val zone during training (``train.search_val``)."""

from __future__ import annotations

import math

import pytest
import torch
from test_train_loop import tiny_cfg

from planet_nn.config import from_dict, to_dict
from planet_nn.data.datasets import synthetic_zone
from planet_nn.errors import ConfigError
from planet_nn.evaluation import evaluate
from planet_nn.models.checkpoint import load_checkpoint
from planet_nn.models.config import PRESETS
from planet_nn.models.registry import build_model
from planet_nn.search.config import EvalConfig
from planet_nn.train.config import RunConfig, SearchValConfig
from planet_nn.train.loop import train
from planet_nn.train.metrics_log import read_jsonl
from planet_nn.train.search_val import prepare, search_best_n

pytestmark = pytest.mark.usefixtures("one_torch_thread")

QUERIES = 6


@pytest.fixture(scope="module")
def zones():
    return synthetic_zone("train", n_locations=32, seed=0), synthetic_zone("val", n_locations=16, seed=1)


def search_cfg(**train) -> RunConfig:
    """The loop tests' tiny run with a search every 4 steps on 6 val queries, 10 m grid."""
    cfg = to_dict(tiny_cfg())
    search = {"every": 4, "step_m": 10.0, "distance_m": 10.0, "num_queries": QUERIES}
    cfg["train"].update(search_val=search, **train)
    return from_dict(RunConfig, cfg)


def test_the_record_is_what_planet_nn_evaluate_reports_on_the_same_zone(zones, tmp_path):
    val = zones[1]
    cfg = search_cfg()
    torch.manual_seed(3)
    model = build_model(cfg.model)
    sv = cfg.train.search_val
    record = search_best_n(model, [prepare(val, 0.0, sv)], sv, cfg.model.input_hw[0])

    ev = EvalConfig(
        dataset="unused",
        zone="val",
        out=str(tmp_path / "eval"),
        methods=["model"],
        distances_m=[5.0, 10.0],
        zone_margin_m=0.0,
        figures=False,
    )
    ev = from_dict(
        EvalConfig,
        {
            **to_dict(ev),
            "grid": {"window_m": val.square_m, "step_m": 10.0},
            "regions": [{"name": "zone", "size_m": None, "num_queries": QUERIES}],
        },
    )
    results = evaluate(ev, scorer=model, zone=val, progress=False)
    m = results["regions"]["zone"]["methods"]["model"]
    assert record["search_queries"] == m["n_queries"] == QUERIES
    want = 100.0 * m["best_n_mean_frac"][m["distances_m"].index(10.0)]
    assert record["search_best_n_pct"] == pytest.approx(want, rel=1e-9)
    assert record["search_recall1"] == pytest.approx(m["recall@1_10m"])
    assert 0.0 < record["search_best_n_pct_median"] <= 100.0


def test_the_loop_logs_searches_on_their_steps_and_keeps_the_lowest_as_best(zones, tmp_path):
    cfg = search_cfg(best_metric="search_best_n_pct", steps=10, val_every=2)
    train(cfg, tmp_path / "run", zones=zones)
    val = [r for r in read_jsonl(tmp_path / "run" / "metrics.jsonl") if r["split"] == "val"]
    searched = {r["step"]: r["search_best_n_pct"] for r in val if "search_best_n_pct" in r}
    assert sorted(searched) == [4, 8, 10]  # every 4 steps and after the last
    assert all(math.isfinite(v) and 0 < v <= 100 for v in searched.values())
    assert all("auc" in r for r in val)  # pair metrics at every validation still
    best = load_checkpoint(tmp_path / "run" / "best.pt")["best"]
    lowest = min(searched.values())
    assert best["metric"] == "search_best_n_pct" and best["value"] == pytest.approx(lowest)
    assert searched[best["step"]] == pytest.approx(lowest)
    assert (tmp_path / "run" / "curves.png").stat().st_size > 0


def test_search_best_n_as_best_metric_needs_a_search(zones):
    with pytest.raises(ConfigError, match="needs a train.search_val"):
        tiny_cfg(best_metric="search_best_n_pct")
    with pytest.raises(ConfigError, match="multiple of train.val_every"):
        search_cfg(val_every=3)
    v1 = to_dict(search_cfg())
    v1["model"] = {**PRESETS["v1_tiny"]}
    with pytest.raises(ConfigError, match="needs a v0 model"):
        from_dict(RunConfig, v1)


def test_a_distance_below_the_grids_reach_is_refused():
    with pytest.raises(ConfigError, match="step_m / sqrt"):
        SearchValConfig(step_m=10.0, distance_m=5.0)
