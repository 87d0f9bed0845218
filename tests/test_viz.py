"""Figures: each is a readable PNG with the expected size, written atomically."""

import cv2
import numpy as np

from planet_nn.viz import plot_best_n, plot_heatmap, plot_topn_overlay


def read(path):
    img = cv2.imread(str(path))
    assert img is not None, path
    return img


def test_best_n_figure(tmp_path):
    curve = {
        "distances_m": [0.0, 5.0, 10.0],
        "best_n_mean": [None, 40.0, 10.0],
        "best_n_std": [None, 5.0, 2.0],
    }
    panels = [
        {
            "title": "sub",
            "region_length_m": 300.0,
            "n_candidates": 2601,
            "curves": {"model": curve, "sad": curve},
        },
        {"title": "zone", "region_length_m": 1050.0, "n_candidates": 40401, "curves": {"random": curve}},
    ]
    img = read(plot_best_n(panels, tmp_path / "b.png"))
    assert img.shape[0] > img.shape[1] > 400  # two stacked panels
    assert img.std() > 10  # not blank
    assert not list(tmp_path.glob(".*tmp"))  # no temporary file left


def test_overlay_and_heatmap(tmp_path):
    rng = np.random.default_rng(0)
    map_image = (rng.random((120, 120)) * 255).astype(np.uint8)
    item = {
        "query": map_image[:50, :50],
        "truth_crop": map_image[:50, :50],
        "truth_xy_m": (25.0, 95.0),
        "top_xy_m": np.array([[25.0, 95.0], [60.0, 60.0]]),
        "label": 7,
    }
    img = read(plot_topn_overlay([item, item], map_image, (0.0, 120.0, 0.0, 120.0), 50.0, tmp_path / "o.png"))
    assert img.shape[1] > img.shape[0] > 300 and img.std() > 10
    smap = rng.random((5, 7))
    img = read(
        plot_heatmap(smap, np.arange(7) * 5.0, 100.0 - np.arange(5) * 5.0, tmp_path / "h.png", (10.0, 90.0))
    )
    assert img.shape[0] > 200 and img.std() > 10
