"""The map index on disk, numpy only, shared by the torch searches and ``planet_nn.runtime``:

- ``proj``: (N, P) float32 projected map vectors, candidates in grid row-major order;
- ``xy_m``: (N, 2) float64 candidate centres (x east, y north), metres;
- ``fingerprint``: str, sha256 of what the index was built from;
- ``meta``: str, JSON (grid, input shape, model, map).

The fingerprint is the builder's: the runtime's hashes the ONNX graphs, the torch search's
the weights, so both write the same format but never accept each other's files.
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from planet_nn.errors import DataError
from planet_nn.fileio import atomic_open

KEYS = ("proj", "xy_m", "fingerprint", "meta")


def save_index_npz(
    path: str | os.PathLike, proj: np.ndarray, xy_m: np.ndarray, fingerprint: str, meta: dict[str, Any]
) -> Path:
    """Write the index atomically (uncompressed npz)."""
    path = Path(path)
    with atomic_open(path, "wb") as f:
        np.savez(
            f,
            proj=np.asarray(proj, np.float32),
            xy_m=np.asarray(xy_m, np.float64),
            fingerprint=np.array(fingerprint),
            meta=np.array(json.dumps(meta, sort_keys=True)),
        )
    return path


def load_index_npz(
    path: str | os.PathLike, expected_fingerprint: str | None = None
) -> tuple[np.ndarray, np.ndarray, str, dict[str, Any]]:
    """(proj, xy_m, fingerprint, meta) of an index file; corrupt, foreign or stale files are DataErrors."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in KEYS if k not in z.files]
            if missing:
                raise DataError(f"{path} is not a map index (missing {missing}); delete it and rebuild")
            proj, xy = z["proj"], z["xy_m"]
            fingerprint, meta = str(z["fingerprint"]), json.loads(str(z["meta"]))
    except DataError:
        raise
    except FileNotFoundError:
        raise DataError(f"map index {path} does not exist; build it first") from None
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile) as exc:
        raise DataError(
            f"map index {path} is corrupt ({type(exc).__name__}: {exc}); delete it and rebuild"
        ) from None
    if (
        proj.ndim != 2
        or proj.dtype != np.float32
        or xy.shape != (len(proj), 2)
        or not np.isfinite(proj).all()
    ):
        raise DataError(f"map index {path} has inconsistent or non-finite arrays; delete it and rebuild")
    if expected_fingerprint is not None and fingerprint != expected_fingerprint:
        raise DataError(
            f"map index {path} was built from another model, map or grid "
            f"(fingerprint {fingerprint[:12]} != {expected_fingerprint[:12]}); delete it or build "
            "into another folder"
        )
    return proj, xy, fingerprint, meta
