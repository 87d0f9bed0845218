"""Separate suns, families of worlds (suites) and the held-out evaluation configs (issue 10)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from planet_nn.config import load_config
from planet_nn.data import shards
from planet_nn.data.config import DataConfig
from planet_nn.errors import ConfigError, DataError

REPO = Path(__file__).resolve().parents[1]
CONFIGS = REPO / "configs" / "data"
TINY = CONFIGS / "luna_tiny.yaml"
FAMILY = CONFIGS / "luna_worlds_tiny.yaml"
# Small rover layers, few samples and 64 px squares: the same machinery, rendered cheaply.
CHEAP = [
    "shard_size=1",
    "render={samples: 96, far_m: 200.0}",
    "reproject={work_res_m: 0.2}",
    "image_px=64",
    "twin_supersample=1",
    "twin_far_margin_m=60.0",
]
CHEAP_LAYERS = "rover.near_half_m=8.0, rover.near_res_m=0.1, rover.far_half_m=120.0, rover.far_res_m=1.0"
SMALL_WORLD = (
    f"world_overrides=[craters.K=0.005, rocks.k=0.002, zones.val_m=80.0, zones.test_m=80.0, {CHEAP_LAYERS}]"
)


def tiny_cfg(*extra: str) -> DataConfig:
    return load_config(DataConfig, TINY, ["zones={val: 2}", *CHEAP, SMALL_WORLD, *extra])


def family_cfg(*extra: str) -> DataConfig:
    zones = "zones.train_m=120.0, zones.val_m=60.0, zones.test_m=60.0"
    world = f"world_overrides=[size_m=320.0, {zones}, {CHEAP_LAYERS}]"
    return load_config(DataConfig, FAMILY, ["zones={val: 2}", *CHEAP, world, "worlds.count=2", *extra])


def rendered(cfg: DataConfig, root: Path):
    """(pipeline, shard 0 of zone val) rendered from the zone files already in ``root``."""
    from planet_nn.data import shards
    from planet_nn.data.pipeline import LunaPipeline
    from planet_nn.data.plan import all_jobs

    pipe = LunaPipeline.from_config(cfg)
    pipe.ensure_zone_files(root, "val", pipe.config_hash())
    manifest = shards.new_manifest(pipe.config_hash())  # as generate writes it before any shard
    manifest["files"].update(shards.zone_file_hashes(root, "val"))
    shards.write_json_atomic(root / shards.MANIFEST_NAME, manifest)
    return pipe, pipe.render_shard(root, all_jobs(cfg)[0])


# ----------------------------------------------------------------------------- two suns


@pytest.fixture(scope="module")
def thesis(tmp_path_factory):
    """The thesis setting: no rover_sun, the rover sees the orbital map's sun."""
    root = tmp_path_factory.mktemp("thesis")
    return root, *rendered(tiny_cfg(), root)


def test_thesis_setting_keeps_its_hash_and_config(thesis):
    from planet_nn.data.config import LATER_DEFAULTS, identity

    root, pipe, arrays = thesis
    for key in LATER_DEFAULTS:
        assert key not in identity(pipe.cfg)  # unset keys leave config.yaml and the hash as before
    sun = pipe.world_cfg.sun
    np.testing.assert_allclose(
        arrays["sun_rad"], [[math.radians(sun.elevation_deg), math.radians(sun.azimuth_deg)]]
    )
    # the thesis sun given explicitly as a rover sun is the same rendering, bit for bit
    _, same = rendered(tiny_cfg("rover_sun={elevation_deg: [30, 30], azimuth_deg: [90, 90]}"), root)
    for name in ("views", "topdown", "orbital", "twin_views", "sun_rad"):
        np.testing.assert_array_equal(same[name], arrays[name])
    assert pipe.config_hash() != rendered(tiny_cfg("eval_only=true"), root)[0].config_hash()


def test_rover_sun_moves_only_the_rovers_shadows(thesis):
    from planet_nn.base.photometry import cast_shadow
    from planet_nn.base.sun import SunConfig

    root, pipe, arrays = thesis
    low = tiny_cfg("rover_sun={elevation_deg: [12, 12], azimuth_deg: [270, 270]}")
    pipe_low, lowsun = rendered(low, root)
    np.testing.assert_allclose(lowsun["sun_rad"], [[math.radians(12), math.radians(270)]])
    # the orbital side (map crop and twin views, lit by the world's sun) is untouched
    np.testing.assert_array_equal(lowsun["orbital"], arrays["orbital"])
    np.testing.assert_array_equal(lowsun["twin_views"], arrays["twin_views"])
    assert np.abs(lowsun["views"].astype(int) - arrays["views"]).mean() > 1.0
    # the rover terrain's cast shadows are those of the rover's sun: longer at 12 deg
    sun_low, sun_map = SunConfig(12.0, 270.0), pipe.world_cfg.sun
    lit_low = pipe_low.rover_terrain("val", sun_low).fields[0][4]
    lit_map = pipe.rover_terrain("val", sun_map).fields[0][4]
    near = pipe_low.rover_terrain("val", sun_low).layers[0]
    np.testing.assert_allclose(
        lit_low.numpy(), cast_shadow(near.height_m.float(), near.geo.res_m, sun_low).numpy()
    )
    assert float(lit_low.mean()) < float(lit_map.mean())


def test_orbital_sun_moves_only_the_map(thesis, tmp_path):
    _, _, arrays = thesis
    low_map = f"{SMALL_WORLD[:-1]}, sun.elevation_deg=15.0, sun.azimuth_deg=240.0]"
    thesis_rover = "rover_sun={elevation_deg: [30, 30], azimuth_deg: [90, 90]}"
    _, other = rendered(tiny_cfg(low_map, thesis_rover), tmp_path)
    np.testing.assert_array_equal(other["views"], arrays["views"])  # same terrain, same rover sun
    assert np.abs(other["orbital"].astype(int) - arrays["orbital"]).mean() > 1.0


def test_sun_groups_are_contiguous_blocks_and_deterministic():
    from planet_nn.base.sun import SunConfig
    from planet_nn.data.plan import rover_sun, sun_group

    cfg = load_config(
        DataConfig,
        TINY,
        ["zones={train: 100}", "shard_size=10", "rover_sun={elevation_deg: [10, 60], groups: 3}"],
    )
    groups = [sun_group(cfg, "train", k) for k in range(10)]
    assert groups == sorted(groups) and set(groups) == {0, 1, 2}
    suns = [rover_sun(cfg, SunConfig(), "train", k) for k in range(10)]
    assert suns == [rover_sun(cfg, SunConfig(), "train", k) for k in range(10)]
    assert len({(s.elevation_deg, s.azimuth_deg) for s in suns}) == 3
    assert all(10 <= s.elevation_deg <= 60 for s in suns)
    other_seed = load_config(
        DataConfig,
        TINY,
        ["zones={train: 100}", "shard_size=10", "seed=1", "rover_sun={elevation_deg: [10, 60], groups: 3}"],
    )
    assert rover_sun(other_seed, SunConfig(), "train", 0) != suns[0]
    with pytest.raises(ConfigError, match="elevation"):
        load_config(DataConfig, TINY, ["rover_sun={elevation_deg: [0, 95]}"])


# ----------------------------------------------------------------------------- suites


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    from planet_nn.data.suite import generate_suite

    root = tmp_path_factory.mktemp("suite")
    generate_suite(family_cfg(), root, progress=False)
    return root


@pytest.mark.slow
def test_suite_json_records_each_world(suite):
    import yaml

    from planet_nn.data.suite import SUITE_FORMAT, member_roots, read_suite

    s = read_suite(suite)
    assert s["format"] == SUITE_FORMAT and s["members"] == ["w000", "w001"] and s["eval_only"] is False
    assert [w["name"] for w in s["worlds"]] == s["members"]
    assert member_roots(suite) == [suite / "w000", suite / "w001"]
    fam = family_cfg().worlds
    for w, root in zip(s["worlds"], member_roots(suite), strict=True):
        world = yaml.safe_load((root / "world.yaml").read_text())  # the record is what was rendered
        assert world["seed"] == w["world_seed"] and w["world_seed"] in fam.seeds()
        assert world["craters"]["K"] == pytest.approx(w["craters_K"])
        assert fam.crater_density[0] <= w["crater_density_x"] <= fam.crater_density[1]
        assert world["sun"] == w["orbital_sun"] and world["orbital"]["bits"] == w["orbital_bits"]
        assert json.loads((root / "dataset.json").read_text())["config_hash"] == w["config_hash"]
        assert shards.verify_dataset(root) == []
        za = shards.load_zone(root, "val")  # a member is a normal dataset
        el = np.degrees(za.sun_rad[:, 0])
        assert ((el >= 25) & (el <= 60)).all()
    assert s["worlds"][0]["craters_K"] != s["worlds"][1]["craters_K"]


@pytest.mark.slow
def test_worlds_side_by_side_give_the_same_bytes(suite, tmp_path):
    from planet_nn.data.suite import generate_suite

    generate_suite(family_cfg(), tmp_path, workers=2, progress=False)  # one process per world
    for name in ("w000", "w001"):
        ours = json.loads((tmp_path / name / "manifest.json").read_text())["shards"]
        theirs = json.loads((suite / name / "manifest.json").read_text())["shards"]
        assert {k: e["sha256"] for k, e in ours.items()} == {k: e["sha256"] for k, e in theirs.items()}
    assert (tmp_path / "suite.json").read_text() == (suite / "suite.json").read_text()


@pytest.mark.slow
def test_suite_resumes_to_the_same_bytes(suite):
    from planet_nn.data.suite import generate_suite

    entry = json.loads((suite / "w001" / "manifest.json").read_text())["shards"]["val/1"]
    (suite / "w001" / entry["path"]).unlink()
    summary = generate_suite(family_cfg(), suite, progress=False)
    assert summary["rendered_shards"] == 1 and summary["skipped_shards"] == 3
    assert shards.check_entry(suite / "w001", entry) is None  # same (seed, world, location), same sha256
    with pytest.raises(DataError, match="another configuration"):
        generate_suite(family_cfg("seed=3"), suite, progress=False)
    from planet_nn.data.suite import plan_members, suite_hash

    more = family_cfg("worlds.count=3")  # more worlds: the first ones stay as they are
    assert suite_hash(more) == suite_hash(family_cfg())
    assert [m.cfg for m in plan_members(more)][:2] == [m.cfg for m in plan_members(family_cfg())]


def test_family_draws_are_deterministic_and_seeded():
    from planet_nn.data.suite import plan_members

    a, b = plan_members(family_cfg()), plan_members(family_cfg())
    assert [m.record for m in a] == [m.record for m in b]
    c = plan_members(family_cfg("seed=1"))
    assert [m.record["world_seed"] for m in c] == [m.record["world_seed"] for m in a]
    assert [m.record["craters_K"] for m in c] != [m.record["craters_K"] for m in a]
    assert all(m.cfg.worlds is None and m.cfg.seed == m.record["world_seed"] for m in a)


def test_listed_world_seeds_share_places_and_draw_the_rest_per_member():
    from planet_nn.data.suite import plan_members, suite_hash

    a, b = plan_members(family_cfg("worlds.world_seeds=[5, 5]"))
    assert a.cfg.seed == b.cfg.seed == 5 and a.record["world_seed"] == b.record["world_seed"] == 5
    assert a.record["orbital_sun"] != b.record["orbital_sun"]  # drawn per member, as before
    listed = plan_members(family_cfg("worlds.world_seeds=[1000, 1001]"))
    assert [m.cfg for m in listed] == [m.cfg for m in plan_members(family_cfg())]  # = seed_start 1000
    assert suite_hash(family_cfg("worlds.world_seeds=[5, 5]")) != suite_hash(family_cfg())
    with pytest.raises(ConfigError, match="world_seeds must list count"):
        family_cfg("worlds.world_seeds=[5]")


# ----------------------------------------------------------------------------- held-out data


def test_eval_only_reaches_the_manifest_and_the_suite(tmp_path):
    from planet_nn.data.generate import generate
    from planet_nn.data.suite import generate_suite, is_eval_only, read_suite

    cfg = tiny_cfg("eval_only=true", "zones={val: 1}")
    generate(cfg, tmp_path / "d", progress=False)
    assert json.loads((tmp_path / "d" / "manifest.json").read_text())["eval_only"] is True
    assert is_eval_only(tmp_path / "d")
    generate_suite(
        family_cfg("eval_only=true", "zones={val: 1}", "worlds.count=1"), tmp_path / "s", progress=False
    )
    assert read_suite(tmp_path / "s")["eval_only"] is True and is_eval_only(tmp_path / "s")
    assert json.loads((tmp_path / "s" / "w000" / "manifest.json").read_text())["eval_only"] is True


def _configs() -> dict[str, DataConfig]:
    return {p.stem: load_config(DataConfig, p) for p in sorted(CONFIGS.glob("*.yaml"))}


def _world(cfg: DataConfig):
    from planet_nn.data.config import resolve_path
    from planet_nn.world.config import WorldConfig

    return load_config(WorldConfig, resolve_path(cfg.world, "world"), cfg.world_overrides)


def _worlds(cfg: DataConfig) -> list[tuple[int, float]]:
    """(world seed, crater K) of every world a config renders (a family: its K range's ends)."""
    world = _world(cfg)
    if cfg.worlds is None:
        return [(world.seed, world.craters.K)]
    lo, hi = cfg.worlds.crater_density or (1.0, 1.0)
    return [(s, k) for s in cfg.worlds.seeds() for k in (world.craters.K * lo, world.craters.K * hi)]


def _lowest_sun_deg(cfg: DataConfig) -> float:
    """The lowest sun elevation a config can light its maps or its rover with, degrees."""
    orbital = _world(cfg).sun.elevation_deg
    if cfg.worlds is not None and cfg.worlds.orbital_sun is not None:
        orbital = cfg.worlds.orbital_sun.elevation_deg[0]
    rover = orbital if cfg.rover_sun is None else cfg.rover_sun.lowest_elevation_deg(orbital)
    return min(orbital, rover)


def test_relative_rover_sun_is_drawn_around_each_worlds_orbital_sun():
    from planet_nn.data.plan import rover_sun
    from planet_nn.data.suite import plan_members

    cfg = load_config(DataConfig, CONFIGS / "luna_worlds_twosun_tiny.yaml")
    assert cfg.rover_sun.relative and cfg.rover_sun.lowest_elevation_deg(25.0) == 21.0
    for member in plan_members(cfg)[:6]:
        orbital = _world(member.cfg).sun
        assert 25.0 <= orbital.elevation_deg <= 50.0 and 45.0 <= orbital.azimuth_deg <= 135.0
        drawn = [rover_sun(member.cfg, orbital, "train", shard) for shard in range(20)]
        suns = {(s.elevation_deg, s.azimuth_deg) for s in drawn}
        assert len(suns) == 4  # one per sun group
        for elevation, azimuth in suns:
            assert abs(elevation - orbital.elevation_deg) <= 4.0 + 1e-9
            assert abs((azimuth - orbital.azimuth_deg + 180.0) % 360.0 - 180.0) <= 30.0 + 1e-9
        assert member.record["rover_sun_range"]["relative"] is True
    with pytest.raises(ConfigError, match="orbital_sun cannot be relative"):
        family_cfg("worlds.orbital_sun={relative: true, elevation_deg: [-5, 5]}")


def test_widening_the_rover_sun_range_scales_each_groups_offset_and_keeps_the_rest():
    from planet_nn.data.plan import rover_sun
    from planet_nn.data.suite import plan_members

    two = plan_members(load_config(DataConfig, CONFIGS / "luna_worlds_twosun_tiny.yaml"))
    wide = plan_members(load_config(DataConfig, CONFIGS / "luna_worlds_wideoffset_tiny.yaml"))
    assert [m.record["world_seed"] for m in wide] == [m.record["world_seed"] for m in two]
    for a, b in zip(two[:4], wide[:4], strict=True):
        orbital = _world(a.cfg).sun
        assert _world(b.cfg).sun == orbital  # the same orbital images
        for zone, shard in (("train", 0), ("train", 19), ("val", 1)):
            sun_a = rover_sun(a.cfg, orbital, zone, shard)
            sun_b = rover_sun(b.cfg, orbital, zone, shard)
            assert sun_b.elevation_deg == sun_a.elevation_deg
            gap_a, gap_b = ((s.azimuth_deg - orbital.azimuth_deg + 180) % 360 - 180 for s in (sun_a, sun_b))
            assert abs(gap_b) <= 45.0 + 1e-9  # signed offsets: the wider range keeps each one's side
            assert gap_b == pytest.approx(1.5 * gap_a, abs=0.02)  # suns are rounded to 0.01 deg


def test_heldout_configs_are_named_flagged_and_disjoint():
    configs = _configs()
    heldout = {n: c for n, c in configs.items() if c.eval_only}
    assert {"heldout_sun_tiny", "heldout_world_tiny", "heldout_world_sun_tiny"} <= set(heldout)
    # nobody trains on one by accident: evaluation-only sets are named heldout_* or real_*
    assert all(n.startswith(("heldout_", "real_")) for n in heldout)
    assert not any(n.startswith(("heldout_", "real_")) for n in configs if n not in heldout)
    real = {n: heldout.pop(n) for n in list(heldout) if n.startswith("real_")}
    assert real and all(_world(c).terrain is not None for c in real.values())  # real DTM worlds
    # what can train: a config with a train zone (the selection families have val zones only)
    trainable = [c for c in configs.values() if not c.eval_only and "train" in c.zones]
    train = [w for c in trainable for w in _worlds(c)]
    train_seeds = {s for s, _ in train}
    k_max = max(k for _, k in train)
    for name in ("heldout_world_tiny", "heldout_world_sun_tiny"):
        for seed, k in _worlds(heldout[name]):
            assert seed not in train_seeds, f"{name}: world seed {seed} is a training seed"
            assert k > k_max, f"{name}: crater K {k} lies inside the training range"
    # the unseen-sun set keeps the training terrain and lights it from outside every training range
    sun_cfg, tiny = heldout["heldout_sun_tiny"], configs["luna_tiny"]
    assert _worlds(sun_cfg)[0][0] == _worlds(tiny)[0][0]
    lowest_trained = min(_lowest_sun_deg(c) for c in trainable)
    for name in ("heldout_sun_tiny", "heldout_world_sun_tiny"):
        cfg = heldout[name]
        # touching at most: luna_worlds_suns_tiny's lowest draw is 20 deg, the rover's highest here
        assert cfg.rover_sun.elevation_deg[1] <= lowest_trained
        assert _world(cfg).sun.elevation_deg < lowest_trained
    # rovers at any heading: the training terrain under its own sun, only the heading drawn
    heading = heldout["heldout_heading_tiny"]
    assert heading.random_yaw and not tiny.random_yaw and heading.rover_sun is None
    assert _worlds(heading) == _worlds(tiny) and _lowest_sun_deg(heading) == _lowest_sun_deg(tiny)
    # the held-out families: four maps per condition, drawn by the same rules
    fam = {n: heldout[n + "_family_tiny"] for n in ("heldout_sun", "heldout_world", "heldout_world_sun")}
    assert all(c.worlds is not None and c.worlds.count == 4 for c in fam.values())
    assert set(fam["heldout_sun"].worlds.seeds()) == {_worlds(tiny)[0][0]}  # the training terrain
    assert fam["heldout_sun"].worlds.crater_density is None and fam["heldout_sun"].worlds.rock_k is None
    for name in ("heldout_world", "heldout_world_sun"):
        for seed, k in _worlds(fam[name]):
            assert seed not in train_seeds and k > k_max, f"{name}_family_tiny: seed {seed}, K {k}"
    for name in ("heldout_sun", "heldout_world_sun"):
        assert _lowest_sun_deg(fam[name]) >= 10.0
        cfg = fam[name]
        highest_map = cfg.worlds.orbital_sun.elevation_deg[1]
        assert highest_map < lowest_trained and highest_map + cfg.rover_sun.elevation_deg[1] <= lowest_trained
    assert _lowest_sun_deg(fam["heldout_world"]) == 30.0 and fam["heldout_world"].rover_sun is None
    # the in-range family: unseen worlds drawn inside the training ranges, under the training sun
    inrange = heldout["heldout_inrange_family_tiny"]
    onesun = configs["luna_worlds_onesun_tiny"]
    k_onesun = [k for _, k in _worlds(onesun)]
    assert inrange.worlds.count == 4 and inrange.rover_sun is None
    for seed, k in _worlds(inrange):
        assert seed not in train_seeds and min(k_onesun) <= k <= max(k_onesun), f"inrange: seed {seed}, K {k}"
    assert inrange.worlds.crater_density == onesun.worlds.crater_density
    assert inrange.worlds.orbital_sun == onesun.worlds.orbital_sun
    tiny = [c for n, c in heldout.items() if n.endswith("_tiny")]  # the 120 m test zones
    assert all(len(c.zones) == 1 and c.zones.get("test") == 200 for c in tiny)
    # the selection families are for choosing: no train zone, worlds of their own; the first two
    # with suns off every training and held-out azimuth, the second lit as low as the held-out
    # families; the third drawn inside the training ranges, under the training sun
    selection = {n: c for n, c in configs.items() if not c.eval_only and "train" not in c.zones}
    assert set(selection) == {"luna_select_tiny", "luna_select_lowsun_tiny", "luna_select_inrange_tiny"}
    seeds = {n: {s for s, _ in _worlds(c)} for n, c in configs.items()}
    for name, cfg in selection.items():
        assert set(cfg.zones) == {"val"}
        assert not seeds[name] & set().union(*(v for n, v in seeds.items() if n != name)), name
    select_inrange = selection.pop("luna_select_inrange_tiny")
    assert select_inrange.rover_sun is None and select_inrange.worlds.orbital_sun == onesun.worlds.orbital_sun
    assert all(min(k_onesun) <= k <= max(k_onesun) for _, k in _worlds(select_inrange))
    for name, cfg in selection.items():
        assert cfg.worlds.orbital_sun.azimuth_deg == (150.0, 200.0), name
        assert min(k for _, k in _worlds(cfg)) >= k_max - 1e-9, name  # as dense as the densest
    assert _lowest_sun_deg(selection["luna_select_tiny"]) == 20.0
    low = _lowest_sun_deg(selection["luna_select_lowsun_tiny"])
    assert low == _lowest_sun_deg(fam["heldout_sun"]) == 10.0  # as low as the held-out families
