"""Block-wise rover terrain (``rover_blocks``): same views as the whole-zone layer, bounded cost."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_data_worlds import SMALL_WORLD, rendered, tiny_cfg

from planet_nn.data.blocks import block_bounds, block_of, placement_cells, towards_sun, visit_order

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
    zone = (330.0, 60.0, 410.0, 140.0)  # where a zone's locations lie
    assert block_of(zone, 20.0, 330.0, 60.0) == (0, 0)
    assert block_of(zone, 20.0, 409.99, 139.99) == (3, 3)
    assert block_of(zone, 20.0, 410.0, 140.0) == (3, 3)  # the far edge belongs to the last block
    assert block_bounds(zone, 30.0, (2, 0)) == (390.0, 60.0, 410.0, 90.0)  # the last column is narrower
    assert visit_order([(1, 0), (0, 1), (0, 0), (1, 0)]) == [0, 3, 1, 2]  # blocks as they first come
    # a sun in the east (90 deg) casts shadows westwards: the casters lie east of the block
    grown = towards_sun((0.0, 0.0, 10.0, 10.0), 5.0, 90.0)
    np.testing.assert_allclose(grown, (0.0, 0.0, 15.0, 10.0), atol=1e-9)


@pytest.mark.parametrize("far_side", ["null", "40"])  # the far layer per block, or per 2 x 2 blocks
def test_blocks_render_the_whole_zone_views_when_the_overlap_covers_its_layer(whole, far_side):
    """With the overlap as large as the whole-zone layer and no halo, blocks are the same terrain:
    each location of the whole-zone shard rendered again from its block."""
    root, pipe, arrays = whole
    opts = f"rover_blocks={{side_m: 20, overlap_m: 100, shadow_cap_m: 0, far_side_m: {far_side}}}"
    blocks, _ = rendered(tiny_cfg(*SIX, opts), root)
    sun = pipe.world_cfg.sun
    for k, loc_id in enumerate(arrays["index"]):
        x, y, yaw, seed = pipe.location_pose("val", int(loc_id))
        terrain = blocks.rover_terrain("val", sun, (x, y))
        views, topdown, z = pipe.render_api.rover(terrain, x, y, yaw, seed, sun)
        diff = np.abs(views.astype(int) - arrays["views"][k])
        assert diff.max() <= 1 and (diff > 0).mean() < 1e-4  # measured: 1 pixel in 1.7 M off by one
        assert np.abs(topdown.astype(int) - arrays["topdown"][k]).max() <= 1
        assert abs(z - arrays["z_m"][k]) < 1e-5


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
    from planet_nn.data.plan import all_jobs

    root, _, _ = whole
    cfg = tiny_cfg(*SIX, BLOCKS)
    pipe = LunaPipeline.from_config(cfg)
    job = all_jobs(cfg)[1]
    pipe.render_shard(root, job)
    area = pipe.location_area("val")
    ids = range(job.first_id, job.first_id + job.count)
    own = {block_of(area, 20.0, *pipe.location_pose("val", i)[:2]) for i in ids}
    assert pipe.blocks_prepared == len(own) < len(placement_cells(area, 20.0)[0])
    assert len(pipe._rover_shaded) <= cfg.rover_blocks.cache


def test_the_block_setting_enters_the_hash_only_when_set(whole):
    from planet_nn.data.config import identity

    _, pipe, _ = whole
    assert "rover_blocks" not in identity(pipe.cfg)  # datasets made before keep their hash
    blocks, _ = rendered(tiny_cfg(*SIX, BLOCKS), whole[0])
    assert identity(blocks.cfg)["rover_blocks"]["side_m"] == 20.0
    assert blocks.config_hash() != pipe.config_hash()  # resume never mixes the two
    assert "far_side_m" not in identity(blocks.cfg)["rover_blocks"]  # nor block datasets made before
    shared = tiny_cfg(*SIX, "rover_blocks={side_m: 20, far_side_m: 60}")
    assert identity(shared)["rover_blocks"]["far_side_m"] == 60.0


def test_a_far_square_must_hold_whole_blocks():
    from planet_nn.errors import ConfigError

    with pytest.raises(ConfigError, match="whole multiple of side_m"):
        tiny_cfg("rover_blocks={side_m: 20, far_side_m: 50}")


def test_a_shared_far_layer_is_prepared_once_per_square(whole):
    """A shard's blocks in one far square share one far layer; the near field is unchanged."""
    from planet_nn.data.pipeline import LunaPipeline
    from planet_nn.data.plan import all_jobs

    root, _, _ = whole
    per_block = LunaPipeline.from_config(tiny_cfg(*SIX, BLOCKS))
    shared = LunaPipeline.from_config(tiny_cfg(*SIX, "rover_blocks={side_m: 20, far_side_m: 80}"))
    job = all_jobs(shared.cfg)[0]
    x, y = shared.location_pose("val", job.first_id)[:2]
    sun = shared.world_cfg.sun
    a, b = per_block.rover_terrain("val", sun, (x, y)), shared.rover_terrain("val", sun, (x, y))
    torch.testing.assert_close(a.fields[0], b.fields[0], rtol=0, atol=0)  # the same near layer
    assert b.layers[1].geo.width_px >= a.layers[1].geo.width_px  # a far layer at least as wide
    area = shared.location_area("val")
    neighbour = block_of(area, 20.0, x, y)
    neighbour = (neighbour[0] ^ 1, neighbour[1])  # the other block of its 2-block column pair
    c = shared.rover_block("val", sun, neighbour)
    assert c.fields[1] is b.fields[1]  # not shaded again
    # squares of one block: the next square frees the blocks holding the last (one far layer alive)
    single = LunaPipeline.from_config(tiny_cfg(*SIX, "rover_blocks={side_m: 20, far_side_m: 20}"))
    single.rover_block("val", sun, (0, 0))
    single.rover_block("val", sun, (1, 0))
    assert [key[3] for key in single._rover_shaded] == [(1, 0)]


def test_grouped_placement_keeps_each_far_square_together():
    area = (0.0, 0.0, 100.0, 70.0)  # 5 x 4 blocks of 20 m (the last row narrower)
    plain, _ = placement_cells(area, 20.0)
    grouped, share = placement_cells(area, 20.0, 2)
    assert sorted(map(tuple, grouped)) == sorted(map(tuple, plain))  # the same blocks, reordered
    assert share[-1] == pytest.approx(1.0)
    squares = [(int(r[0] // 40), int(r[1] // 40)) for r in grouped]
    runs = [sq for k, sq in enumerate(squares) if k == 0 or sq != squares[k - 1]]
    assert len(runs) == len(set(squares)) == 6  # each 2 x 2 square once, in one run
    steps = np.abs(np.diff(grouped[:, :2], axis=0)).sum(axis=1)
    assert (steps[[k for k in range(len(steps)) if squares[k] == squares[k + 1]]] == 20.0).all()
    assert visit_order([(3, 0), (0, 1), (1, 0), (2, 1)], group=2) == [0, 3, 1, 2]


def test_stratified_placement_is_uniform_and_block_major():
    """Blocks share the ids in proportion to their area; a run of ids lies in neighbouring blocks."""
    cfg = tiny_cfg("zones={train: 2000}", "rover_blocks={side_m: 30}")
    from planet_nn.data.pipeline import LunaPipeline

    pipe = LunaPipeline.from_config(cfg)
    area = pipe.location_area("train")  # 200 m: 7 x 7 blocks, the last ones narrower
    xy = np.array([pipe.location_pose("train", i)[:2] for i in range(2000)])
    assert (xy[:, 0] >= area[0]).all() and (xy[:, 0] <= area[2]).all()
    assert (xy[:, 1] >= area[1]).all() and (xy[:, 1] <= area[3]).all()
    rects, share = placement_cells(area, 30.0)
    x, y = xy[:, 0], xy[:, 1]
    inside = [(x >= r[0]) & (x <= r[2]) & (y >= r[1]) & (y <= r[3]) for r in rects]
    counts = np.array([int(c.sum()) for c in inside])
    expected = np.diff(np.concatenate([[0.0], share])) * 2000
    assert np.abs(counts - expected).max() <= 1.0  # stratified: each block its share, to one location
    blocks = [block_of(area, 30.0, *p) for p in xy[:50]]  # the first shard of 50
    assert len(set(blocks)) <= 3


@pytest.mark.parametrize("blocks", [None, BLOCKS])  # drawn in the square, or stratified in its blocks
def test_a_location_square_holds_every_location_and_leaves_the_zone_map_whole(blocks):
    """location_square_m: a denser set in the zone's centre; the zone and its map are unchanged."""
    from planet_nn.data.config import identity
    from planet_nn.data.pipeline import LunaPipeline

    opts = ["zones={val: 40}", "location_margin_m=5.0", "location_square_m=40.0"]
    pipe = LunaPipeline.from_config(tiny_cfg(*SIX, *opts, *([blocks] if blocks else [])))
    whole = LunaPipeline.from_config(tiny_cfg(*SIX, *opts[:2]))
    centre = pipe.world.zones["val"].centre
    xy = np.array([pipe.location_pose("val", k)[:2] for k in range(40)])
    assert np.abs(xy - centre).max() <= 15.0  # the 40 m square less the 5 m margin
    assert np.abs(xy - centre).max() > 10.0  # and the whole of it, not a smaller patch
    spread = np.array([whole.location_pose("val", k)[:2] for k in range(40)])
    assert np.abs(spread - centre).max() > 20.0  # unset: the whole 80 m zone less its margin
    assert pipe.orbital_geo("val") == whole.orbital_geo("val")  # the map covers the whole zone
    assert identity(pipe.cfg)["location_square_m"] == 40.0 and "location_square_m" not in identity(whole.cfg)


def test_a_location_square_must_fit_its_zone():
    from planet_nn.data.pipeline import LunaPipeline
    from planet_nn.errors import ConfigError

    with pytest.raises(ConfigError, match="must exceed twice location_margin_m"):
        tiny_cfg("location_square_m=40.0")  # the 25 m margin leaves nothing of a 40 m square
    pipe = LunaPipeline.from_config(tiny_cfg("location_margin_m=5.0", "location_square_m=100.0"))
    with pytest.raises(ConfigError, match="does not fit zone 'val' of 80 m"):
        pipe.location_pose("val", 0)


# ----------------------------------------------------------------------------- twin windows


def _twin_views(pipe, twin, xy, yaw):
    return pipe.render_api.twin(twin, np.asarray(xy), np.asarray(yaw), pipe.world_cfg.sun).astype(int)


def test_a_twin_window_lies_on_the_twin_layer_lattice(whole):
    from planet_nn.data.twin_files import load_twin_products
    from planet_nn.world.twin import twin_near_layer

    root, _, _ = whole
    products = load_twin_products(root, "val")
    full = twin_near_layer(products)
    window = twin_near_layer(products, (340.3, 70.0, 371.1, 96.6))
    g, w = full.geo, window.geo
    i0, j0 = round((g.y_max_m - w.y_max_m) / g.res_m), round((w.x_min_m - g.x_min_m) / g.res_m)
    assert w.res_m == g.res_m and w.x_min_m >= 340.3 and w.x_min_m - g.res_m < 340.3
    rows, cols = slice(i0, i0 + w.height_px), slice(j0, j0 + w.width_px)
    torch.testing.assert_close(window.albedo, full.albedo[rows, cols], rtol=0, atol=0)
    torch.testing.assert_close(window.height_m, full.height_m[rows, cols], rtol=0, atol=1e-5)
    assert twin_near_layer(products, (-1e4, -1e4, 1e4, 1e4)).geo == g  # clipped to the layer


def test_twin_windows_render_the_whole_twin_views_when_the_overlap_covers_its_layer(whole):
    root, pipe, arrays = whole
    blocks, _ = rendered(tiny_cfg(*SIX, "rover_blocks={side_m: 20, twin_overlap_m: 300}"), root)
    area = blocks.location_area("val")
    for k, ((x, y), yaw) in enumerate(zip(arrays["xy_m"], arrays["yaw_rad"], strict=True)):
        twin = blocks.twin_for_block(root, "val", block_of(area, 20.0, x, y))
        assert twin.layers[0].geo == blocks.twin_for_block(root, "val", None).layers[0].geo
        diff = np.abs(_twin_views(blocks, twin, [[x, y]], [yaw])[0] - arrays["twin_views"][k])
        assert diff.max() <= 1 and (diff > 0).mean() < 1e-3


def test_a_twin_window_shows_the_whole_twin_within_its_overlap(whole):
    """Points inside the window render as from the whole twin; beyond it the 1 m far layer
    takes over (a coarser texture near the horizon only)."""
    from planet_nn.render.surface import render_views

    root, pipe, _ = whole
    cfg = tiny_cfg(*SIX, "rover_blocks={side_m: 20, twin_overlap_m: 10}")
    blocks, arrays = rendered(cfg, root)
    api, area = pipe.render_api, blocks.location_area("val")
    shares = []
    for k, ((x, y), yaw) in enumerate(zip(arrays["xy_m"], arrays["yaw_rad"], strict=True)):
        window = blocks.twin_for_block(root, "val", block_of(area, 20.0, x, y))
        pos = torch.tensor([[x, y]], dtype=torch.float64)
        whole_out = render_views(
            blocks.twin_for_block(root, "val", None),
            pos,
            api.rig,
            pipe.world_cfg.sun,
            api.twin_cfg,
            heading_rad=torch.tensor([yaw]),
        )
        seen = whole_out["xyz_m"][0]  # (V, 3, H, W)
        x0, y0, x1, y1 = window.layers[0].geo.bounds
        inside = (seen[:, 0] > x0 + 0.5) & (seen[:, 0] < x1 - 0.5) & (seen[:, 1] > y0 + 0.5)
        inside &= (seen[:, 1] < y1 - 0.5) & ~whole_out["sky"][0]
        ref = (whole_out["image"][0].clamp(0, 1) * 255).round().numpy().astype(int)
        diff = np.abs(arrays["twin_views"][k].astype(int) - ref)  # the shard's own twin views
        inside = inside.numpy()
        # measured: at most 2 grey levels, on 1 pixel in 50,000 (depths interpolated across the edge)
        assert diff[inside].max() <= 2 and (diff[inside] > 1).mean() < 1e-4
        shares.append(float(inside.mean()))
    assert min(shares) > 0.3  # the window holds much of every view (10 m + the block here)


def test_a_shard_holds_one_rover_block_and_one_twin_window(whole):
    from planet_nn.data.config import identity
    from planet_nn.data.pipeline import LunaPipeline
    from planet_nn.data.plan import all_jobs

    root, _, _ = whole
    cfg = tiny_cfg(*SIX, "rover_blocks={side_m: 20, cache: 4, twin_overlap_m: 10}")
    pipe = LunaPipeline.from_config(cfg)
    area, seen = pipe.location_area("val"), set()
    for job in all_jobs(cfg):
        pipe.render_shard(root, job)
        assert len(pipe._rover_shaded) == 1 and pipe._twin_whole is None  # the block it ended in
        last = block_of(area, 20.0, *pipe.location_pose("val", job.first_id + job.count - 1)[:2])
        assert next(iter(pipe._rover_shaded))[3] == last  # where the next shard starts
        seen |= {
            block_of(area, 20.0, *pipe.location_pose("val", i)[:2])
            for i in range(job.first_id, job.first_id + job.count)
        }
    assert pipe.blocks_prepared == len(seen) > 1  # a block two shards share is prepared once
    assert identity(cfg)["rover_blocks"]["twin_overlap_m"] == 10.0
    assert "twin_overlap_m" not in identity(tiny_cfg(*SIX, BLOCKS))["rover_blocks"]  # older hashes kept


def test_the_last_block_and_far_square_are_freed_before_the_next_is_prepared(whole, monkeypatch):
    """Peak memory holds one block and one far square: when a piece of terrain is shaded, nothing
    but the pipeline's own caches keeps the blocks and far squares handed out before."""
    import weakref

    import planet_nn.render.surface as surface
    from planet_nn.data.pipeline import LunaPipeline
    from planet_nn.data.plan import all_jobs

    root, _, _ = whole
    cfg = tiny_cfg(*SIX, "rover_blocks={side_m: 20, far_side_m: 20}")  # a far square per block
    pipe = LunaPipeline.from_config(cfg)
    handed_out: list[weakref.ref] = []  # each block's terrain and far field given to the renderer
    shade, prepare = surface.prepare_terrain, pipe.rover_block

    def shade_watched(*args, **kwargs):
        cached = list(pipe._rover_shaded.values())
        held = {id(t) for t in cached} | {id(t.fields[1]) for t in cached}
        if pipe._far_shaded is not None:
            held.add(id(pipe._far_shaded[1].fields[0]))
        alive = {id(r()) for r in handed_out if r() is not None} - held
        assert not alive, f"{len(alive)} pieces of terrain already left are alive"
        return shade(*args, **kwargs)

    def handed(zone, sun, block):
        terrain = prepare(zone, sun, block)
        handed_out.extend([weakref.ref(terrain), weakref.ref(terrain.fields[1])])
        return terrain

    monkeypatch.setattr(surface, "prepare_terrain", shade_watched)
    pipe.rover_block = handed
    most_in_one_shard = 0
    for job in all_jobs(cfg):
        before = pipe.blocks_prepared
        pipe.render_shard(root, job)
        most_in_one_shard = max(most_in_one_shard, pipe.blocks_prepared - before)
    assert most_in_one_shard >= 2  # a shard moved from one block to the next
