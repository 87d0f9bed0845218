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


def test_thesis_size_luna_renders_in_blocks_of_bounded_size():
    """luna.yaml's 2.05 km train zone at 0.05 m would be a 1.7 Gpx layer; per block it is not."""
    data = load_config(DataConfig, REPO / "configs/data/luna.yaml")
    world = load_config(WorldConfig, resolve_path(data.world, "world"), data.world_overrides)
    blocks, rover = data.rover_blocks, world.rover
    assert blocks is not None and blocks.twin_overlap_m is not None  # no zone-sized layer at all
    # the shading window at most: the block, the near reach on every side, the shadow cap
    shade_side = blocks.side_m + 2 * rover.near_half_m + blocks.shadow_cap_m
    assert (shade_side / rover.near_res_m) ** 2 < 20e6  # bench/block_cost.py: 1.04 GB peak on a CPU
    far_side = blocks.far_side_m + 2 * rover.far_half_m
    assert (far_side / rover.far_res_m) ** 2 < 8e6
    whole = (world.zones.train_m + 2 * rover.near_half_m) / rover.near_res_m
    assert whole**2 > 1e9  # what the blocks avoid


def test_the_thesis_experiment_config_searches_the_whole_test_zone():
    cfg = load_config(EvalConfig, REPO / "configs/search/eval_cpu.yaml")
    assert cfg.dataset == "data/luna_cpu" and cfg.zone == "test"
    sizes = {r.name: (r.size_m, r.num_queries) for r in cfg.regions}
    assert sizes == {"sub300": (300.0, 50), "zone": (None, 300)}
    assert per_row_candidates(1050.0, cfg) ** 2 == 40_401  # the whole zone's candidates


def test_the_dense_sub_region_set_is_luna_cpus_test_zone_centre():
    """heldout_luna_cpu_sub300: 50 queries in the 300 m square eval_cpu.yaml's sub300 searches."""
    from planet_nn.data.pipeline import LunaPipeline
    from planet_nn.evaluation import region_bounds

    luna = load_config(DataConfig, REPO / "configs/data/luna_cpu.yaml")
    dense = load_config(DataConfig, REPO / "configs/data/heldout_luna_cpu_sub300.yaml")
    assert dense.eval_only and dense.zones == {"test": 50} and dense.location_square_m == 300.0
    same = ("world", "world_overrides", "rig", "square_m", "image_px", "orbital_margin_m", "artefacts")
    assert all(getattr(dense, k) == getattr(luna, k) for k in same)
    pipe = LunaPipeline.from_config(dense)
    region = region_bounds(pipe.zone_bounds("test"), 300.0)
    h = dense.square_m / 2  # every query's 50 m window inside the region, as select_queries asks
    for k in range(dense.zones["test"]):
        x, y = pipe.location_pose("test", k)[:2]
        assert region[0] + h <= x <= region[2] - h and region[1] + h <= y <= region[3] - h
    cfg = load_config(EvalConfig, REPO / "configs/search/eval_cpu_sub300.yaml")
    assert cfg.dataset == "data/heldout_luna_cpu_sub300"
    assert [(r.size_m, r.num_queries) for r in cfg.regions] == [(300.0, 50)]
    assert per_row_candidates(300.0, cfg) ** 2 == 2_601


def per_row_candidates(side_m: float, cfg: EvalConfig) -> int:
    """Window centres every step_m along one side that keep the whole window in."""
    return int((side_m - cfg.grid.window_m) / cfg.grid.step_m) + 1


def test_the_mined_negatives_ablation_changes_nothing_else():
    plain = to_dict(load_config(RunConfig, REPO / "configs/model/v0_cpu.yaml"))
    mined = to_dict(load_config(RunConfig, REPO / "configs/model/v0_cpu_mined.yaml"))
    assert plain["data"].pop("hard_negatives") is None
    assert mined["data"].pop("hard_negatives")["grid_m"] > 0
    assert plain == mined
