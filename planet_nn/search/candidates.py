"""Pre-rendered v1 candidates: twin-world views on a uniform grid over a dataset zone.

Thesis 4.4.1.4: "a dataset of uniformly distributed locations should be rendered
beforehand". :func:`ensure_candidates` renders the rig's 4 views every ``step_m`` over the
region where the zone's rover locations lie (the zone less the dataset's
``location_margin_m``), at the dataset's fixed heading, with the
:class:`~planet_nn.data.twin_views.TwinViewRenderer` at the model input size, and writes
the candidate file (:mod:`planet_nn.search.candidates_file`). It renders in parts of
``part_size`` candidates (``OUT.parts/part_<k>.npz``), so an interrupted run continues
where it stopped; the parts are joined and removed at the end.

:func:`candidate_index` adds a model's map side: ``project_map(encode_map(views))`` of every
candidate, stored as a map index (``planet_nn.search.index``) beside the candidate file as
``<stem>_index_<fingerprint>.npz``, fingerprinted by the model and the views; a query then
costs one query-tower forward and a matrix product.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.base.sun import azimuth_gap_deg
from planet_nn.data.twin_views import twin_fingerprint
from planet_nn.errors import DataError, InputError
from planet_nn.search.candidates_file import (
    FORMAT,
    VIEW_ORDER,
    CandidateViews,
    load_candidates,
    save_candidates,
)

Region = tuple[float, float, float, float]  # (x_min, y_min, x_max, y_max) metres
SPEC_KEYS = ("zone", "step_m", "region_m", "yaw_deg", "input_hw", "twin_sha256")  # what the views depend on


# ----------------------------------------------------------------------------- the dataset


def dataset_margins(root: str | Path) -> tuple[float, float]:
    """(orbital_margin_m, location_margin_m) of a dataset's ``config.yaml`` (0 where absent)."""
    import yaml

    path = Path(root) / "config.yaml"
    data = (yaml.safe_load(path.read_text()) if path.is_file() else {}) or {}
    return float(data.get("orbital_margin_m", 0.0)), float(data.get("location_margin_m", 0.0))


def location_area(root: str | Path, zone: str) -> Region:
    """Where the zone's rover locations lie: its orbital map's bounds less both margins."""
    from planet_nn.base.mapgeo import MapGeo

    sidecar = Path(root) / "zones" / f"{zone}_orbital.json"
    if not sidecar.is_file():
        raise DataError(f"{sidecar} does not exist; is {root} a dataset with a zone {zone!r}?")
    m = sum(dataset_margins(root))
    x0, y0, x1, y1 = MapGeo.load(sidecar).bounds
    return (x0 + m, y0 + m, x1 - m, y1 - m)


def zone_headings_deg(root: str | Path, zone: str) -> np.ndarray:
    """(L,) every location's heading in degrees, read from the zone's shards (yaw only)."""
    from planet_nn.data.shards import read_manifests, zone_entries

    entries = zone_entries(read_manifests(root), zone)
    if not entries:
        raise DataError(f"dataset {root} holds no shard of zone {zone!r}")
    yaw = []
    for e in entries:
        try:
            with np.load(Path(root) / e["path"], allow_pickle=False) as z:
                yaw.append(z["yaw_rad"])
        except (OSError, KeyError, ValueError) as exc:
            raise DataError(f"shard {e['path']} of {root} is unreadable ({type(exc).__name__})") from None
    return np.degrees(np.concatenate(yaw))


def fixed_heading_deg(headings_deg: np.ndarray, where: str) -> float:
    """The one heading all locations share; an InputError when they differ (random yaw).

    v1 compares the rover's views with twin views looking the same way, so the candidates
    are rendered at the rover's known heading; one file serves one heading.
    """
    h = np.mod(np.asarray(headings_deg, np.float64), 360.0)
    spread = azimuth_gap_deg(h, h[0]).max() if len(h) else 0.0
    if spread > 1e-6:
        raise InputError(
            f"{where}: the rover headings vary (by up to {spread:.1f} deg), but one candidate file is "
            "rendered at one heading; use a dataset with a fixed heading (random_yaw: false) "
            "or give --yaw-deg"
        )
    return float(h[0]) if len(h) else 0.0


# ----------------------------------------------------------------------------- the grid


def candidate_grid(region: Region, step_m: float) -> tuple[np.ndarray, int, int]:
    """((N, 2) centres of the ``step_m`` cells tiling ``region``, row-major from the
    north-west, rows, cols): the hybrid search's first-pass grid."""
    from planet_nn.search.grid import centre_axes, row_major

    x_m, y_m = centre_axes(region, step_m, step_m)  # as hybrid.uniform_candidates
    return row_major(x_m, y_m), len(y_m), len(x_m)


def candidate_spec(
    root: str | Path,
    zone: str,
    step_m: float,
    input_hw: tuple[int, int],
    region: Region | None = None,
    yaw_deg: float | None = None,
) -> dict[str, Any]:
    """The meta of the candidate file these arguments describe (checked, before any rendering)."""
    if not step_m > 0 or not math.isfinite(step_m):
        raise InputError(f"--step-m must be a positive number of metres (e.g. 5), got {step_m:g}")
    h, w = (int(v) for v in input_hw)
    if h < 16 or w < 16:
        raise InputError(f"--input-hw must be at least 16 x 16 px, got {h} x {w}")
    root = Path(root)
    area = location_area(root, zone)
    region = area if region is None else tuple(float(v) for v in region)
    x0, y0, x1, y1 = region
    if not all(math.isfinite(v) for v in region) or x1 - x0 < step_m or y1 - y0 < step_m:
        raise InputError(
            f"--region {list(region)} holds no {step_m:g} m cell; give x0 y0 x1 y1 with x0 < x1, y0 < y1"
        )
    if yaw_deg is None:
        yaw_deg = fixed_heading_deg(zone_headings_deg(root, zone), f"{root} zone {zone}")
    elif not math.isfinite(yaw_deg):
        raise InputError(f"--yaw-deg must be a finite number of degrees, got {yaw_deg}")
    _, rows, cols = candidate_grid(region, step_m)
    return {
        "format": FORMAT,
        "dataset": str(root),
        "zone": zone,
        "step_m": float(step_m),
        "region_m": [float(v) for v in region],
        "location_area_m": [float(v) for v in area],
        "yaw_deg": float(yaw_deg) % 360.0,
        "input_hw": [h, w],
        "view_order": list(VIEW_ORDER),
        "grid": {"rows": rows, "cols": cols},
        "twin_sha256": twin_fingerprint(root, zone),
    }


def spec_differences(
    meta: dict[str, Any], spec: dict[str, Any], keys: tuple[str, ...] = SPEC_KEYS
) -> list[str]:
    """The ``keys`` in which a file's meta differs from ``spec`` ("twin_sha256", ...)."""
    return [k for k in keys if meta.get(k) != spec.get(k)]


def _refuse(path: Path, what: str, diff: list[str], meta: dict, spec: dict) -> None:
    shown = ", ".join(
        "the zone's twin files (twin_sha256)" if k == "twin_sha256" else f"{k} {meta.get(k)} != {spec.get(k)}"
        for k in diff
    )
    raise DataError(f"{path} holds {what} of other candidates ({shown}); delete it or choose another --out")


# ----------------------------------------------------------------------------- rendering


def parts_dir(path: Path) -> Path:
    """Where the resumable parts of the candidate file ``path`` are kept while it renders."""
    return path.with_name(path.name + ".parts")


def ensure_candidates(
    path: str | Path,
    spec: dict[str, Any],
    part_size: int = 64,
    progress: bool = True,
    keys: tuple[str, ...] = SPEC_KEYS,
) -> tuple[CandidateViews, bool]:
    """(the candidate file at ``path``, rendered now?): read when it matches ``spec`` in
    ``keys``, refused when it holds other candidates, else rendered part by part (resuming
    the parts on disk)."""
    path = Path(path)
    if path.exists():
        cands = load_candidates(path)
        diff = spec_differences(cands.meta, spec, keys)
        if diff:
            _refuse(path, "the views", diff, cands.meta, spec)
        return cands, False
    if part_size < 1:
        raise InputError(f"--part-size must be >= 1, got {part_size}")
    xy, _, _ = candidate_grid(tuple(spec["region_m"]), spec["step_m"])
    folder = parts_dir(path)
    starts = range(0, len(xy), part_size)
    renderer = None
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(xy), desc=f"candidates {spec['zone']}", unit="cand")
    views = []
    for k, s in enumerate(starts):
        part = folder / f"part_{k:05d}.npz"
        rows = slice(s, min(s + part_size, len(xy)))
        if part.is_file():
            got = load_candidates(part)
            diff = spec_differences(got.meta, spec)
            if diff or got.meta.get("rows") != [rows.start, rows.stop]:
                _refuse(folder, "parts", diff or ["rows"], got.meta, spec)
        else:
            if renderer is None:
                from planet_nn.data.twin_views import TwinViewRenderer

                renderer = TwinViewRenderer(spec["dataset"], spec["zone"], tuple(spec["input_hw"]))
                _check_inside(xy, renderer.bounds, spec)
            rendered = renderer.render(xy[rows], math.radians(spec["yaw_deg"]))
            got = CandidateViews(rendered, xy[rows], {**spec, "rows": [rows.start, rows.stop]})
            save_candidates(part, got)
        views.append(got.views)
        if bar is not None:
            bar.update(rows.stop - rows.start)
    if bar is not None:
        bar.close()
    cands = CandidateViews(np.concatenate(views), xy, dict(spec))
    save_candidates(path, cands)
    shutil.rmtree(folder, ignore_errors=True)
    return cands, True


def _check_inside(xy: np.ndarray, bounds: Region, spec: dict[str, Any]) -> None:
    x0, y0, x1, y1 = bounds
    if xy[:, 0].min() < x0 or xy[:, 1].min() < y0 or xy[:, 0].max() > x1 or xy[:, 1].max() > y1:
        raise InputError(
            f"--region {spec['region_m']} reaches beyond the zone's twin world {list(bounds)}; "
            "give a region inside it"
        )


# ----------------------------------------------------------------------------- the model's map side


def candidate_index(
    scorer: Any, cands: CandidateViews, path: str | Path, batch_size: int = 32, progress: bool = True
):
    """The map index of a torch-API scorer over ``cands`` (built and saved beside the candidate
    file ``path`` if absent): (MapIndex, index path, built now?)."""
    import torch

    from planet_nn.base.pixels import to_unit_float
    from planet_nn.search.index import image_index_fingerprint, load_or_build
    from planet_nn.search.torch_index import build_index, scorer_hash

    h, w = cands.meta["input_hw"]
    shape = (4, int(h), int(w))
    spec = {k: cands.meta.get(k) for k in SPEC_KEYS}
    fp = image_index_fingerprint(scorer_hash(scorer), cands.views, spec, shape)
    path = Path(path)
    index_path = path.with_name(f"{path.stem}_index_{fp[:16]}.npz")

    def candidates(idx: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(to_unit_float(cands.views[idx], f"the candidate views of {path}"))

    def build():
        meta = {"candidates": str(path), "grid": cands.meta.get("grid"), **spec}
        return build_index(scorer, candidates, cands.xy_m, fp, meta, batch_size=batch_size, progress=progress)

    index, built = load_or_build(index_path, fp, build)
    return index, index_path, built
