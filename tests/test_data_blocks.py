"""Block-wise rover terrain (``rover_blocks``): same views as the whole-zone layer, bounded cost."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_data_worlds import SMALL_WORLD, rendered, tiny_cfg

from planet_nn.data.blocks import block_bounds, block_of, towards_sun, visit_order

# The far layer covers the whole (640 m) world in both paths, so only the fine layer differs.
WIDE_FAR = SMALL_WORLD[:-1] + ", rover.far_half_m=400.0]"
SIX = ["zones={val: 6}", "shard_size=3", WIDE_FAR]
BLOCKS = "rover_blocks={side_m: 20}"


@pytest.fixture(scope="module")
def whole(tmp_path_factory):
    """(zone-file folder, whole-zone pipeline, shard 0 rendered from the whole-zone layer)."""
    root = tmp_path_factory.mktemp("blocks")
    return root, *rendered(tiny_cfg(*SIX), root)


def test_block_plan_is_a_function_of_the_position():
    zone = (330.0, 60.0, 410.0, 140.0)
    assert block_of(zone, 20.0, 330.0, 60.0) == (0, 0)
    assert block_of(zone, 20.0, 409.99, 139.99) == (3, 3)
    assert block_of(zone, 20.0, 410.0, 140.0) == (3, 3)  # the far edge belongs to the last block
    assert block_bounds(zone, 30.0, (2, 0)) == (390.0, 60.0, 410.0, 90.0)  # the last column is narrower
    assert visit_order([(1, 0), (0, 1), (0, 0), (1, 0)]) == [2, 0, 3, 1]
    # a sun in the east (90 deg) casts shadows westwards: the casters lie east of the block
    grown = towards_sun((0.0, 0.0, 10.0, 10.0), 5.0, 90.0)
    np.testing.assert_allclose(grown, (0.0, 0.0, 15.0, 10.0), atol=1e-9)


def test_blocks_render_the_whole_zone_views_when_the_overlap_covers_its_layer(whole):
    """With the overlap as large as the whole-zone layer and no halo, blocks are the same terrain."""
    root, _, arrays = whole
    _, same = rendered(tiny_cfg(*SIX, "rover_blocks={side_m: 20, overlap_m: 100, shadow_cap_m: 0}"), root)
    diff = np.abs(same["views"].astype(int) - arrays["views"])
    assert diff.max() <= 1 and (diff > 0).mean() < 1e-5  # measured: 1 pixel in 1.7 M off by one
    for name in ("orbital", "twin_views", "xy_m", "yaw_rad", "index"):
        np.testing.assert_array_equal(same[name], arrays[name])


def test_a_location_sees_the_same_near_field_from_its_block(whole):
    """Default overlap: within rover.near_half_m of the location the views agree; beyond, the
    far layer takes over (as World.rover_terrain's does), where the whole zone's fine layer
    happened to reach farther."""
    from planet_nn.render.surface import render_views

    root, pipe, arrays = whole
    blocks, _ = rendered(tiny_cfg(*SIX, BLOCKS), root)
    sun, api = pipe.world_cfg.sun, pipe.render_api
    reach = pipe.world_cfg.rover.near_half_m
    for (x, y), yaw in zip(arrays["xy_m"], arrays["yaw_rad"], strict=True):
        pos = torch.tensor([[x, y]], dtype=torch.float64)
        out = [
            render_views(t, pos, api.rig, sun, api.rover_cfg, torch.Generator().manual_seed(7), yaw)
            for t in (pipe.rover_terrain("val", sun), blocks.rover_terrain("val", sun, (x, y)))
        ]
        seen = out[0]["xyz_m"][0]  # (V, 3, H, W) world point of each pixel
        dist = torch.maximum((seen[:, 0] - x).abs(), (seen[:, 1] - y).abs())
        near = (dist < reach - 0.5) & ~out[0]["sky"][0]
        diff = (out[0]["image"][0] - out[1]["image"][0]).abs() * 255
        assert float(diff[near].max()) < 1.0  # under one grey level in the near field
        assert float(near.float().mean()) > 0.4  # and that is much of the view (8 m reach here)


def test_blocks_are_deterministic_whatever_was_rendered_first(whole):
    from planet_nn.data.pipeline import LunaPipeline
    from planet_nn.data.plan import all_jobs

    root, _, _ = whole
    cfg = tiny_cfg(*SIX, BLOCKS)
    fresh, first = rendered(cfg, root)  # shard 0, then shard 1
    jobs = all_jobs(cfg)
    second = fresh.render_shard(root, jobs[1])
    other = LunaPipeline.from_config(cfg)  # another worker: shard 1 first, then shard 0
    again_second = other.render_shard(root, jobs[1])
    again_first = other.render_shard(root, jobs[0])
    assert other.blocks_prepared > 0
    for name in first:
        np.testing.assert_array_equal(first[name], again_first[name])
        np.testing.assert_array_equal(second[name], again_second[name])


def test_a_shard_prepares_only_its_own_blocks(whole):
    from planet_nn.data.pipeline import LunaPipeline
    from planet_nn.data.plan import all_jobs, location_pose

    root, _, _ = whole
    cfg = tiny_cfg(*SIX, BLOCKS)
    pipe = LunaPipeline.from_config(cfg)
    job = all_jobs(cfg)[1]
    pipe.render_shard(root, job)
    zone = pipe.zone_bounds("val")
    own = {
        block_of(zone, 20.0, *location_pose(cfg, zone, "val", i)[:2])
        for i in range(job.first_id, job.first_id + job.count)
    }
    assert pipe.blocks_prepared == len(own)  # once per block of its own locations, never the zone
    assert len(pipe._rover_shaded) <= cfg.rover_blocks.cache


def test_the_block_setting_enters_the_hash_only_when_set(whole):
    from planet_nn.data.config import identity

    _, pipe, _ = whole
    assert "rover_blocks" not in identity(pipe.cfg)  # datasets made before keep their hash
    blocks, _ = rendered(tiny_cfg(*SIX, BLOCKS), whole[0])
    assert identity(blocks.cfg)["rover_blocks"]["side_m"] == 20.0
    assert blocks.config_hash() != pipe.config_hash()  # resume never mixes the two
