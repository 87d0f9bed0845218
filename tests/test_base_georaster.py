"""GeoTIFF maps and DTMs (base/georaster.py), read by tiles (search/raster_windows.py), and
``localise`` on them: real files written by rasterio in tmp_path, the shipped ONNX model."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

rasterio = pytest.importorskip("rasterio")
from rasterio.transform import Affine, from_origin  # noqa: E402

from planet_nn.base.georaster import GeoRaster, open_dtm, read_geotiff, sample_heights  # noqa: E402
from planet_nn.base.mapgeo import MapGeo  # noqa: E402
from planet_nn.errors import InputError  # noqa: E402
from planet_nn.search.grid import make_grid, orbital_windows  # noqa: E402
from planet_nn.search.raster_windows import (  # noqa: E402
    checked_raster_windows,
    kept_windows,
    raster_windows,
    scan_windows,
)

REPO = Path(__file__).resolve().parents[1]
MODEL = REPO / "models" / "v0_tiny"
REALDATA = REPO.parent / "shared" / "realdata"
MOON_EQC = "IAU_2015:30110"  # Moon (2015) sphere, ocentric, equirectangular, clon = 0
MOON_PROJ = "+proj=eqc +R=1737400 +units=m +no_defs"
R_MOON = 1737400.0


def write_tif(path, data, crs=MOON_EQC, transform=None, **profile):
    """A single-band GeoTIFF of ``data`` (H, W), origin (1000, 2000) m, 0.5 m pixels by default."""
    h, w = data.shape
    transform = from_origin(1000.0, 2000.0, 0.5, 0.5) if transform is None else transform
    with rasterio.open(
        path, "w", driver="GTiff", width=w, height=h, count=1, dtype=data.dtype.name, crs=crs,
        transform=transform, **profile,
    ) as f:  # fmt: skip
        f.write(data, 1)
    return path


def smooth(n, seed=0, top=255, dtype=np.uint8):
    rng = np.random.default_rng(seed)
    img = cv2.GaussianBlur(rng.random((n, n)).astype(np.float32), (0, 0), 3)
    return cv2.normalize(img, None, 0, top, cv2.NORM_MINMAX).round().astype(dtype)


@pytest.mark.parametrize(
    ("dtype", "top", "profile", "scale"),
    [
        (np.uint8, 255, {}, 255.0),
        (np.uint16, 4095, {"nbits": 12}, 4095.0),  # 12 bits in uint16, as the file says
        (np.uint16, 65535, {}, 65535.0),
        (np.float32, 1, {}, 1.0),
    ],
)
def test_pixel_types_geotransform_crs_and_nodata(tmp_path, dtype, top, profile, scale):
    data = smooth(40, top=top, dtype=np.float32 if dtype == np.float32 else dtype)
    data = np.clip(data, 0.01 if dtype == np.float32 else 1, None).astype(dtype)
    data[:5, :7] = 0
    path = write_tif(tmp_path / "m.tif", data, nodata=0, **profile)
    g = read_geotiff(path)
    assert g.geo == MapGeo(x_min_m=1000.0, y_max_m=2000.0, res_m=0.5, width_px=40, height_px=40)
    assert "Moon" in g.crs.name and g.crs.units == "metre"
    assert g.image.dtype == np.float32 and g.valid.dtype == bool
    assert not g.valid[:5, :7].any() and g.valid.sum() == 40 * 40 - 35
    np.testing.assert_allclose(g.image[g.valid], data[g.valid].astype(np.float64) / scale, rtol=1e-6)


def test_mask_band_and_float_dtm_in_metres(tmp_path):
    z = (smooth(30, top=1000, dtype=np.float32) - 1500.0).astype(np.float32)  # heights below datum
    with rasterio.Env(GDAL_TIFF_INTERNAL_MASK=True):
        with rasterio.open(
            tmp_path / "d.tif", "w", driver="GTiff", width=30, height=30, count=1, dtype="float32",
            crs=MOON_EQC, transform=from_origin(1000.0, 2000.0, 2.0, 2.0),
        ) as f:  # fmt: skip
            f.write(z, 1)
            mask = np.full((30, 30), 255, np.uint8)
            mask[10:, 20:] = 0
            f.write_mask(mask)
    g = read_geotiff(tmp_path / "d.tif", "dtm")
    assert g.valid.sum() == 900 - 200 and not g.valid[10:, 20:].any()
    np.testing.assert_array_equal(g.image[g.valid], z[g.valid])  # metres, unscaled
    with GeoRaster(tmp_path / "d.tif", "dtm") as dtm:
        x, y = g.geo.ij_to_xy(3.25, 4.5)  # bilinear between pixel centres
        want = (1 - 0.25) * (0.5 * z[3, 4] + 0.5 * z[3, 5]) + 0.25 * (0.5 * z[4, 4] + 0.5 * z[4, 5])
        got = sample_heights(dtm, np.array([[x, y], [2050.0, 1970.0], [1000.0 + 50, 2000.0 - 30]]))
        assert got[0] == pytest.approx(want, rel=1e-5)
        assert got[1] is None and got[2] is None  # outside the DTM; on no-data


@pytest.mark.parametrize(
    ("transform", "words"),
    [
        (Affine(0.5, 0.1, 1000.0, 0.0, -0.5, 2000.0), ["rotated or sheared", "north up", "column j east"]),
        (Affine(0.5, 0.0, 1000.0, 0.0, -0.25, 2000.0), ["non-square pixels", "north up"]),
        (Affine(0.5, 0.0, 1000.0, 0.0, 0.5, 2000.0), ["not north up", "row i growing south"]),
        (Affine(-0.5, 0.0, 1000.0, 0.0, -0.5, 2000.0), ["not north up"]),
    ],
)
def test_not_north_up_is_refused_not_flipped(tmp_path, transform, words):
    path = write_tif(tmp_path / "r.tif", smooth(20), transform=transform)
    with pytest.raises(InputError) as exc:
        GeoRaster(path)
    assert all(w in str(exc.value) for w in words), str(exc.value)
    assert "\n" not in str(exc.value)


def test_files_refused_with_one_line(tmp_path):
    cases = {
        "no georeferencing": write_tif(tmp_path / "a.tif", smooth(20), crs=None, transform=Affine.identity()),
        "int32": write_tif(tmp_path / "b.tif", smooth(20).astype(np.int32)),
        "complex64": write_tif(tmp_path / "c.tif", smooth(20).astype(np.complex64)),
        "units of degree": write_tif(tmp_path / "d.tif", smooth(20), crs="IAU_2015:30100"),
    }
    for words, path in cases.items():
        with pytest.raises(InputError, match=words):
            GeoRaster(path)
    other = write_tif(tmp_path / "e.tif", smooth(20).astype(np.float32), crs="IAU_2015:30115")  # clon 180
    with GeoRaster(write_tif(tmp_path / "m.tif", smooth(20))) as m:
        with pytest.raises(InputError, match="reproject"):
            open_dtm(other, m.crs)
    same = write_tif(tmp_path / "f.tif", smooth(20).astype(np.float32))
    with GeoRaster(tmp_path / "m.tif") as m:
        open_dtm(same, m.crs).close()  # the same CRS is accepted


def test_scan_counts_nodata_of_every_window_and_tiles_read_the_same_windows(tmp_path):
    rng = np.random.default_rng(1)
    data = smooth(250, seed=2)
    data[data == 0] = 1
    holes = rng.random((250, 250)) < 0.3
    holes[:, 180:] = True  # the east edge is no-data
    data[holes] = 0
    path = write_tif(tmp_path / "m.tif", data, nodata=0)
    with GeoRaster(path) as r:
        grid = make_grid(r.geo, 25.0, 7.0)  # 50 px windows, 14 px steps: overlapping windows
        sha, nodata = scan_windows(r, grid, progress=False, strip_rows=16)  # window edges inside strips
        want = np.array([holes[i : i + 50, j : j + 50].mean() for i, j in _tops(grid)])
        np.testing.assert_allclose(nodata, want)
        sha_again, nodata_again = scan_windows(r, grid, progress=False, strip_rows=256)  # one strip
        assert sha_again == sha
        np.testing.assert_array_equal(nodata_again, nodata)
        keep, skipped = kept_windows(nodata, "m")
        assert skipped == int((want > 0.5).sum()) > 0 and len(keep) + skipped == len(grid)
        tiles = raster_windows(r, grid, keep, (32, 32))(np.arange(len(keep)))
        some = np.array([len(grid) - 1, 0, int(np.argmax(want))])  # any windows, the skipped included
        checked, fractions = checked_raster_windows(r, grid, (32, 32))(some)
    whole = orbital_windows(np.where(holes, 0, data).astype(np.float32) / 255.0, grid, (32, 32))
    np.testing.assert_allclose(tiles, whole(keep), atol=1e-6)
    np.testing.assert_allclose(checked, whole(some), atol=1e-6)
    np.testing.assert_allclose(fractions, want[some])
    with pytest.raises(InputError, match="more than 50% no-data"):
        kept_windows(np.ones(4), "the map x")


def _tops(grid):
    from planet_nn.search.grid import window_pixels

    i0, j0, _ = window_pixels(grid)
    return list(zip(i0, j0, strict=True))


@pytest.mark.parametrize("crs", [MOON_EQC, MOON_PROJ])
def test_localise_on_a_lunar_geotiff_gives_crs_and_lat_lon(tmp_path, crs):
    from planet_nn.runtime.localise import localise

    data = smooth(200, seed=3)
    data[data == 0] = 1
    data[:, 130:] = 0  # 35 m of no-data on the east side, east of x = 1065 m
    write_tif(tmp_path / "m.tif", data, crs=crs, nodata=0)
    cv2.imwrite(str(tmp_path / "p.png"), data)  # the same pixels as PNG + sidecar
    MapGeo(1000.0, 2000.0, 0.5, 200, 200).save(tmp_path / "p.json")
    q = cv2.imwrite(str(tmp_path / "q.png"), data[40:140, 30:130])
    assert q
    geo = localise(MODEL, tmp_path / "m.tif", tmp_path / "q.png", step_m=5.0, top=3, out_dir=tmp_path / "o1")
    png = localise(MODEL, tmp_path / "p.png", tmp_path / "q.png", step_m=5.0, top=3, out_dir=tmp_path / "o2")
    assert json.loads((tmp_path / "o1" / "localise.json").read_text()) == geo
    # windows more than half no-data are skipped, not scored
    assert geo["grid_shape"] == png["grid_shape"] == [11, 11]
    centres_x = 1025.0 + 5.0 * np.arange(11)
    skipped_cols = int((((centres_x + 25.0) - 1065.0) / 50.0 > 0.5).sum())  # 2: x = 1070, 1075 m
    assert geo["skipped_nodata"] == 11 * skipped_cols > 0 and png["skipped_nodata"] == 0
    assert geo["candidates"] == 121 - geo["skipped_nodata"]
    assert geo["resampling"] == png["resampling"] == {
        "map_res_m": 0.5, "model_res_m": 50.0 / 64, "window_px": 100, "input_px": [64, 64],
        "method": "cv2.INTER_AREA", "direction": "downsampled",
    }  # fmt: skip
    # the same scores as the PNG path where no window is skipped: the same pixels, the same model
    kept = {(t["x_m"], t["y_m"]): t["score"] for t in png["top"] if t["x_m"] + 25 <= 1065}
    for t in geo["top"]:
        if (t["x_m"], t["y_m"]) in kept:
            assert t["score"] == pytest.approx(kept[(t["x_m"], t["y_m"])], abs=1e-5)
    # map coordinates: the CRS's easting / northing in metres, latitude / longitude on the Moon
    assert geo["frame"]["units"] == "metre" and geo["frame"]["lat_lon"]["body"] == "Moon"
    assert geo["frame"]["lat_lon"]["semi_major_m"] == R_MOON
    assert png["frame"]["crs"] is None and "lat_deg" not in png["top"][0]
    for t in geo["top"]:
        assert (t["crs_x"], t["crs_y"]) == (t["x_m"], t["y_m"])
        assert t["lon_deg"] == pytest.approx(math.degrees(t["x_m"] / R_MOON), rel=1e-9)
        assert t["lat_deg"] == pytest.approx(math.degrees(t["y_m"] / R_MOON), rel=1e-9)
    for key in ("model", "map", "query", "window_m", "step_m", "index", "candidates", "top", "nms_m"):
        assert key in geo  # the older fields stay
    # refined, every scored cell: no sub-cell window more than half no-data is chosen either
    n = geo["candidates"]
    fine = localise(MODEL, tmp_path / "m.tif", tmp_path / "q.png", step_m=5.0, top=n, out_dir=tmp_path / "o3",
                    refine_top=n, mirror=False)  # fmt: skip
    assert fine["refine"]["fine_step_m"] == pytest.approx(5.0 / 3) and len(fine["top"]) == n
    refined_x = np.array([t["refined_x_m"] for t in fine["top"]])
    assert refined_x.max() <= 1065.0 + 1e-6  # a window centred east of 1065 m is > 50% no-data
    assert (refined_x != [t["x_m"] for t in fine["top"]]).any()


def test_localise_with_a_dtm_gives_heights(tmp_path):
    from planet_nn.runtime.localise import localise

    data = smooth(200, seed=4)
    write_tif(tmp_path / "m.tif", data)
    z = np.fromfunction(lambda i, j: 100.0 - 0.5 * i + 0.25 * j, (50, 50), dtype=np.float32)  # a plane
    write_tif(tmp_path / "d.tif", z, transform=from_origin(1000.0, 2000.0, 2.0, 2.0))
    cv2.imwrite(str(tmp_path / "q.png"), data[50:150, 50:150])
    dtm = tmp_path / "d.tif"
    out = localise(
        MODEL, tmp_path / "m.tif", tmp_path / "q.png", step_m=10.0, out_dir=tmp_path / "o", dtm_path=dtm
    )
    for t in out["top"]:
        i, j = (2000.0 - t["y_m"]) / 2.0 - 0.5, (t["x_m"] - 1000.0) / 2.0 - 0.5
        assert t["z_m"] == pytest.approx(100.0 - 0.5 * i + 0.25 * j, abs=1e-3)


@pytest.mark.skipif(not (REALDATA / "lroc_tranquillitatis_pit").is_dir(), reason="needs ../shared/realdata")
def test_real_nac_orthoimage_as_a_lunar_geotiff(tmp_path):
    """The real LROC NAC orthoimage of the Tranquillitatis pit (0.5 m/px, 8.33 N 33.22 E) as a
    GeoTIFF in the Moon's equirectangular CRS: the same ranking as the same pixels as a PNG with
    a sidecar, and every place at the pit's latitude and longitude. (How well the model, trained
    on the procedural Moon, finds places on real texture is issue 13's section 2, not a test.)"""
    from planet_nn.runtime.localise import localise

    ortho = next((REALDATA / "lroc_tranquillitatis_pit").glob("*50CM*.png"))
    image = cv2.imread(str(ortho), cv2.IMREAD_GRAYSCALE)[:400, :400]
    x0, y0 = R_MOON * math.radians(33.22), R_MOON * math.radians(8.33)
    write_tif(tmp_path / "pit.tif", image, transform=from_origin(x0, y0, 0.5, 0.5))
    cv2.imwrite(str(tmp_path / "q.png"), image[100:200, 200:300])  # the window centred at (250, 150) px
    out = localise(MODEL, tmp_path / "pit.tif", tmp_path / "q.png", step_m=5.0, out_dir=tmp_path / "o", top=5)
    cv2.imwrite(str(tmp_path / "p.png"), image)
    MapGeo(x0, y0, 0.5, 400, 400).save(tmp_path / "p.json")
    png = localise(MODEL, tmp_path / "p.png", tmp_path / "q.png", step_m=5.0, out_dir=tmp_path / "o2", top=5)
    assert [(t["x_m"], t["y_m"]) for t in out["top"]] == [(t["x_m"], t["y_m"]) for t in png["top"]]
    np.testing.assert_allclose([t["score"] for t in out["top"]], [t["score"] for t in png["top"]], atol=1e-5)
    assert all(abs(t["lat_deg"] - 8.33) < 0.01 and abs(t["lon_deg"] - 33.22) < 0.01 for t in out["top"])


def test_index_build_and_query_on_a_geotiff_skip_nodata(tmp_path, capsys):
    from planet_nn.cli import main

    data = smooth(200, seed=5)
    data[data == 0] = 1
    data[:, 130:] = 0  # as in the localise test: 2 of 11 columns of windows are mostly no-data
    write_tif(tmp_path / "m.tif", data, nodata=0)
    build = ["index", "build", "--map", tmp_path / "m.tif", "--scorer", "ncc", "--input-px", 32]
    assert main([str(a) for a in [*build, "--step-m", 5, "--quiet", "--out", tmp_path / "i.npz"]]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["skipped_nodata"] == 22 and summary["candidates"] == summary["total"] == 99
    query = cv2.resize(data[40:140, 30:130], (32, 32), interpolation=cv2.INTER_AREA)
    cv2.imwrite(str(tmp_path / "q.png"), query)
    ask = ["index", "query", "--map", tmp_path / "m.tif", "--scorer", "ncc", "--index", tmp_path / "i.npz"]
    assert main([str(a) for a in [*ask, "--query", tmp_path / "q.png", "--top", 1]]) == 0
    ((x, y, _),) = json.loads(capsys.readouterr().out.splitlines()[-1])["top"]
    assert (x, y) == (1040.0, 1955.0)  # the query's own window: columns 30..130, rows 40..140


def test_turned_windows_read_by_tiles_are_the_turned_windows_of_the_whole_map(tmp_path):
    """Heading alignment on a GeoTIFF read by tiles: each turned window, read as one box, is
    the in-memory turned window (inside the map), and its no-data fraction the turned mask's."""
    from planet_nn.search.grid import crop_windows, window_pixels
    from planet_nn.search.sun_rotation import (
        turned_crops,
        turned_raster_crops,
        window_turn,
        windows_beyond_map,
    )

    rng = np.random.default_rng(3)
    data = smooth(200, seed=4)
    data[data == 0] = 1
    holes = rng.random((200, 200)) < 0.2
    data[holes] = 0
    path = write_tif(tmp_path / "m.tif", data, nodata=0)
    image = np.where(holes, 0, data).astype(np.float32) / 255.0
    with GeoRaster(path) as r:
        grid = make_grid(r.geo, 25.0, 10.0)  # 50 px windows edge to edge of the map and inside
        ids = np.arange(len(grid))
        flat, flat_nodata = turned_raster_crops(r, grid, ids, 0.0)
        quarter, _ = turned_raster_crops(r, grid, ids, 90.0)
        turned, nodata = turned_raster_crops(r, grid, ids, 30.0)
    plain = crop_windows(image, grid, ids)
    np.testing.assert_allclose(flat, plain, atol=1e-6)  # no turn: the plain crops
    np.testing.assert_allclose(quarter, np.rot90(plain, 1, axes=(1, 2)), atol=1e-6)
    np.testing.assert_allclose(
        flat_nodata, crop_windows(holes.astype(np.float32), grid, ids).mean(axis=(1, 2)), atol=1e-6
    )
    inside = np.array(
        [windows_beyond_map(make_grid(grid.geo, 25.0, 10.0, _square(grid, k)), 30.0) == 0 for k in ids]
    )
    assert 0 < inside.sum() < len(ids)  # some windows reach beyond the map when turned, some do not
    np.testing.assert_allclose(turned[inside], turned_crops(image, grid, ids[inside], 30.0), atol=1e-5)
    i0, j0, n = window_pixels(grid)  # the no-data mask turned about the same centres, nearest
    valid = (~holes).astype(np.float32)
    c = (n - 1) / 2
    turn_of = [window_turn((i0[k] + c, j0[k] + c), n, 30.0) for k in ids[inside]]
    seen = [cv2.warpAffine(valid, m, (n, n), flags=cv2.INTER_NEAREST) for m in turn_of]
    np.testing.assert_allclose(nodata[inside], 1.0 - np.array([m.mean() for m in seen]), atol=1e-6)
    assert (nodata[~inside] > nodata[inside].mean()).all()  # beyond the map counts as no-data
    # localise's map side turned alike: the scan's kept windows, each read turned
    from planet_nn.runtime.map_input import map_candidates
    from planet_nn.search.grid import model_inputs

    maps = map_candidates(path, None, 25.0, 10.0, (32, 32), progress=False)
    try:
        turned_maps = maps.turned(30.0, (32, 32))
        got = turned_maps.windows(np.arange(len(maps.xy_m)))
        assert turned_maps.grid["turn_deg"] == 30.0 and "turn_deg" not in maps.grid
    finally:
        maps.close()
    np.testing.assert_allclose(got, model_inputs(turned[maps.kept], (32, 32)), atol=1e-6)


def _square(grid, k):
    """The region of candidate ``k``'s own window (a grid of that one window)."""
    x, y = grid.xy_m[k]
    h = grid.window_m / 2
    return (x - h, y - h, x + h, y + h)
