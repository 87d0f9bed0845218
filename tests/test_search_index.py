"""Map index: same ranking as the plain model forward, fingerprints, corrupt files, parts."""

import numpy as np
import pytest
import torch

from planet_nn.base.mapgeo import MapGeo
from planet_nn.errors import DataError
from planet_nn.models.config import preset
from planet_nn.models.registry import build_model
from planet_nn.search.grid import make_grid
from planet_nn.search.index import (
    array_hash,
    load_index,
    load_or_build,
    make_fingerprint,
    merge_parts,
    save_index,
)
from planet_nn.search.sliding import sliding_search
from planet_nn.search.torch_index import build_index, orbital_candidates, scorer_hash, to_model_input


@pytest.fixture(scope="module")
def setup(texture):
    torch.manual_seed(0)
    model = build_model(preset("v0_tiny")).eval()  # MatchNet, 64 px grey input
    geo = MapGeo(x_min_m=0.0, y_max_m=110.0, res_m=1.0, width_px=110, height_px=110)
    image = texture(110, 1, scales=(4, 16, 48))
    grid = make_grid(geo, 50.0, 5.0)  # 13 x 13 = 169 candidates
    fp = make_fingerprint(scorer_hash(model), array_hash(image), grid.params(), (1, 64, 64))
    source = orbital_candidates(image, grid, 64)
    meta = {"grid": grid.params()}
    index = build_index(model, source, grid.xy_m, fp, meta, batch_size=64, progress=False)
    return model, geo, image, grid, fp, index


def test_index_search_equals_plain_forward_top100(setup):
    model, geo, image, grid, _, index = setup
    query = to_model_input(geo.crop(image, 57.0, 61.0, 50.0)[None], 64)  # a place between grid nodes
    result = sliding_search(model, query, index, top_n=100)
    cands = orbital_candidates(image, grid, 64)(np.arange(len(grid)))
    with torch.inference_mode():
        plain = torch.cat(
            [model.match_score(model(query.expand(len(c), -1, -1, -1), c)) for c in cands.split(128)]
        ).numpy()
    naive_top = np.argsort(-plain, kind="stable")[:100]
    assert np.array_equal(result.indices, naive_top)
    np.testing.assert_allclose(result.all_scores, plain, rtol=1e-4, atol=1e-4)
    assert result.grid_shape == (13, 13) and result.score_map().shape == (13, 13)


def test_save_load_roundtrip_and_reuse(setup, tmp_path):
    _, _, _, _, fp, index = setup
    path = save_index(index, tmp_path / "idx.npz")
    back = load_index(path, expected_fingerprint=fp)
    assert np.array_equal(back.proj, index.proj) and np.array_equal(back.xy_m, index.xy_m)
    assert back.meta["input_shape"] == [1, 64, 64] and back.fingerprint == fp
    with np.load(path, allow_pickle=False) as z:  # what a numpy-only runtime reads
        assert sorted(z.files) == ["fingerprint", "meta", "proj", "xy_m"] and z["proj"].dtype == np.float32

    def fail():
        raise AssertionError("a matching index must be reused, not rebuilt")

    reused, built = load_or_build(path, fp, fail)
    assert not built and np.array_equal(reused.proj, index.proj)


def test_stale_or_foreign_index_refused(setup, tmp_path):
    model, _, image, grid, fp, index = setup
    path = save_index(index, tmp_path / "idx.npz")
    other = build_model(preset("v0_tiny"))  # other weights
    assert scorer_hash(other) != scorer_hash(model)
    fp_other_model = make_fingerprint(scorer_hash(other), array_hash(image), grid.params(), (1, 64, 64))
    fp_other_map = make_fingerprint(
        scorer_hash(model), array_hash(image[::-1].copy()), grid.params(), (1, 64, 64)
    )
    for wrong in (fp_other_model, fp_other_map):
        with pytest.raises(DataError, match="another model, map or grid"):
            load_or_build(path, wrong, lambda: index)


@pytest.mark.parametrize("damage", ["flip", "truncate", "garbage"])
def test_corrupt_index_refused(setup, tmp_path, damage):
    _, _, _, _, fp, index = setup
    path = save_index(index, tmp_path / "idx.npz")
    data = bytearray(path.read_bytes())
    if damage == "flip":
        data[len(data) // 2] ^= 0xFF  # inside the proj array: the zip CRC catches it
    elif damage == "truncate":
        data = data[: len(data) // 3]
    else:
        data = bytearray(b"not an index at all")
    path.write_bytes(bytes(data))
    with pytest.raises(DataError, match="corrupt|not a map index"):
        load_index(path, expected_fingerprint=fp)


def test_parts_merge_to_the_whole(setup, tmp_path):
    model, _, image, grid, fp, index = setup
    source = orbital_candidates(image, grid, 64)
    meta = {"grid": grid.params()}
    parts = [build_index(model, source, grid.xy_m, fp, meta, part=(k, 3), progress=False) for k in (2, 0, 1)]
    paths = [save_index(p, tmp_path / f"part{k}.npz") for k, p in enumerate(parts)]
    with pytest.raises(DataError, match="part"):
        load_index(paths[0])  # a part alone is not a usable index
    merged = merge_parts([load_index(p, allow_part=True) for p in paths])
    assert merged.is_complete and merged.grid_shape == index.grid_shape
    np.testing.assert_allclose(merged.proj, index.proj, rtol=1e-5, atol=1e-6)
    assert np.array_equal(merged.xy_m, index.xy_m)
    with pytest.raises(DataError, match="tile"):
        merge_parts(parts[:2])  # parts 2 and 0: a gap
    with pytest.raises(DataError, match="cover"):
        merge_parts(parts[1:])  # parts 0 and 1: the end is missing
