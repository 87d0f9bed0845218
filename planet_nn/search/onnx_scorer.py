"""``OnnxScorer``: the Siamese scoring API on exported ONNX graphs, numpy in and out.

Reads a folder written by ``planet-nn export`` (``model_card.json`` + ``query_tower.onnx``,
``map_tower.onnx``, ``head.onnx``). ``map_tower.onnx`` already ends in the head's map
projection, so ``encode_map`` returns the map-index vectors and ``project_map`` is the
identity: ``project_map(encode_map(x))`` is what a search index stores, as for torch models.

Imports numpy and onnxruntime only (never torch), so it runs on a rover computer; the
torch-side searches use it through ``planet_nn.search.adapters.torch_api``.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import onnxruntime as ort

from planet_nn.errors import DataError, InputError
from planet_nn.fileio import sha256_file

SCORE_CHUNK_ROWS = 2048  # rows per head.onnx call: keeps temporaries in cache (docs/design.md)
CHUNK_FLOATS = 2**21  # and at most this many input floats per call (wide rows: v1 feature maps)
GRAPHS = ("query_tower", "map_tower", "head")
FILES = tuple(f"{name}.onnx" for name in GRAPHS)  # the graph files of an exported model folder


def session_options(threads: int = 0) -> ort.SessionOptions:
    """CPU session options; idle threads do not spin (they would starve numpy work after them)."""
    opts = ort.SessionOptions()
    opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
    if threads > 0:
        opts.intra_op_num_threads = threads
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return opts


def read_model_card(model_dir: Path) -> dict[str, Any]:
    """The folder's ``model_card.json`` with its input and dimension fields checked.

    A DataError when the folder is not an exported model or the card cannot be read.
    """
    path = model_dir / "model_card.json"
    if not path.is_file():
        raise DataError(f"{model_dir} is not an exported model (no model_card.json); run planet-nn export")
    try:
        card = json.loads(path.read_text())
        inp = card["input"]
        int(inp["channels"]), int(inp["height"]), int(inp["width"])
        int(card["query_dim"]), int(card["projected_dim"])
    except (OSError, ValueError, TypeError, KeyError) as exc:
        raise DataError(f"cannot read {path}: {type(exc).__name__}: {exc}") from None
    return card


def graph_path(model_dir: Path, name: str) -> Path:
    """``model_dir/<name>.onnx``; a DataError when it is missing."""
    path = model_dir / f"{name}.onnx"
    if not path.is_file():
        raise DataError(f"{path} is missing; re-export the model with planet-nn export")
    return path


def check_graph_sha(path: Path, card: dict[str, Any]) -> str:
    """The graph's sha256; a DataError when the card records another one."""
    sha = sha256_file(path)
    want = card.get("files", {}).get(path.name, {}).get("sha256")
    if want and sha != want:
        raise DataError(f"{path} does not match the sha256 in model_card.json (corrupt or replaced)")
    return sha


class OnnxScorer:
    """Siamese scorer over an exported model folder; arrays are float32 numpy."""

    def __init__(self, model_dir: str | os.PathLike, threads: int = 0, verify: bool = True) -> None:
        self.model_dir = Path(model_dir)
        self.card: dict[str, Any] = read_model_card(self.model_dir)
        self.sessions: dict[str, ort.InferenceSession] = {}
        self._graph_sha: dict[str, str] = {}  # each graph's sha256, hashed once (the fingerprint's)
        opts = session_options(threads)
        for name in GRAPHS:
            path = graph_path(self.model_dir, name)
            if verify:
                self._graph_sha[name] = check_graph_sha(path, self.card)
            try:
                self.sessions[name] = ort.InferenceSession(
                    str(path), opts, providers=["CPUExecutionProvider"]
                )
            except Exception as exc:  # noqa: BLE001 - onnxruntime raises its own types
                raise DataError(f"onnxruntime cannot load {path}: {exc}") from None
        inp = self.card["input"]
        self.in_channels, self.input_hw = int(inp["channels"]), (int(inp["height"]), int(inp["width"]))
        self.query_dim, self.projected_dim = int(self.card["query_dim"]), int(self.card["projected_dim"])
        self.has_offset = bool(self.card.get("has_offset", False))
        self.window_m = float(self.card.get("window_m", 50.0))

    @property
    def name(self) -> str:
        return str(self.card.get("name", "onnx"))

    def fingerprint(self) -> str:
        """sha256 over the three graphs' bytes (what the scores depend on), each graph hashed
        once: at load when verified, else at the first call."""
        h = hashlib.sha256()
        for name in GRAPHS:
            if name not in self._graph_sha:
                self._graph_sha[name] = sha256_file(self.model_dir / f"{name}.onnx")
            h.update(self._graph_sha[name].encode())
        return h.hexdigest()

    def check_input(self, x: Any, side: str) -> np.ndarray:
        """(B, C, H, W) float32 array, or InputError naming what is wrong."""
        x = np.asarray(x)
        c, (h, w) = self.in_channels, self.input_hw
        if x.ndim != 4 or x.shape[1] != c or x.shape[2:] != (h, w):
            raise InputError(f"{side} image has shape {x.shape}; the model expects (B, {c}, {h}, {w})")
        if not np.issubdtype(x.dtype, np.floating):
            raise InputError(f"{side} image must be float in [0, 1], got dtype {x.dtype}")
        if not np.isfinite(x).all():
            raise InputError(f"{side} image contains NaN or infinite values")
        return np.ascontiguousarray(x, dtype=np.float32)

    def encode_query(self, query: Any) -> np.ndarray:
        """(B, C, H, W) in [0, 1] -> (B, Dq) query features."""
        x = self.check_input(query, "query")
        return self.sessions["query_tower"].run(None, {"query": x})[0]

    def encode_map(self, candidates: Any) -> np.ndarray:
        """(N, C, H, W) in [0, 1] -> (N, P) projected map vectors (projection included)."""
        x = self.check_input(candidates, "map")
        return self.sessions["map_tower"].run(None, {"map": x})[0]

    def project_map(self, f_map: np.ndarray) -> np.ndarray:
        """Identity: ``encode_map`` already returns the (N, P) index vectors."""
        return f_map

    def _head(self, f_query: Any, p_map: Any) -> list[np.ndarray]:
        f_q = np.ascontiguousarray(np.asarray(f_query, np.float32).reshape(1, -1))
        p = np.asarray(p_map, np.float32)
        if f_q.shape[1] != self.query_dim or p.ndim != 2 or p.shape[1] != self.projected_dim:
            raise InputError(
                f"head inputs {f_q.shape}, {p.shape} do not fit the model "
                f"(expects (1, {self.query_dim}) and (N, {self.projected_dim})); rebuild the index"
            )
        rows = max(1, min(SCORE_CHUNK_ROWS, CHUNK_FLOATS // p.shape[1]))
        chunks = [
            self.sessions["head"].run(None, {"f_query": f_q, "p_map": np.ascontiguousarray(p[i : i + rows])})
            for i in range(0, len(p), rows)
        ]
        if not chunks:
            return [np.zeros(0, np.float32), np.zeros((0, 2), np.float32)]
        return [np.concatenate([c[k] for c in chunks]) for k in range(len(chunks[0]))]

    def score_projected(self, f_query: Any, p_map: Any) -> np.ndarray:
        """(1, Dq) or (Dq,) query features, (N, P) candidates -> (N,) scores (higher = match)."""
        return self._head(f_query, p_map)[0]

    def offset_projected(self, f_query: Any, p_map: Any) -> np.ndarray:
        """(1, Dq), (N, P) -> (N, 2) offsets (dx east, dy north) in metres, candidate -> rover."""
        return self.score_and_offset(f_query, p_map)[1]

    def score_and_offset(self, f_query: Any, p_map: Any) -> tuple[np.ndarray, np.ndarray]:
        """(1, Dq), (N, P) -> (N,) scores and (N, 2) offsets in metres from one pass of the head
        (head.onnx computes both: asking for them apart runs it twice)."""
        if not self.has_offset:
            raise InputError(f"model {self.name} predicts no offset; use a matchoffsetnet export")
        scores, offsets = self._head(f_query, p_map)
        return scores, offsets
