"""The Siamese matchers: ``MatchNet`` (v0, thesis 4.3.1.3) and ``MatchOffsetNet`` (v1, 4.4.1.3).

Both have a query tower and a map tower (one shared backbone or two) giving pooled
features ``f_q`` (B, Dq) and ``f_m`` (B, Dm), and one of two heads:

- ``classifier`` (thesis): ``concat(f_q, f_m) -> Linear(head_dim) -> ReLU -> Dropout ->
  Linear(2)`` match logits, cross-entropy. The first layer splits into
  ``W_q f_q + W_m f_m + b``; ``project_map`` returns ``W_m f_m`` (N, head_dim), the vector
  stored in the map index, and ``score_projected`` finishes the head for one query.
- ``contrastive``: L2-normalised embeddings of each side, InfoNCE over in-batch and hard
  negatives, score = cosine similarity; ``project_map`` returns the map embedding.

``MatchOffsetNet`` takes the 4 rover views stacked as channels (B, 4, H, W) on both sides,
passes them through a learned stem to the backbone, and also predicts the offset (dx east,
dy north) in metres from candidate to rover from the head's hidden layer (in the
contrastive variant the projected map vector is ``[embedding, W_m f_m]`` so the offset
still factorises).

The factorised score equals ``match_score(forward(q, m))`` in eval mode (dropout off).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from planet_nn.errors import ConfigError, InputError
from planet_nn.models.config import ModelConfig
from planet_nn.models.losses import classifier_loss, info_nce_loss, offset_loss
from planet_nn.models.resnet_v2 import ResNetV2
from planet_nn.models.weights import freeze_backbone

SCORE_CHUNK_ROWS = 2048  # rows per chunk in score_projected: keeps temporaries in cache
OFFSET_CHUNK_FLOATS = 2**21  # offset_projected: at most this many map floats a chunk (wide rows)


class ViewStem(nn.Module):
    """Learned stem of v1: (B, 4, H, W) stacked views -> (B, C_out, H/s, W/s) backbone input."""

    def __init__(self, in_chs: int, hidden_chs: int, out_chs: int, stride: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(in_chs, hidden_chs, 3, stride, 1, bias=False)
        self.norm1 = nn.BatchNorm2d(hidden_chs)
        self.conv2 = nn.Conv2d(hidden_chs, hidden_chs, 3, 1, 1, bias=False)
        self.norm2 = nn.BatchNorm2d(hidden_chs)
        self.proj = nn.Conv2d(hidden_chs, out_chs, 1)
        self.act = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = self.act(self.norm1(self.conv1(x)))
        x = self.act(self.norm2(self.conv2(x)))
        return self.proj(x)


def standardise_per_image(x: torch.Tensor, skip_zeros: bool = True, eps: float = 1e-3) -> torch.Tensor:
    """(B, C, H, W) in [0, 1] -> each image at zero mean and unit std.

    With ``skip_zeros`` exact zeros mean "not imaged" (the unseen square of a top-down image,
    a view's sky): they are left out of the statistics and come out as 0, the mean. Without
    it every pixel counts, so a shadow clipped to 0 in an orbital map stays the darkest thing
    in it. ``eps`` keeps a flat image finite (added to the std, in [0, 1] units).
    """
    if not skip_zeros:
        mean = x.mean(dim=(1, 2, 3), keepdim=True)
        std = x.std(dim=(1, 2, 3), keepdim=True, correction=0)
        return (x - mean) / (std + eps)
    seen = (x > 0).to(x.dtype)
    n = seen.sum(dim=(1, 2, 3), keepdim=True).clamp_min(1.0)
    mean = (x * seen).sum(dim=(1, 2, 3), keepdim=True) / n
    var = (((x - mean) * seen) ** 2).sum(dim=(1, 2, 3), keepdim=True) / n
    return (x - mean) * seen / (var.sqrt() + eps)


class Tower(nn.Module):
    """Standardise -> (grey to RGB | learned stem) -> ResNetV2 -> (B, D) pooled features.

    With ``view_layout: strip`` (v1) the C views of (B, C, H, W) go through the backbone as a
    batch of B * C grey images; each final feature map is pooled to ``strip_rows x
    strip_cols`` and the views are laid side by side in their azimuth order, D = channels x
    strip_rows x C x strip_cols: a panorama of features, so an offset of the rover (which
    moves things left or right in some views, nearer or farther in others) stays visible.
    """

    def __init__(self, cfg: ModelConfig, use_stem: bool) -> None:
        super().__init__()
        self.mean, self.std, self.input_norm = cfg.input_mean, cfg.input_std, cfg.input_norm
        self.strip = cfg.view_layout == "strip"
        use_stem = use_stem and not self.strip
        self.grey_to_rgb = cfg.grey_to_rgb and not use_stem
        self.stem = (
            ViewStem(cfg.in_channels, cfg.stem_channels, cfg.stem_out_channels, cfg.stem_stride)
            if use_stem
            else None
        )
        self.backbone = ResNetV2(cfg.depth, cfg.width, cfg.backbone_in_channels, cfg.pool_grid)
        self.num_features = self.backbone.num_features
        if self.strip:
            self.views, self.strip_hw = cfg.in_channels, (cfg.strip_rows, cfg.strip_cols)
            self.input_hw = (int(cfg.input_hw[0]), int(cfg.input_hw[1]))
            with torch.no_grad():  # the final feature map's size, for a pooling an ONNX export keeps
                fh, fw = self.backbone.forward_map(torch.zeros(1, 1, *self.input_hw)).shape[2:]
            if fh % cfg.strip_rows or fw % cfg.strip_cols:
                raise ConfigError(
                    f"model.strip_rows x strip_cols ({cfg.strip_rows} x {cfg.strip_cols}) must divide the "
                    f"{fh} x {fw} feature map of a {self.input_hw[0]} x {self.input_hw[1]} px view"
                )
            self.strip_pool = (fh // cfg.strip_rows, fw // cfg.strip_cols)
            chs = self.backbone.num_features // cfg.pool_grid**2
            self.num_features = chs * cfg.strip_rows * cfg.strip_cols * cfg.in_channels
        # (B, D) = [match part (D_match) | offset part]: the offset part is the panorama the
        # correlation offset head compares, (chs, rows, cols) = offset_shape
        self.match_dim = self.num_features
        self.corr_stage = cfg.corr_stage if self.strip else 4
        if self.strip:
            self.offset_shape = (chs, cfg.strip_rows, cfg.strip_cols * cfg.in_channels)
        if self.strip and self.corr_stage < 4:
            with torch.no_grad():
                c_k, h_k, w_k = self._stage_map(torch.zeros(1, 1, *self.input_hw)).shape[1:]
            self.offset_shape = (c_k, h_k, w_k * cfg.in_channels)
            self.num_features += c_k * h_k * w_k * cfg.in_channels

    def _standardise(self, x: torch.Tensor) -> torch.Tensor:  # model.input_norm, inside the graph
        if self.input_norm == "fixed":
            return (x - self.mean) / self.std
        return standardise_per_image(x, skip_zeros=self.input_norm == "image")

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # (B, C, H, W) in [0, 1] -> (B, D)
        if self.strip:
            return self._forward_strip(x)
        x = self._standardise(x)
        if self.grey_to_rgb:
            x = x.expand(-1, 3, -1, -1)
        if self.stem is not None:
            x = self.stem(x)
        return self.backbone.forward_features(x)

    def _forward_strip(self, x: torch.Tensor) -> torch.Tensor:
        # sizes as Python ints from the config (x is checked against them), so that an ONNX
        # export keeps only the batch axis dynamic (adaptive pooling needs a static size)
        v, (h, w) = self.views, self.input_hw
        x = x.reshape(-1, 1, h, w)  # each view on its own: its statistics, its features
        x = self._standardise(x)
        bb = self.backbone
        if self.corr_stage < 4:
            fine = self._stage_map(x)  # (B V, C_k, h_k, w_k)
            last = bb.act(bb.norm(bb.stages[self.corr_stage :](fine)))
        else:
            last = bb.forward_map(x)
        fmap = F.avg_pool2d(last, self.strip_pool)  # (B V, D', r, c)
        match = _panorama(fmap, v)
        if self.corr_stage == 4:
            return match
        return torch.cat([match, _panorama(fine, v)], dim=1)

    def _stage_map(self, x: torch.Tensor) -> torch.Tensor:
        """(B V, 1, H, W) standardised views -> the output of backbone stage ``corr_stage``."""
        bb = self.backbone
        return bb.stages[: self.corr_stage](bb.stem(x))


def _panorama(fmap: torch.Tensor, views: int) -> torch.Tensor:
    """(B V, C, r, c) feature maps -> (B, C r V c): the views side by side in azimuth order."""
    _, ch, r, c = fmap.shape
    ch, r, c = int(ch), int(r), int(c)  # static: an ONNX export keeps only the batch axis dynamic
    return fmap.reshape(-1, views, ch, r, c).permute(0, 2, 3, 1, 4).reshape(-1, ch * r * views * c)


class SiameseMatcher(nn.Module):
    """Common part of MatchNet and MatchOffsetNet; ``has_offset`` selects the offset output."""

    has_offset = False

    def __init__(self, cfg: ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        use_stem = self.has_offset
        self.query_tower = Tower(cfg, use_stem)
        self.map_tower = None if cfg.shared_towers else Tower(cfg, use_stem)
        self.query_dim = self.query_tower.num_features  # Dq
        self.map_dim = self.query_tower.num_features  # Dm (same backbone config on both sides)
        self.match_dim = self.query_tower.match_dim  # the part of f the score head reads (= D but
        # for a fine-stage correlation offset head, whose panorama follows it in f)
        self.offset_start = 0 if self.query_tower.corr_stage == 4 else self.match_dim
        self.contrastive = cfg.objective == "contrastive"
        # both correlation heads compare the towers' feature maps, stored in the map index
        self.corr_offset = self.has_offset and cfg.offset_head in ("correlation", "disparity")
        need_hidden = (not self.contrastive) or (self.has_offset and not self.corr_offset)
        if need_hidden:
            self.fc1 = nn.Linear(2 * self.match_dim, cfg.head_dim)
            self.drop = nn.Dropout(cfg.dropout)
        if not self.contrastive:
            self.fc2 = nn.Linear(cfg.head_dim, 2)
        else:
            self.embed_query = nn.Linear(self.match_dim, cfg.embed_dim)
            self.embed_map = nn.Linear(self.match_dim, cfg.embed_dim)
        if self.corr_offset:
            head = DisparityOffset if cfg.offset_head == "disparity" else CorrelationOffset
            self.offset_corr = head(self.query_tower, cfg)
        elif self.has_offset:
            self.fc_offset = (
                nn.Sequential(
                    nn.Linear(cfg.head_dim, cfg.offset_hidden), nn.ReLU(), nn.Linear(cfg.offset_hidden, 2)
                )
                if cfg.offset_hidden
                else nn.Linear(cfg.head_dim, 2)
            )
        self.backbone_frozen = False
        if cfg.freeze_backbone:
            freeze_backbone(self)

    # ------------------------------------------------------------------ towers

    def towers(self) -> list[Tower]:
        """The distinct towers: [query] when shared, else [query, map]."""
        return [self.query_tower] if self.map_tower is None else [self.query_tower, self.map_tower]

    @property
    def map_side(self) -> Tower:
        """The tower that encodes map candidates (the query tower when shared), without input checks."""
        return self.query_tower if self.map_tower is None else self.map_tower

    @property
    def projected_parts(self) -> dict[str, slice]:
        """Where each part lies in a map-index vector: ``embed`` (contrastive, E), ``hidden``
        (W_m f_m, head_dim, when there is a hidden layer) and ``features`` (f_m itself, Dm,
        for the correlation offset head), in this order."""
        sizes = {
            "embed": self.cfg.embed_dim if self.contrastive else 0,
            "hidden": self.cfg.head_dim if hasattr(self, "fc1") else 0,
            "features": self.map_dim - self.offset_start if self.corr_offset else 0,
        }
        parts, start = {}, 0
        for name, size in sizes.items():
            if size:
                parts[name] = slice(start, start + size)
                start += size
        return parts

    @property
    def projected_dim(self) -> int:
        """P, the length of one map-index vector from ``project_map``."""
        return max(sl.stop for sl in self.projected_parts.values())

    def train(self, mode: bool = True) -> SiameseMatcher:
        super().train(mode)
        if self.backbone_frozen:  # a frozen extractor keeps its BatchNorm statistics
            for tower in self.towers():
                tower.backbone.eval()
        if self.cfg.freeze_norm_stats:
            for module in self.modules():
                if isinstance(module, nn.modules.batchnorm._BatchNorm):
                    module.eval()
        return self

    def check_input(self, x: torch.Tensor, side: str) -> None:
        """InputError unless x is a finite float (B, C, H, W) of the configured size."""
        c, (h, w) = self.cfg.in_channels, self.cfg.input_hw
        if not isinstance(x, torch.Tensor):
            raise InputError(f"{side} image must be a torch.Tensor, got {type(x).__name__}")
        if x.ndim != 4 or x.shape[1] != c or tuple(x.shape[2:]) != (h, w):
            raise InputError(
                f"{side} image has shape {tuple(x.shape)}; the model expects (B, {c}, {h}, {w}) "
                f"(model.in_channels={c}, model.input_hw=[{h}, {w}]); resize or restack the input"
            )
        if not x.is_floating_point():
            raise InputError(f"{side} image must be float in [0, 1], got dtype {x.dtype}")
        if not bool(torch.isfinite(x).all()):
            raise InputError(f"{side} image contains NaN or infinite values; check the renderer/loader")

    def encode_query(self, query: torch.Tensor) -> torch.Tensor:
        """(B, C, H, W) query in [0, 1] -> (B, Dq) features."""
        self.check_input(query, "query")
        return self.query_tower(query)

    def encode_map(self, candidates: torch.Tensor) -> torch.Tensor:
        """(N, C, H, W) map-side images in [0, 1] -> (N, Dm) features."""
        self.check_input(candidates, "map")
        return self.map_side(candidates)

    # ------------------------------------------------------------------ head, plain form

    def forward(
        self,
        query: torch.Tensor,
        map: torch.Tensor,  # noqa: A002
        hard_map: torch.Tensor | None = None,
    ) -> dict[str, torch.Tensor]:
        """Score (B,) query/map pairs: ``logits`` (B, 2) or ``score`` (B,) [+ ``offset`` (B, 2) m].

        ``hard_map`` (M, C, H, W), contrastive only: mined negatives, returned as
        ``embed_hard`` (M, E) for the loss (one forward, so DistributedDataParallel sees them).
        """
        if query.shape[0] != map.shape[0]:
            raise InputError(f"query batch {query.shape[0]} and map batch {map.shape[0]} differ")
        f_q, f_m = self.encode_query(query), self.encode_map(map)
        out = self.head(f_q, f_m)
        if hard_map is not None:
            if not self.contrastive:
                raise InputError("hard_map (mined negatives) needs model.objective: contrastive")
            out["embed_hard"] = self.map_embedding(self.encode_map(hard_map))
        return out

    def query_embedding(self, f_query: torch.Tensor) -> torch.Tensor:
        """(B, Dq) query features -> (B, E) float32 L2-normalised embeddings (contrastive)."""
        return F.normalize(self.embed_query(f_query[:, : self.match_dim]).float(), dim=1)

    def map_embedding(self, f_map: torch.Tensor) -> torch.Tensor:
        """(N, Dm) map features -> (N, E) float32 L2-normalised embeddings (contrastive)."""
        return F.normalize(self.embed_map(f_map[:, : self.match_dim]).float(), dim=1)

    def head(self, f_q: torch.Tensor, f_m: torch.Tensor) -> dict[str, torch.Tensor]:
        """(B, Dq), (B, Dm) features -> the outputs dict of ``forward``."""
        out: dict[str, torch.Tensor] = {}
        hidden = None
        if hasattr(self, "fc1"):
            m = self.match_dim
            hidden = self.drop(F.relu(self.fc1(torch.cat([f_q[:, :m], f_m[:, :m]], dim=1))))  # (B, head_dim)
        if self.contrastive:
            # normalised in float32: under bf16 autocast a cosine / 0.07 would lose ~0.1 logit
            e_q, e_m = self.query_embedding(f_q), self.map_embedding(f_m)
            out["embed_query"], out["embed_map"] = e_q, e_m
            out["score"] = (e_q * e_m).sum(dim=1)
        else:
            out["logits"] = self.fc2(hidden)
        if self.corr_offset:
            o = self.offset_start
            out["offset"] = self.offset_corr(f_q[:, o:], f_m[:, o:]) * self.cfg.match_radius_m
        elif self.has_offset:
            out["offset"] = self.fc_offset(hidden) * self.cfg.match_radius_m
        return out

    def match_score(self, outputs: dict[str, torch.Tensor]) -> torch.Tensor:
        """(B,) higher = more likely a match: logit difference or cosine similarity."""
        if "logits" in outputs:
            logits = outputs["logits"]
            return logits[:, 1] - logits[:, 0]
        return outputs["score"]

    def loss(
        self, outputs: dict[str, torch.Tensor], batch: dict[str, torch.Tensor]
    ) -> tuple[torch.Tensor, dict[str, float]]:
        """Training loss and float metrics; batch holds ``label`` (B,) and ``offset_m`` (B, 2)."""
        label = batch["label"]
        if self.contrastive:
            loss, metrics = info_nce_loss(
                outputs["embed_query"],
                outputs["embed_map"],
                label,
                self.cfg.temperature,
                outputs.get("embed_hard"),
            )
        else:
            loss, metrics = classifier_loss(outputs["logits"], label)
        if self.has_offset:
            off, off_metrics = offset_loss(
                outputs["offset"], batch["offset_m"], label, self.cfg.match_radius_m
            )
            loss = loss + self.cfg.offset_loss_weight * off
            metrics.update(off_metrics)
        metrics["loss"] = float(loss.detach())
        return loss, metrics

    # ------------------------------------------------------------------ factorised form

    def project_map(self, f_map: torch.Tensor) -> torch.Tensor:
        """(N, Dm) map features -> (N, P) map-index vectors (see ``projected_dim``)."""
        parts = []
        if self.contrastive:
            parts.append(self.map_embedding(f_map).to(f_map.dtype))
        if hasattr(self, "fc1"):
            parts.append(
                f_map[:, : self.match_dim] @ self.fc1.weight[:, self.match_dim :].T
            )  # W_m f_m, no bias
        if self.corr_offset:
            parts.append(f_map[:, self.offset_start :])  # the correlation head compares feature maps
        return parts[0] if len(parts) == 1 else torch.cat(parts, dim=1)

    def _query_parts(self, f_query: torch.Tensor) -> tuple[torch.Tensor | None, torch.Tensor | None]:
        """(1, Dq) -> (query embedding (E,) or None, W_q f_q + b (head_dim,) or None)."""
        f_query = f_query.reshape(1, -1)
        e_q = self.query_embedding(f_query)[0].to(f_query.dtype) if self.contrastive else None
        q_hidden = None
        if hasattr(self, "fc1"):
            m = self.match_dim
            q_hidden = (f_query[:, :m] @ self.fc1.weight[:, :m].T + self.fc1.bias)[0]
        return e_q, q_hidden

    def score_projected(self, f_query: torch.Tensor, p_map: torch.Tensor) -> torch.Tensor:
        """(1, Dq) or (Dq,) query features, (N, P) projected candidates -> (N,) match scores."""
        e_q, q_hidden = self._query_parts(f_query)
        if self.contrastive:
            return p_map[:, : self.cfg.embed_dim] @ e_q
        w = self.fc2.weight[1] - self.fc2.weight[0]  # logit difference = w . h + b
        b = self.fc2.bias[1] - self.fc2.bias[0]
        h_part = p_map[:, self.projected_parts["hidden"]]
        out = torch.empty(p_map.shape[0], dtype=p_map.dtype, device=p_map.device)
        for i in range(0, p_map.shape[0], SCORE_CHUNK_ROWS):
            hidden = F.relu(h_part[i : i + SCORE_CHUNK_ROWS] + q_hidden)
            out[i : i + SCORE_CHUNK_ROWS] = hidden @ w + b
        return out

    def offset_projected(self, f_query: torch.Tensor, p_map: torch.Tensor) -> torch.Tensor:
        """(1, Dq), (N, P) -> (N, 2) offsets (dx east, dy north) in metres, candidate -> rover."""
        if not self.has_offset:
            raise InputError(f"{type(self).__name__} predicts no offset; use a matchoffsetnet model")
        out = torch.empty(p_map.shape[0], 2, dtype=p_map.dtype, device=p_map.device)
        # a correlation head makes a (rows, C, h, w) product per shift: 2**21 floats measured
        # 2.5x faster than 2,048 rows for the disparity head's 37k-float rows
        rows = max(1, min(SCORE_CHUNK_ROWS, OFFSET_CHUNK_FLOATS // p_map.shape[1]))
        for i in range(0, p_map.shape[0], rows):
            out[i : i + rows] = self.offset_rows(f_query, p_map[i : i + rows])
        return out

    def offset_rows(self, f_query: torch.Tensor, p_map: torch.Tensor) -> torch.Tensor:
        """(1, Dq), (n, P) -> (n, 2) offsets in metres, in one piece (the exported head's arithmetic)."""
        f_query = f_query.reshape(1, -1)
        if self.corr_offset:
            f_map = p_map[:, self.projected_parts["features"]]
            return self.offset_corr(f_query[:, self.offset_start :], f_map) * self.cfg.match_radius_m
        m = self.match_dim
        q_hidden = F.linear(f_query[:, :m], self.fc1.weight[:, :m], self.fc1.bias)  # (1, head_dim)
        hidden = F.relu(p_map[:, self.projected_parts["hidden"]] + q_hidden)
        return self.fc_offset(hidden) * self.cfg.match_radius_m


class CorrelationOffset(nn.Module):
    """v1 offset from a local correlation of two feature panoramas (strip layout).

    Both sides' (D', rows, 4 cols) panoramas are normalised per position; for every shift
    of up to ``corr_rows`` rows (zero beyond the top and bottom) and ``corr_cols`` columns
    (cyclic: the panorama closes on itself) the channel dot product at each position is
    taken, and an MLP turns that (shifts, rows, columns) volume into (dx, dy) in units of
    the match radius. Why: an offset of the rover moves what lies beside it left or right in
    the panorama and what lies ahead or behind up or down, a pattern of local shifts that a
    correlation shows directly and a layer on concatenated vectors must learn to multiply.
    Query (1, D) against map (N, D) broadcasts, so the search runs it on stored features.
    """

    def __init__(self, tower: Tower, cfg: ModelConfig) -> None:
        super().__init__()
        if not tower.strip:
            raise ValueError("the correlation offset head needs model.view_layout: strip")
        self.chs, self.rows, self.cols = tower.offset_shape
        self.dr, self.dc = min(cfg.corr_rows, self.rows - 1), cfg.corr_cols
        n_shifts = (2 * self.dr + 1) * (2 * self.dc + 1)
        hidden = cfg.offset_hidden or 128
        self.conv = None
        cells = n_shifts * self.rows * self.cols
        if tower.corr_stage < 4:
            # a fine panorama: a conv over the cost volume, pooled to the strip's grid, keeps
            # where around the rover each shift is seen without an MLP over every position
            self.pool = (
                max(1, self.rows // cfg.strip_rows),
                max(1, self.cols // (cfg.strip_cols * cfg.in_channels)),
            )
            self.conv = nn.Sequential(nn.Conv2d(n_shifts, 32, 3, 1, 1), nn.ReLU())
            cells = 32 * (self.rows // self.pool[0]) * (self.cols // self.pool[1])
        self.mlp = nn.Sequential(
            nn.Linear(cells, hidden),
            nn.ReLU(),
            nn.Linear(hidden, hidden),
            nn.ReLU(),
            nn.Linear(hidden, 2),
        )

    def forward(self, f_q: torch.Tensor, f_m: torch.Tensor) -> torch.Tensor:
        """(B or 1, D_off), (B, D_off) offset panoramas -> (B, 2) offset / match radius."""
        r, c, dr, dc = self.rows, self.cols, self.dr, self.dc
        q = F.normalize(f_q.reshape(-1, self.chs, r, c), dim=1)
        m = F.normalize(f_m.reshape(-1, self.chs, r, c), dim=1)
        m = F.pad(m, (0, 0, dr, dr))
        if dc:
            m = torch.cat([m[..., c - dc :], m, m[..., :dc]], dim=3)
        corr = [
            (q * m[:, :, i : i + r, j : j + c]).sum(dim=1)
            for i in range(2 * dr + 1)
            for j in range(2 * dc + 1)
        ]
        volume = torch.stack(corr, dim=1)  # (B, shifts, rows, cols)
        if self.conv is not None:
            volume = F.avg_pool2d(self.conv(volume), self.pool)
        return self.mlp(volume.flatten(1))


class DisparityOffset(nn.Module):
    """v1 offset from each view's shift between the two sides, measured per cell, then an MLP.

    The fine feature maps of the rover's views and of the twin render (stage ``corr_stage``,
    the panorama (C, h, V, w) of the tower) are normalised per position and compared at
    every shift of up to ``disp_rows`` rows and ``disp_cols`` columns within each view (zero
    beyond its edges). The correlation is averaged over a ``disp_grid`` of cells per view,
    and a soft-argmax over the shifts (learned temperature) gives each cell's expected shift
    (u, v), with its peak correlation; an MLP turns those 3 x cells x V numbers into (dx, dy)
    in units of the match radius. Why: a 2-5 m offset moves what a view sees sideways by an
    amount that falls with distance (down the rows) and grows towards the view's edges, so
    each cell's shift is a number the MLP only has to combine. An MLP on the whole cost
    volume (``CorrelationOffset``) never learned the offset (README, "v1: what was measured").
    Query (1, D) against map (N, D) broadcasts, so the search runs it on stored features.
    """

    def __init__(self, tower: Tower, cfg: ModelConfig) -> None:
        super().__init__()
        if not tower.strip or tower.corr_stage == 4:
            raise ValueError("the disparity offset head needs model.view_layout: strip and corr_stage < 4")
        self.views = cfg.in_channels
        self.chs, self.rows, panorama_cols = tower.offset_shape
        self.cols = panorama_cols // self.views
        self.dr, self.dc = min(cfg.disp_rows, self.rows - 1), min(cfg.disp_cols, self.cols - 1)
        self.bands, self.blocks = cfg.disp_grid
        if self.rows % self.bands or self.cols % self.blocks:
            raise ConfigError(
                f"model.disp_grid {list(cfg.disp_grid)} must divide each view's {self.rows} x {self.cols} "
                f"feature map at corr_stage {cfg.corr_stage}"
            )
        dv, du = torch.meshgrid(
            torch.arange(-self.dr, self.dr + 1.0), torch.arange(-self.dc, self.dc + 1.0), indexing="ij"
        )
        # (shifts, 1, 1, 1) shift of each cost-volume slice, in units of the largest shift
        self.register_buffer("shift_u", (du / self.dc).reshape(-1, 1, 1, 1), persistent=False)
        self.register_buffer("shift_v", (dv / max(self.dr, 1)).reshape(-1, 1, 1, 1), persistent=False)
        self.log_temperature = nn.Parameter(torch.tensor(-2.3))  # softmax temperature 0.1 at the start
        hidden = cfg.offset_hidden or 256
        self.mlp = nn.Sequential(
            nn.Linear(3 * self.bands * self.blocks * self.views, hidden),
            nn.ReLU(),
            nn.Linear(hidden, hidden),
            nn.ReLU(),
            nn.Linear(hidden, 2),
        )

    def cell_shifts(self, f_q: torch.Tensor, f_m: torch.Tensor) -> torch.Tensor:
        """(B or 1, D_off), (B, D_off) -> (B, 3, bands, V, blocks): expected u, v (units of the
        largest shift) and the peak correlation of every cell of every view."""
        c, h, v, w, dr, dc = self.chs, self.rows, self.views, self.cols, self.dr, self.dc
        bands, blocks = self.bands, self.blocks
        q = F.normalize(f_q.reshape(-1, c, h, v, w), dim=1)
        m = F.pad(F.normalize(f_m.reshape(-1, c, h, v, w), dim=1), (dc, dc, 0, 0, dr, dr))
        cells = []
        for i in range(2 * dr + 1):
            for j in range(2 * dc + 1):
                corr = (q * m[:, :, i : i + h, :, j : j + w]).sum(dim=1)  # (B, h, V, w)
                cells.append(corr.reshape(-1, bands, h // bands, v, blocks, w // blocks).mean(dim=(2, 5)))
        volume = torch.stack(cells, dim=1)  # (B, shifts, bands, V, blocks)
        p = torch.softmax(volume / self.log_temperature.exp(), dim=1)
        u = (p * self.shift_u).sum(dim=1)
        vv = (p * self.shift_v).sum(dim=1)
        return torch.stack([u, vv, volume.amax(dim=1)], dim=1)

    def forward(self, f_q: torch.Tensor, f_m: torch.Tensor) -> torch.Tensor:
        """(B or 1, D_off), (B, D_off) fine panoramas -> (B, 2) offset / match radius."""
        return self.mlp(self.cell_shifts(f_q, f_m).flatten(1))


class MatchNet(SiameseMatcher):
    """v0 (PLaNNet): grey top-down reprojection vs orbital crop, (B, 1, S, S) each side."""

    has_offset = False


class MatchOffsetNet(SiameseMatcher):
    """v1: 4 stacked rover views vs 4 twin-world views, (B, 4, H, W); logits + offset (m)."""

    has_offset = True
