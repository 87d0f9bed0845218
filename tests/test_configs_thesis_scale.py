"""The CPU-sized thesis-scale configs (issue 11) hold what their names promise."""

from __future__ import annotations

from pathlib import Path

from planet_nn.config import load_config, to_dict
from planet_nn.data.config import DataConfig, resolve_path
from planet_nn.search.config import EvalConfig
from planet_nn.train.config import RunConfig
from planet_nn.world.config import WorldConfig
from planet_nn.world.zones import make_zones

REPO = Path(__file__).resolve().parents[1]


def test_luna_cpu_has_the_thesis_zones_in_bounded_memory():
    data = load_config(DataConfig, REPO / "configs/data/luna_cpu.yaml")
    world = load_config(WorldConfig, resolve_path(data.world, "world"), data.world_overrides)
    zones = make_zones(world.zones)
    assert {n: z.size_m for n, z in zones.items()} == {"train": 2050.0, "val": 1050.0, "test": 1050.0}
    for z in zones.values():  # every zone with its orbital margin inside the world
        x0, y0, x1, y1 = z.bounds
        m = data.orbital_margin_m
        assert x0 - m >= 0 and y0 - m >= 0 and x1 + m <= world.size_m and y1 + m <= world.size_m
    assert data.zones["train"] >= 20_000 and data.zones["test"] >= 300  # the sizes
    assert data.rover_blocks is not None and data.rover_blocks.far_group == 4  # memory per block
    assert not data.eval_only


def test_the_thesis_experiment_config_searches_the_whole_test_zone():
    cfg = load_config(EvalConfig, REPO / "configs/search/eval_cpu.yaml")
    assert cfg.dataset == "data/luna_cpu" and cfg.zone == "test"
    sizes = {r.name: (r.size_m, r.num_queries) for r in cfg.regions}
    assert sizes == {"sub300": (300.0, 50), "zone": (None, 300)}
    side = 1050.0  # candidates of the whole zone: window centres every step_m that keep the window in
    per_row = int((side - cfg.grid.window_m) / cfg.grid.step_m) + 1
    assert per_row**2 == 40_401


def test_the_mined_negatives_ablation_changes_nothing_else():
    plain = to_dict(load_config(RunConfig, REPO / "configs/model/v0_cpu.yaml"))
    mined = to_dict(load_config(RunConfig, REPO / "configs/model/v0_cpu_mined.yaml"))
    assert plain["data"].pop("hard_negatives") is None
    assert mined["data"].pop("hard_negatives")["grid_m"] > 0
    assert plain == mined
