"""Classical baselines: SAD, SSD, NCC and random, through the same scorer API and as OpenCV loops.

Two routes compute the same scores (higher is better; distances are negated):

- :class:`ClassicalScorer` implements the Siamese API on flattened images, so any search
  in this room drives it exactly as it drives a learned model (index, sliding, hybrid);
  its "index" holds whole windows, which is fine for small maps only;
- :func:`opencv_scores` is the fast route over a map: a loop of ``cv2.norm`` over the
  candidate windows (docs/design.md: faster than whole-map ``matchTemplate`` for L1/L2) and, for
  NCC, ``cv2.matchTemplate(TM_CCOEFF_NORMED)`` over the whole map (default; measured by
  bench/search.py at ~0.6 s for 40,401 windows against ~39 s for a per-window loop).

:class:`NCCOffsetScorer` is a classical v1 scorer: NCC score plus a (dx, dy) offset from
phase correlation, for hybrid search without a trained model.
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np
import torch

from planet_nn.errors import InputError
from planet_nn.search.grid import CandidateGrid, window_pixels

BASELINES = ("sad", "ssd", "ncc", "random")
Kind = Literal["sad", "ssd", "ncc", "random"]


def _flatten(images: torch.Tensor) -> torch.Tensor:
    if images.dim() != 4:
        raise InputError(f"images must be (B, C, H, W), got shape {tuple(images.shape)}")
    return images.reshape(len(images), -1).float()


def _normalise(v: torch.Tensor) -> torch.Tensor:
    """Zero mean, unit norm per row: then a dot product is Pearson's correlation."""
    v = v - v.mean(dim=1, keepdim=True)
    return v / v.norm(dim=1, keepdim=True).clamp_min(1e-12)


class ClassicalScorer:
    """SAD, SSD, NCC or random scoring with the Siamese API (higher is better)."""

    def __init__(self, kind: Kind, seed: int = 0) -> None:
        if kind not in BASELINES:
            raise InputError(f"unknown baseline {kind!r}; choose from {list(BASELINES)}")
        self.kind, self.seed = kind, seed
        self._generator = torch.Generator().manual_seed(seed)

    def fingerprint(self) -> str:
        return f"{self.kind}:{self.seed}"

    def encode_query(self, query: torch.Tensor) -> torch.Tensor:
        """(B, C, H, W) -> (B, C*H*W)."""
        v = _flatten(query)
        return _normalise(v) if self.kind == "ncc" else v

    def encode_map(self, candidates: torch.Tensor) -> torch.Tensor:
        """(N, C, H, W) -> (N, C*H*W)."""
        return self.encode_query(candidates)

    def project_map(self, f_map: torch.Tensor) -> torch.Tensor:
        """Identity: the classical index stores the (normalised) windows themselves."""
        return f_map

    def score_projected(self, f_query: torch.Tensor, p_map: torch.Tensor) -> torch.Tensor:
        """(1, D) or (D,), (N, D) -> (N,) scores."""
        q = f_query.reshape(1, -1)
        if self.kind == "sad":
            return -(p_map - q).abs().sum(dim=1)
        if self.kind == "ssd":
            return -((p_map - q) ** 2).sum(dim=1)
        if self.kind == "ncc":
            return p_map @ q[0]
        return torch.rand(len(p_map), generator=self._generator)


def resize_query(query: np.ndarray, side_px: int) -> np.ndarray:
    """(h, w) grey query -> (side_px, side_px), same dtype as the map (anti-aliased)."""
    if query.ndim != 2:
        raise InputError(f"query must be one grey (H, W) image, got shape {query.shape}")
    if query.shape == (side_px, side_px):
        return query
    shrink = query.shape[0] > side_px
    return cv2.resize(query, (side_px, side_px), interpolation=cv2.INTER_AREA if shrink else cv2.INTER_LINEAR)


def opencv_scores(
    kind: Kind,
    query: np.ndarray,
    map_image: np.ndarray,
    grid: CandidateGrid,
    seed: int = 0,
    ncc_route: Literal["window", "map"] = "map",
) -> np.ndarray:
    """(N,) float32 scores of one grey query against every window of ``grid`` on ``map_image``.

    ``query`` (h, w) is resized once to the window's native size; the map (H, W) must be
    uint8 or float32 (uint8 is fastest).
    """
    if kind not in BASELINES:
        raise InputError(f"unknown baseline {kind!r}; choose from {list(BASELINES)}")
    if map_image.shape != (grid.geo.height_px, grid.geo.width_px):
        raise InputError(
            f"map image is {map_image.shape}, its georeference {grid.geo.height_px}x{grid.geo.width_px}"
        )
    n_cand = len(grid)
    if kind == "random":
        return np.random.default_rng(seed).random(n_cand).astype(np.float32)
    i0, j0, n = window_pixels(grid)
    q = resize_query(np.asarray(query).astype(map_image.dtype, copy=False), n)
    out = np.empty(n_cand, np.float64)
    if kind == "ncc" and ncc_route == "map":
        dense = cv2.matchTemplate(map_image, q, cv2.TM_CCOEFF_NORMED)  # (H-n+1, W-n+1)
        out[:] = dense[i0, j0]
    elif kind == "ncc":
        for k in range(n_cand):
            win = map_image[i0[k] : i0[k] + n, j0[k] : j0[k] + n]
            out[k] = cv2.matchTemplate(win, q, cv2.TM_CCOEFF_NORMED)[0, 0]
    else:
        norm = cv2.NORM_L1 if kind == "sad" else cv2.NORM_L2SQR
        for k in range(n_cand):
            out[k] = -cv2.norm(map_image[i0[k] : i0[k] + n, j0[k] : j0[k] + n], q, norm)
    # A flat window or query has no correlation: rank it last instead of NaN.
    return np.nan_to_num(out, nan=-1.0, posinf=-1.0, neginf=-1.0).astype(np.float32)


class NCCOffsetScorer(ClassicalScorer):
    """Classical v1 scorer: NCC score, and the offset candidate -> query by phase correlation.

    Images are (B, C, H, W) top-down squares at ``res_m`` metres per pixel, north up; the
    offset is taken on the channel mean.
    """

    def __init__(self, res_m: float, image_hw: tuple[int, int]) -> None:
        super().__init__("ncc")
        if not res_m > 0:
            raise InputError(f"res_m must be positive, got {res_m}")
        self.res_m, self.image_hw = float(res_m), tuple(image_hw)
        self._window = cv2.createHanningWindow((image_hw[1], image_hw[0]), cv2.CV_64F)

    def fingerprint(self) -> str:
        return f"ncc-offset:{self.res_m}:{self.image_hw}"

    def encode_query(self, query: torch.Tensor) -> torch.Tensor:
        """(B, C, H, W) -> (B, C*H*W) raw pixels (normalised when scoring)."""
        return _flatten(query)

    def score_projected(self, f_query: torch.Tensor, p_map: torch.Tensor) -> torch.Tensor:
        return _normalise(p_map) @ _normalise(f_query.reshape(1, -1))[0]

    def _mean_image(self, v: torch.Tensor) -> np.ndarray:
        h, w = self.image_hw
        return v.reshape(-1, h, w).mean(dim=0).double().numpy()

    def offset_projected(self, f_query: torch.Tensor, p_map: torch.Tensor) -> torch.Tensor:
        """(1, D), (N, D) -> (N, 2) offsets (dx east, dy north) in metres from candidate to query."""
        q = self._mean_image(f_query.reshape(-1))
        out = torch.empty(len(p_map), 2, dtype=torch.float32)
        for k in range(len(p_map)):
            c = self._mean_image(p_map[k])
            (sx, sy), _ = cv2.phaseCorrelate(q, c, self._window)
            # Content at column u of the candidate sits at u - sx in the query: the query's
            # centre lies sx pixels east of the candidate's (rows grow south, hence -sy).
            out[k, 0], out[k, 1] = sx * self.res_m, -sy * self.res_m
        return out
