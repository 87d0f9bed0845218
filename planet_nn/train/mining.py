"""Hard negatives mined from the zone map by the model being trained (``data.hard_negatives``).

Random negatives stop teaching a v0 model early: at thesis scale its mean Best N is carried by
a tail of queries whose truth is outscored by hundreds of places elsewhere on the map (README,
"Thesis scale"). Mining finds those places for every training location, the way a search
would: embed the windows of the zone's map on a ``grid_m`` grid and every location's top-down
query, score all pairs, and keep per location the ``top_k`` best-scoring windows that do not
overlap its square. The pair sampler then gives every positive pair one of them as a second
negative for the same query (``planet_nn.data.pairs``).

Mining also measures the training zone as the evaluation would: for each query, the share of
non-overlapping windows that outscore its own square (``mine_rank_pct``), a Best-N proxy on
data the model trains on, logged per mining round.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import torch
from tqdm import tqdm

from planet_nn.data.datasets import resize_stack
from planet_nn.data.pairs import centre_bounds, orbital_square
from planet_nn.data.zone_arrays import ZoneArrays
from planet_nn.models.modes import eval_mode
from planet_nn.train.config import HardNegativeConfig

_SCORE_ROWS = 256  # queries scored against all windows at once: (256, N) float32 scores


def window_centres(zone: ZoneArrays, grid_m: float) -> np.ndarray:
    """(N, 2) float64 centres, metres, of the zone map's squares on a ``grid_m`` grid."""
    x0, y0, x1, y1 = centre_bounds(zone)
    xs = np.arange(x0, x1 + 1e-9, grid_m)
    ys = np.arange(y0, y1 + 1e-9, grid_m)
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def _embed(core, images, n: int, batch: int, device, side: str, desc: str, progress: bool) -> torch.Tensor:
    """(n, E) float32 embeddings of ``images(start, stop)`` -> (b, H, W) uint8, in batches."""
    encode = core.encode_query if side == "query" else core.encode_map
    embed = core.query_embedding if side == "query" else core.map_embedding
    out = []
    for s in tqdm(range(0, n, batch), desc=desc, unit="batch", disable=not progress, leave=False):
        x = torch.from_numpy(images(s, min(s + batch, n))).float().div_(255.0)[:, None].to(device)
        out.append(embed(encode(x)).cpu())
    return torch.cat(out) if out else torch.zeros(0, core.cfg.embed_dim)


def mine_zone(
    core,
    zone: ZoneArrays,
    cfg: HardNegativeConfig,
    image_hw: tuple[int, int],
    device: torch.device,
    progress: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Mine one zone: ((L, K, 2) float64 negative centres, (L,) float64 rank of the truth, %).

    Centres are the ``top_k`` windows that outscore the others among those whose Chebyshev
    distance from the location is at least one square (no overlap); rows have NaN where the
    map holds fewer such windows. The rank is the share of those windows that score above the
    location's own square. ``core`` is a contrastive SiameseMatcher; call in eval mode.
    """
    side = zone.topdown.shape[-1]
    centres = window_centres(zone, cfg.grid_m)
    xy = zone.xy_m.astype(np.float64)

    def squares(points: np.ndarray):
        """images(a, b): the map squares centred on points[a:b], as training cuts them."""

        def images(a: int, b: int) -> np.ndarray:
            crops = np.stack([orbital_square(zone, float(x), float(y), side) for x, y in points[a:b]])
            return resize_stack(crops, image_hw)

        return images

    def queries(a: int, b: int) -> np.ndarray:
        return resize_stack(zone.topdown[a:b], image_hw)

    with torch.no_grad():
        bs, name = cfg.batch_size, zone.zone
        e_win = _embed(core, squares(centres), len(centres), bs, device, "map", f"mine {name} map", progress)
        e_own = _embed(core, squares(xy), len(xy), bs, device, "map", f"mine {name} truth", progress)
        e_q = _embed(core, queries, len(xy), bs, device, "query", f"mine {name} queries", progress)
        k = min(cfg.top_k, len(centres))
        mined = np.full((len(xy), cfg.top_k, 2), np.nan)
        rank_pct = np.zeros(len(xy))
        c = torch.from_numpy(centres)
        for s in range(0, len(xy), _SCORE_ROWS):
            q = slice(s, min(s + _SCORE_ROWS, len(xy)))
            scores = e_q[q] @ e_win.T  # (b, N)
            here = torch.from_numpy(xy[q])
            cheb = torch.maximum(
                (c[None, :, 0] - here[:, None, 0]).abs(), (c[None, :, 1] - here[:, None, 1]).abs()
            )
            far = cheb >= zone.square_m
            scores = scores.masked_fill(~far, -torch.inf)
            truth = (e_q[q] * e_own[q]).sum(dim=1, keepdim=True)
            rank_pct[q] = (100.0 * (scores > truth).sum(dim=1) / far.sum(dim=1).clamp(min=1)).numpy()
            top = scores.topk(k, dim=1)
            ok = torch.isfinite(top.values).numpy()
            picked = centres[top.indices.numpy()]  # (b, k, 2)
            picked[~ok] = np.nan
            mined[q, :k] = picked
    return mined, rank_pct


@dataclasses.dataclass
class HardNegativeMiner:
    """When to mine, the current tables (one per training zone) and their checkpoint state."""

    cfg: HardNegativeConfig
    zones: list[ZoneArrays]
    image_hw: tuple[int, int]
    device: torch.device
    progress: bool = True
    epoch: int = -1  # epoch of the current tables (-1: none yet)
    tables: list[np.ndarray] | None = None

    def due(self, epoch: int) -> bool:
        """True when ``epoch`` is a mining epoch whose tables are not made yet."""
        c = self.cfg
        on_schedule = epoch >= c.start_epoch and (epoch - c.start_epoch) % c.every_epochs == 0
        return on_schedule and epoch != self.epoch

    def mine(self, core, epoch: int) -> dict[str, float]:
        """Mine every zone with ``core`` (in eval mode for the call) and return the round's record."""
        tic = time.perf_counter()
        tables, ranks = [], []
        with eval_mode(core):
            for zone in self.zones:
                mined, rank = mine_zone(core, zone, self.cfg, self.image_hw, self.device, self.progress)
                tables.append(mined)
                ranks.append(rank)
        self.tables, self.epoch = tables, epoch
        rank = np.concatenate(ranks)
        return {
            "epoch": float(epoch),
            "mine_rank_pct": float(rank.mean()),
            "mine_rank_pct_median": float(np.median(rank)),
            "mine_seconds": time.perf_counter() - tic,
        }

    def apply(self, dataset) -> None:
        """Hand the current tables to a PairDataset (one zone) or ConcatPairDataset (several)."""
        if self.tables is None:
            return
        if hasattr(dataset, "parts"):
            dataset.set_mined(self.tables)
        else:
            dataset.set_mined(self.tables[0])

    def state(self) -> dict:
        """Checkpoint form: tensors only (checkpoints load with ``weights_only=True``)."""
        tables = [] if self.tables is None else [torch.from_numpy(t) for t in self.tables]
        return {"epoch": self.epoch, "tables": tables}

    def load_state(self, state: dict) -> None:
        """Restore :meth:`state`, so a resumed run trains on the tables it was mined with."""
        self.epoch = int(state["epoch"])
        tables = [t.numpy() for t in state["tables"]]
        self.tables = tables or None
