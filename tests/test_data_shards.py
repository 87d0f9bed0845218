"""Shard files, manifests, sha256 verification and zone loading, on small synthetic arrays."""

from __future__ import annotations

import numpy as np
import pytest

from planet_nn.base.mapgeo import MapGeo
from planet_nn.data import shards
from planet_nn.errors import DataError
from planet_nn.fileio import save_image_atomic


def _arrays(first_id: int, n: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    return {
        "index": np.arange(first_id, first_id + n, dtype=np.int64),
        "xy_m": rng.uniform(0, 100, (n, 2)),
        "z_m": rng.uniform(0, 5, n),
        "yaw_rad": rng.uniform(0, 6.28, n),
        "views": rng.integers(0, 256, (n, 4, 9, 16), dtype=np.uint8),
        "topdown": rng.integers(0, 256, (n, 12, 12), dtype=np.uint8),
        "orbital": rng.integers(0, 256, (n, 12, 12), dtype=np.uint8),
        "twin_views": rng.integers(0, 256, (n, 4, 9, 16), dtype=np.uint8),
    }


def _dataset(root, sizes=(5, 5, 3), zone="val", manifest_part=None):
    """A synthetic dataset folder of one zone; returns the arrays written, in order."""
    rng = np.random.default_rng(0)
    manifest = shards.new_manifest("abc")
    written, first = [], 100
    (root / "config.yaml").write_text(f"square_m: 50.0\nshard_size: 5\nzones: {{{zone}: {sum(sizes)}}}\n")
    save_image_atomic(root / "zones" / f"{zone}_orbital.png", rng.integers(0, 256, (40, 40), dtype=np.uint8))
    MapGeo(0.0, 40.0, 1.0, 40, 40).save(root / "zones" / f"{zone}_orbital.json")
    for k, n in enumerate(sizes):
        arrays = _arrays(first, n, rng)
        rel = shards.shard_relpath(zone, k)
        sha = shards.write_shard(root / rel, arrays)
        entry = dict(path=rel, sha256=sha, locations=n, zone=zone, shard=k, number=k, first_id=first)
        shards.update_manifest(root, shards.manifest_name(manifest_part), manifest, entry)
        written.append(arrays)
        first += n
    return written


def test_load_zone_concatenates_in_order(tmp_path):
    written = _dataset(tmp_path)
    za = shards.load_zone(tmp_path, "val")
    assert len(za) == 13
    np.testing.assert_array_equal(za.index, np.arange(100, 113))
    np.testing.assert_array_equal(za.views, np.concatenate([w["views"] for w in written]))
    np.testing.assert_array_equal(za.twin_views[-3:], written[-1]["twin_views"])
    assert za.orbital_map.shape == (40, 40) and za.orbital_geo.res_m == 1.0
    assert za.square_m == 50.0
    assert shards.verify_dataset(tmp_path) == []


def test_load_zone_leaves_skipped_images_unread(tmp_path):
    from planet_nn.errors import InputError

    written = _dataset(tmp_path)
    za = shards.load_zone(tmp_path, "val", skip=("views", "twin_views"))
    assert za.views is None and za.twin_views is None
    np.testing.assert_array_equal(za.topdown, np.concatenate([w["topdown"] for w in written]))
    np.testing.assert_array_equal(za.index, np.arange(100, 113))
    with pytest.raises(InputError, match="only image arrays"):
        shards.load_zone(tmp_path, "val", skip=("index",))


def test_load_zone_takes_the_first_shards_only(tmp_path):
    written = _dataset(tmp_path)  # shards of 5, 5 and 3 locations
    za = shards.load_zone(tmp_path, "val", shards=2)
    np.testing.assert_array_equal(za.index, np.arange(100, 110))
    np.testing.assert_array_equal(za.topdown, np.concatenate([w["topdown"] for w in written[:2]]))
    with pytest.raises(DataError, match="4 shards asked for"):
        shards.load_zone(tmp_path, "val", shards=4)


def test_flipped_byte_is_found_and_named(tmp_path):
    _dataset(tmp_path)
    path = tmp_path / shards.shard_relpath("val", 1)
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01  # one bit inside the views array
    path.write_bytes(bytes(data))
    with pytest.raises(DataError, match="shard_00001.npz is corrupted"):
        shards.load_zone(tmp_path, "val")
    problems = shards.verify_dataset(tmp_path)
    assert len(problems) == 1 and "shard_00001.npz" in problems[0]
    # without the sha256 check the zip CRC still catches it, and names the shard too
    with pytest.raises(DataError, match="shard_00001.npz is unreadable"):
        shards.load_zone(tmp_path, "val", verify=False)


def test_truncated_shard_is_named_even_without_verify(tmp_path):
    _dataset(tmp_path)
    path = tmp_path / shards.shard_relpath("val", 2)
    path.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(DataError, match="shard_00002.npz"):
        shards.load_zone(tmp_path, "val")
    with pytest.raises(DataError, match="shard_00002.npz is unreadable"):
        shards.load_zone(tmp_path, "val", verify=False)


def test_unfinished_dataset_is_reported(tmp_path):
    _dataset(tmp_path, sizes=(5, 5))
    (tmp_path / "config.yaml").write_text("square_m: 50.0\nshard_size: 5\nzones: {val: 13}\n")
    assert shards.verify_dataset(tmp_path) == [
        "zone val: 2 of 3 shards generated; rerun 'planet-nn generate' to finish"
    ]


def test_missing_shard_and_unknown_zone(tmp_path):
    _dataset(tmp_path)
    (tmp_path / shards.shard_relpath("val", 0)).unlink()
    with pytest.raises(DataError, match="shard_00000.npz is listed in the manifest but missing"):
        shards.load_zone(tmp_path, "val")
    with pytest.raises(DataError, match="no shard of zone 'nope'"):
        shards.load_zone(tmp_path, "nope")


def test_part_manifests_merge_and_must_agree(tmp_path):
    _dataset(tmp_path, manifest_part=(1, 2))
    assert not (tmp_path / "manifest.json").exists()
    assert len(shards.load_zone(tmp_path, "val")) == 13
    other = shards.new_manifest("different")
    shards.update_manifest(
        tmp_path,
        "manifest.0-of-2.json",
        other,
        dict(path="val/x.npz", sha256="0", locations=1, zone="val", shard=9, number=9, first_id=0),
    )
    with pytest.raises(DataError, match="do not mix datasets"):
        shards.load_zone(tmp_path, "val")


def test_not_a_dataset(tmp_path):
    with pytest.raises(DataError, match="no manifest.json"):
        shards.load_zone(tmp_path, "train")
    (tmp_path / "manifest.json").write_text("{not json")
    with pytest.raises(DataError, match="unreadable"):
        shards.load_zone(tmp_path, "train")
