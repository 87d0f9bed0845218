"""The v1 candidate file on disk, numpy only: twin-world views pre-rendered on a uniform grid.

Written by ``planet-nn candidates`` (:mod:`planet_nn.search.candidates`), read by the
evaluation and by the rover runtime (``planet_nn.runtime.localise.read_candidates``, which
needs only ``views`` and ``xy_m``). One uncompressed ``.npz``:

- ``views``: (N, 4, H, W) uint8, the rig's 4 views (front, right, rear, left) rendered in
  the zone's twin world at each candidate, shrunk to the model input (H, W);
- ``xy_m``: (N, 2) float64 candidate positions (x east, y north), metres, row-major from
  the region's north-west corner (``scores.reshape(meta["grid"]["rows"], ...)`` is north up);
- ``meta``: str, JSON: ``dataset``, ``zone``, ``step_m``, ``region_m`` [x0, y0, x1, y1],
  ``yaw_deg``, ``input_hw`` [H, W], ``grid`` {rows, cols}, ``twin_sha256`` (the
  fingerprint of the zone's twin files and render settings) and ``format``.

Files are written atomically; a corrupt or foreign file is a :class:`DataError`.
"""

from __future__ import annotations

import dataclasses
import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.errors import DataError
from planet_nn.fileio import atomic_open

FORMAT = "planet_nn.candidates/1"
KEYS = ("views", "xy_m", "meta")


@dataclasses.dataclass
class CandidateViews:
    """Pre-rendered twin-world candidates (or one part of them)."""

    views: np.ndarray  # (N, 4, H, W) uint8
    xy_m: np.ndarray  # (N, 2) float64 metres, x east, y north
    meta: dict[str, Any]  # see the module docstring

    def __len__(self) -> int:
        return len(self.xy_m)


def save_candidates(path: str | os.PathLike, cands: CandidateViews) -> Path:
    """Write ``cands`` as an uncompressed ``.npz`` atomically."""
    path = Path(path)
    with atomic_open(path, "wb") as f:
        np.savez(
            f,
            views=np.ascontiguousarray(cands.views, np.uint8),
            xy_m=np.asarray(cands.xy_m, np.float64),
            meta=np.array(json.dumps(cands.meta, sort_keys=True)),
        )
    return path


def load_candidates(path: str | os.PathLike) -> CandidateViews:
    """Read a candidate file; a missing, corrupt or inconsistent one is a DataError."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in KEYS if k not in z.files]
            if missing:
                raise DataError(
                    f"{path} is not a candidate file (missing {missing}); "
                    "write it with 'planet-nn candidates'"
                )
            views, xy, meta = z["views"], z["xy_m"], json.loads(str(z["meta"]))
    except DataError:
        raise
    except FileNotFoundError:
        raise DataError(
            f"candidate file {path} does not exist; write it with 'planet-nn candidates'"
        ) from None
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise DataError(
            f"candidate file {path} is corrupt ({type(exc).__name__}); delete it and rerun"
        ) from None
    if (
        views.dtype != np.uint8
        or views.ndim != 4
        or views.shape[1] != 4
        or xy.shape != (len(views), 2)
        or not isinstance(meta, dict)
        or meta.get("format") != FORMAT
    ):
        raise DataError(
            f"{path}: views {views.shape} {views.dtype} / xy_m {xy.shape} / meta format "
            f"{meta.get('format') if isinstance(meta, dict) else meta!r} are not a {FORMAT} file"
        )
    return CandidateViews(views=views, xy_m=np.asarray(xy, np.float64), meta=meta)
