"""The v1 candidate file, numpy only: twin-world views pre-rendered at known places.

v1 (``MatchOffsetNet``) compares the rover's 4 views with 4 views rendered at a candidate
place in the twin world. The renderer is torch code that stays on the ground, so the
candidates travel to the rover pre-rendered (thesis 4.4.1.4: "a dataset of uniformly
distributed locations should be rendered beforehand"). Written by ``planet-nn candidates``
(:mod:`planet_nn.search.candidates`, a uniform grid over a dataset zone) and by the v1 demo;
read by the evaluation (:func:`load_candidates`) and by the rover runtime
(:func:`read_candidates`, which also checks the file against the model and the rover's
heading). One uncompressed ``.npz`` of format ``planet_nn.candidates/1``:

- ``views``: (N, 4, H, W) uint8, front, right, rear, left, at the model's input size;
- ``xy_m``: (N, 2) float64 candidate positions (x east, y north), metres (``planet-nn
  candidates``: row-major from the region's north-west corner, ``meta["grid"]`` rows x cols);
- ``meta``: 0-d str, JSON: ``format``, ``yaw_deg`` (the heading the views were rendered at:
  the first view's azimuth, degrees clockwise from north), ``input_hw`` [H, W],
  ``view_order``, and what the writer knows (``dataset``, ``zone``, ``step_m``,
  ``region_m`` [x0, y0, x1, y1], ``grid``, ``twin_sha256``: the fingerprint of the zone's
  twin files and render settings);
- ``yaw_deg``: (N,) float64, optional: one heading per candidate, for a file rendered at
  several headings (it wins over ``meta["yaw_deg"]``).

Files are written atomically; a corrupt, foreign or unusable file is one line of error.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.base.sun import azimuth_gap_deg
from planet_nn.errors import DataError, InputError
from planet_nn.fileio import write_bytes_atomic

CANDIDATE_FORMAT = FORMAT = "planet_nn.candidates/1"
KEYS = ("views", "xy_m", "meta")
VIEW_ORDER = ("front", "right", "rear", "left")
HEADING_TOL_DEG = 2.0  # candidates within this of the rover's heading are searched


@dataclass
class Candidates:
    """The candidates of one file that the search uses (those at the rover's heading)."""

    views: np.ndarray  # (N, 4, H, W) uint8 (or float in [0, 1])
    xy_m: np.ndarray  # (N, 2) float64
    yaw_deg: float  # the heading they were rendered at
    heading_source: str  # "checked against --yaw-deg" or "taken from the file"
    meta: dict[str, Any] = field(default_factory=dict)
    total: int = 0  # candidates in the file, all headings


def write_candidates(
    path: str | Path, views: np.ndarray, xy_m: np.ndarray, yaw_deg: float | np.ndarray, **meta: Any
) -> Path:
    """Write a candidate file atomically; ``meta`` goes into its JSON (zone, step_m, sun, ...)."""
    views = np.ascontiguousarray(views)
    xy = np.asarray(xy_m, np.float64).reshape(-1, 2)
    if views.ndim != 4 or views.shape[1] != len(VIEW_ORDER) or len(views) != len(xy):
        raise InputError(f"candidate views {views.shape} and xy_m {xy.shape} are not (N, 4, H, W), (N, 2)")
    yaw = np.broadcast_to(np.asarray(yaw_deg, np.float64), (len(xy),)).copy()
    one = len(np.unique(yaw)) == 1
    info = {
        **meta,
        "format": CANDIDATE_FORMAT,
        "view_order": list(VIEW_ORDER),
        "input_hw": list(views.shape[2:]),
        "yaw_deg": float(yaw[0]) if one else None,  # several headings: the yaw_deg array
    }
    buf = io.BytesIO()
    arrays = {"views": views, "xy_m": xy, "meta": np.array(json.dumps(info, sort_keys=True, default=str))}
    np.savez(buf, **arrays, **({} if one else {"yaw_deg": yaw}))
    return write_bytes_atomic(Path(path), buf.getvalue())


def read_candidates(
    path: str | Path,
    size_hw: tuple[int, int],
    rover_yaw_deg: float | None = None,
    tol_deg: float = HEADING_TOL_DEG,
    model_name: str = "the model",
) -> Candidates:
    """The candidates of ``path`` at the rover's heading, checked against the model input.

    ``rover_yaw_deg`` None: the file must hold one heading, which is then assumed to be the
    rover's (recorded in ``heading_source``). InputError / DataError with one line otherwise.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"candidate file {path} does not exist; give an .npz with views, xy_m and meta")
    views, xy, meta, yaw = _open(path)
    if not isinstance(meta, dict):
        raise DataError(f"candidate file {path}: its meta is not a JSON object")
    if meta.get("format", CANDIDATE_FORMAT) != CANDIDATE_FORMAT:
        raise DataError(
            f"candidate file {path} has format {meta['format']!r}; this runtime reads {CANDIDATE_FORMAT}"
        )
    if yaw is None and meta.get("yaw_deg") is not None:
        yaw = np.full(len(xy), float(meta["yaw_deg"]))
    if yaw is None:
        raise DataError(
            f"candidate file {path} gives no heading (yaw_deg in its meta or as an array), so nothing "
            "says its views look the way the rover's do; re-render it"
        )
    n = len(views) if views.ndim else 0
    if views.ndim != 4 or views.shape[1] != 4 or xy.shape != (n, 2) or yaw.shape != (n,):
        raise DataError(
            f"candidate file {path}: views {views.shape}, xy_m {xy.shape}, yaw_deg {yaw.shape} do not "
            "make N candidates of 4 views (N, 4, H, W), (N, 2), (N,)"
        )
    if n == 0:
        raise InputError(f"candidate file {path} holds no candidates")
    if "input_hw" in meta and list(meta["input_hw"]) != list(views.shape[2:]):
        raise DataError(f"candidate file {path}: meta input_hw {meta['input_hw']} but views {views.shape}")
    if views.shape[2:] != tuple(size_hw):
        h, w = views.shape[2:]
        raise InputError(
            f"candidate file {path} holds {w} x {h} px views but {model_name} takes {size_hw[1]} x "
            f"{size_hw[0]} px: render the candidates at the model's input size"
        )
    if not (np.isfinite(xy).all() and np.isfinite(yaw).all()):
        raise DataError(f"candidate file {path} holds NaN or infinite places or headings")
    headings = np.unique(np.round(yaw % 360.0, 3))
    if rover_yaw_deg is None:
        if len(headings) > 1:
            raise InputError(
                f"candidate file {path} holds candidates at {len(headings)} headings "
                f"({_degrees(headings)}); give the rover's heading with --yaw-deg"
            )
        heading, source, keep = float(headings[0]), "taken from the file", np.ones(n, bool)
    else:
        keep = azimuth_gap_deg(yaw, rover_yaw_deg) <= tol_deg
        if not keep.any():
            raise InputError(
                f"candidate file {path} was rendered at heading {_degrees(headings)}; the rover heads "
                f"{rover_yaw_deg % 360.0:g} deg (--yaw-deg): render candidates at the rover's heading "
                f"(within {tol_deg:g} deg)"
            )
        heading, source = float(rover_yaw_deg % 360.0), "checked against --yaw-deg"
    return Candidates(views[keep], np.asarray(xy[keep], np.float64), heading, source, meta, n)


def _degrees(values: np.ndarray) -> str:
    shown = ", ".join(f"{v:g}" for v in values[:6])
    return shown + (", ..." if len(values) > 6 else "") + " deg"


def _open(path: Path) -> tuple[np.ndarray, np.ndarray, Any, np.ndarray | None]:
    """(views, xy_m, meta, per-candidate yaw_deg or None) of a candidate file, unchecked."""
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in ("views", "xy_m") if k not in z.files]
            if missing:
                raise DataError(
                    f"candidate file {path} lacks {', '.join(missing)}; it needs views (N, 4, H, W), "
                    f"xy_m (N, 2) and meta ({CANDIDATE_FORMAT}): re-render it ('planet-nn candidates')"
                )
            meta = json.loads(str(z["meta"])) if "meta" in z.files else {}
            return z["views"], z["xy_m"], meta, (z["yaw_deg"] if "yaw_deg" in z.files else None)
    except FileNotFoundError:
        raise DataError(
            f"candidate file {path} does not exist; write it with 'planet-nn candidates'"
        ) from None
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise DataError(
            f"candidate file {path} is corrupt ({type(exc).__name__}); delete it and rerun"
        ) from None


@dataclasses.dataclass
class CandidateViews:
    """Pre-rendered twin-world candidates (or one part of them), as ``planet-nn candidates`` keeps them."""

    views: np.ndarray  # (N, 4, H, W) uint8
    xy_m: np.ndarray  # (N, 2) float64 metres, x east, y north
    meta: dict[str, Any]  # see the module docstring; holds yaw_deg

    def __len__(self) -> int:
        return len(self.xy_m)


def save_candidates(path: str | os.PathLike, cands: CandidateViews) -> Path:
    """Write ``cands`` with :func:`write_candidates` (its heading is ``meta["yaw_deg"]``)."""
    meta = {k: v for k, v in cands.meta.items() if k not in ("format", "view_order", "input_hw", "yaw_deg")}
    views = np.ascontiguousarray(cands.views, np.uint8)
    return write_candidates(path, views, cands.xy_m, cands.meta["yaw_deg"], **meta)


def load_candidates(path: str | os.PathLike) -> CandidateViews:
    """Read a whole candidate file of one heading; a missing, corrupt or inconsistent one is a DataError."""
    path = Path(path)
    views, xy, meta, _ = _open(path)
    if (
        views.dtype != np.uint8
        or views.ndim != 4
        or views.shape[1] != 4
        or xy.shape != (len(views), 2)
        or not isinstance(meta, dict)
        or meta.get("format") != FORMAT
        or meta.get("yaw_deg") is None
    ):
        raise DataError(
            f"{path}: views {views.shape} {views.dtype} / xy_m {xy.shape} / meta format "
            f"{meta.get('format') if isinstance(meta, dict) else meta!r} "
            f"are not a {FORMAT} file of one heading"
        )
    return CandidateViews(views=views, xy_m=np.asarray(xy, np.float64), meta=meta)
