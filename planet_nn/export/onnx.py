"""Export a Siamese matcher to ONNX for the rover runtime: ``planet-nn export``.

Three tensor-only graphs (never the training model with its dict inputs):

- ``query_tower.onnx``: ``query`` (B, C, H, W) in [0, 1] -> ``f_query`` (B, Dq);
- ``map_tower.onnx``: ``map`` (N, C, H, W) -> ``p_map`` (N, P) = project_map(encode_map(x)),
  the vectors of the map index;
- ``head.onnx``: ``f_query`` (1, Dq), ``p_map`` (N, P) -> ``score`` (N,) [, ``offset`` (N, 2) m].

B and N are dynamic axes. Beside them: ``model_config.yaml`` (the ``model:`` section),
``model_card.json`` (read by the runtime: input size, dims, files and their sha256, parity)
and ``model_card.md`` for people. :func:`validate_onnx` re-runs random inputs through
onnxruntime and eager torch and reports the largest differences, like timm's onnx_validate.
The command line is ``export/command.py``, which checks its flags before torch is imported.
"""

from __future__ import annotations

import argparse
import json
import os
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from planet_nn.config import save_config, to_dict
from planet_nn.errors import DataError, PlanetNNError
from planet_nn.export.card_text import card_markdown
from planet_nn.fileio import atomic_open, sha256_file, write_json_atomic
from planet_nn.models.modes import eval_mode

CARD_FORMAT = 1


class QueryTowerGraph(nn.Module):
    """(B, C, H, W) query -> (B, Dq) features, without the eager input checks."""

    def __init__(self, model: nn.Module) -> None:
        super().__init__()
        self.tower = model.query_tower

    def forward(self, query: torch.Tensor) -> torch.Tensor:
        return self.tower(query)


class MapTowerGraph(nn.Module):
    """(N, C, H, W) map-side images -> (N, P) projected map-index vectors."""

    def __init__(self, model: nn.Module) -> None:
        super().__init__()
        self.model = model

    def forward(self, map_images: torch.Tensor) -> torch.Tensor:
        return self.model.project_map(self.model.map_side(map_images))


class HeadGraph(nn.Module):
    """(1, Dq) query features, (N, P) projected candidates -> (N,) scores [, (N, 2) offsets m].

    The same arithmetic as ``score_projected`` / ``offset_projected`` without the Python
    chunk loop (a traced loop would freeze N); the runtime feeds it ~2048 rows at a time.
    """

    def __init__(self, model: nn.Module) -> None:
        super().__init__()
        self.model = model

    def forward(self, f_query: torch.Tensor, p_map: torch.Tensor):
        m = self.model
        parts = m.projected_parts
        outputs = []
        if m.contrastive:
            e_q = F.normalize(m.embed_query(f_query[:, : m.match_dim]), dim=1)  # (1, E)
            outputs.append((p_map[:, parts["embed"]] * e_q).sum(dim=1))
        else:
            d = m.match_dim
            q_hidden = F.linear(f_query[:, :d], m.fc1.weight[:, :d], m.fc1.bias)  # (1, head_dim)
            hidden = F.relu(p_map[:, parts["hidden"]] + q_hidden)
            w = m.fc2.weight[1] - m.fc2.weight[0]
            b = m.fc2.bias[1] - m.fc2.bias[0]
            outputs.append(hidden @ w + b)
        if m.has_offset:
            outputs.append(m.offset_rows(f_query, p_map))
        return tuple(outputs) if len(outputs) > 1 else outputs[0]


def export_failure(graph: str, exc: Exception) -> str:
    """One line for a model the TorchScript exporter cannot convert, with the known remedy."""
    first = (str(exc).strip().splitlines() or [type(exc).__name__])[0][:300]
    hint = ""
    if "adaptive_avg_pool2d" in first:
        # after (B, 4, H, W) -> (B * 4, 1, H, W) the exporter no longer sees the map's size
        hint = (
            "; the towers pool with adaptive_avg_pool2d on a map whose size the exporter cannot see "
            "(views reshaped into a batch?): pool with avg_pool2d of a fixed kernel or a mean over "
            "fixed blocks instead"
        )
    return f"cannot export {graph}.onnx: {first}{hint}"


def default_shapes(model: nn.Module) -> dict[str, tuple[int, ...]]:
    """Example input shapes for export from the model's config (batch 2 to keep axes dynamic)."""
    c, (h, w) = model.cfg.in_channels, model.cfg.input_hw
    return {
        "query": (2, c, h, w),
        "map": (2, c, h, w),
        "f_query": (1, model.query_dim),
        "p_map": (3, model.projected_dim),
    }


def export_onnx(
    model: nn.Module,
    out_dir: str | os.PathLike,
    example_shapes: dict[str, tuple[int, ...]] | None = None,
    opset: int = 17,
    card: dict[str, Any] | None = None,
) -> dict[str, Path]:
    """Write the three graphs, the model config and the model card into ``out_dir``.

    ``card`` adds fields to the model card (``trained_on``, ``metrics``, ``window_m``, ...).
    Returns {"query_tower", "map_tower", "head", "config", "card_json", "card_md"} -> path.
    Each file is written to a temporary name first, so a crash leaves no half graph.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    shapes = {**default_shapes(model), **(example_shapes or {})}
    gen = torch.Generator().manual_seed(0)
    rand = lambda shape: torch.rand(shape, generator=gen)  # noqa: E731
    has_offset = bool(model.has_offset)
    head_outputs = ["score", "offset"] if has_offset else ["score"]
    query_axes = {"query": {0: "batch"}, "f_query": {0: "batch"}}
    map_axes = {"map": {0: "n"}, "p_map": {0: "n"}}
    head_axes = {"p_map": {0: "n"}, **{name: {0: "n"} for name in head_outputs}}
    head_args = (torch.randn(shapes["f_query"], generator=gen), torch.randn(shapes["p_map"], generator=gen))
    jobs = [
        ("query_tower", QueryTowerGraph(model), (rand(shapes["query"]),), ["query"], ["f_query"], query_axes),
        ("map_tower", MapTowerGraph(model), (rand(shapes["map"]),), ["map"], ["p_map"], map_axes),
        ("head", HeadGraph(model), head_args, ["f_query", "p_map"], head_outputs, head_axes),
    ]
    paths: dict[str, Path] = {}
    with eval_mode(model), torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # legacy-exporter deprecation notes are not actionable here
        for name, module, args, in_names, out_names, axes in jobs:
            path = out / f"{name}.onnx"
            try:
                with atomic_open(path, "wb") as f:
                    torch.onnx.export(
                        module,
                        args,
                        f,
                        input_names=in_names,
                        output_names=out_names,
                        dynamic_axes=axes,
                        opset_version=opset,
                        dynamo=False,
                        do_constant_folding=True,
                    )
            except torch.onnx.errors.OnnxExporterError as exc:
                raise DataError(export_failure(name, exc)) from None
            paths[name] = path
    cfg = model.cfg
    paths["config"] = save_config(cfg, out / "model_config.yaml")
    card_data = {
        "format": CARD_FORMAT,
        "name": cfg.name,
        "architecture": describe(model),
        "objective": cfg.objective,
        "has_offset": has_offset,
        "input": {
            "channels": cfg.in_channels,
            "height": cfg.input_hw[0],
            "width": cfg.input_hw[1],
            "layout": "NCHW",
            "dtype": "float32",
            "range": [0.0, 1.0],
        },
        "query_dim": model.query_dim,
        "projected_dim": model.projected_dim,
        "window_m": 50.0,
        **(v1_card_fields(model) if has_offset else {}),
        "opset": opset,
        "model": to_dict(cfg),
        "files": {
            f"{n}.onnx": {"sha256": sha256_file(paths[n])} for n in ("query_tower", "map_tower", "head")
        },
        "exported_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        **(card or {}),
    }
    paths["card_json"] = write_json_atomic(out / "model_card.json", card_data)
    paths["card_md"] = out / "model_card.md"
    with atomic_open(paths["card_md"], "w") as f:
        f.write(card_markdown(card_data))
    return paths


def describe(model: nn.Module) -> str:
    """One line: class, backbone depth/width, towers, head."""
    cfg = model.cfg
    towers = "one shared tower" if cfg.shared_towers else "two towers"
    head = (
        f"concat -> Linear {cfg.head_dim} -> ReLU -> Dropout {cfg.dropout} -> 2 logits"
        if cfg.objective == "classifier"
        else f"cosine of {cfg.embed_dim}-d embeddings (InfoNCE, T={cfg.temperature})"
    )
    stem = f", learned stem {cfg.in_channels}->{cfg.stem_out_channels} ch" if model.has_offset else ""
    offset = ", + (dx, dy) offset head" if model.has_offset else ""
    # later v1 layouts (getattr: configs without these fields are the stacked MLP one)
    if getattr(cfg, "view_layout", "stacked") == "strip":
        rows, cols = getattr(cfg, "strip_rows", 1), getattr(cfg, "strip_cols", 1)
        stem = f", each view on its own (a batch of 4), pooled to {rows} x {cols} per view in azimuth order"
    norm = {
        "image": ", each input standardised over its imaged pixels",
        "image_all": ", each input standardised over all its pixels",
    }.get(getattr(cfg, "input_norm", "fixed"), "")
    head_kind = getattr(cfg, "offset_head", "mlp")
    if head_kind == "correlation":
        offset = ", + (dx, dy) offset from the correlation of the two feature panoramas"
    elif head_kind == "disparity":
        offset = (
            f", + (dx, dy) offset from each view's shift between the two sides (stage-{cfg.corr_stage} "
            f"features, {cfg.disp_grid[0]} x {cfg.disp_grid[1]} cells per view, soft-argmax over shifts "
            f"of up to {cfg.disp_rows} x {cfg.disp_cols}) and an MLP"
        )
    return (
        f"{type(model).__name__}: pre-activation ResNet-{cfg.depth} (width x{cfg.width}){stem}{norm}, "
        f"{towers}; head {head}{offset}"
    )


# what a v1 export can and cannot do on the rover (model_card.json "limits", model_card.md)
V1_LIMITS = (
    "The map side is 4 views rendered at the candidate place in the twin world (orbital DTM and "
    "orthoimage only), looking the same way as the rover: the rover's heading must be known and the "
    "candidates rendered at it.",
    "On the rover (onnxruntime, no torch): first pass over a pre-rendered candidate file plus one "
    "offset correction (estimate = candidate + predicted offset).",
    "The hybrid refinement (thesis 4.4.1.4: render new candidates where the offsets point and score "
    "them again) needs the twin renderer (torch) and stays on the ground side.",
    "Offsets are trained on matching pairs only (within match_radius_m of the rover); far from the "
    "rover the offset means nothing, the score decides.",
    "Trained on rendered worlds only (procedural, or a real DTM with procedural detail): real rover "
    "camera images were never seen.",
)


def v1_card_fields(model: nn.Module) -> dict[str, Any]:
    """The v1 part of model_card.json: the views each side takes, the search, the limits."""
    from planet_nn.search.candidates_file import CANDIDATE_FORMAT, VIEW_ORDER

    cfg = model.cfg
    return {
        "views": {"order": list(VIEW_ORDER), "height": cfg.input_hw[0], "width": cfg.input_hw[1]},
        "map_side": "4 twin-world views rendered at each candidate, at the rover's heading",
        "candidate_file_format": CANDIDATE_FORMAT,
        "match_radius_m": cfg.match_radius_m,
        "rover_search": "first pass + offset correction over a pre-rendered candidate file",
        "refinement": "ground side only: the hybrid search needs the twin renderer",
        "limits": list(V1_LIMITS),
    }


def validate_onnx(
    model: nn.Module, out_dir: str | os.PathLike, n_map: int = 5, seed: int = 0
) -> dict[str, float]:
    """Max abs differences onnxruntime vs eager on random inputs, and batched vs single.

    Keys: ``query_tower``, ``map_tower``, ``score``, [``offset``], ``batched_vs_single``.
    The batches (3 queries, ``n_map`` candidates) differ from the export's example batch (2),
    so a batch size frozen into a graph (a tower that reshapes its views into a batch) shows;
    ``batched_vs_single`` compares each tower and the head row by row with batches of one.
    """
    import onnxruntime as ort

    out = Path(out_dir)
    opts = ort.SessionOptions()
    opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
    sess = {
        n: ort.InferenceSession(str(out / f"{n}.onnx"), opts, providers=["CPUExecutionProvider"])
        for n in ("query_tower", "map_tower", "head")
    }
    c, (h, w) = model.cfg.in_channels, model.cfg.input_hw
    rng = np.random.default_rng(seed)
    query = rng.random((3, c, h, w), dtype=np.float32)
    maps = rng.random((n_map, c, h, w), dtype=np.float32)
    with eval_mode(model), torch.no_grad():
        f_q = model.encode_query(torch.from_numpy(query)).numpy()
        p_m = model.project_map(model.encode_map(torch.from_numpy(maps))).numpy()
        ref_score = model.score_projected(torch.from_numpy(f_q[:1]), torch.from_numpy(p_m)).numpy()
        ref_off = (
            model.offset_projected(torch.from_numpy(f_q[:1]), torch.from_numpy(p_m)).numpy()
            if model.has_offset
            else None
        )
    o_fq = sess["query_tower"].run(None, {"query": query})[0]
    o_pm = sess["map_tower"].run(None, {"map": maps})[0]
    head = sess["head"].run(None, {"f_query": o_fq[:1], "p_map": o_pm})
    single_pm = np.concatenate(
        [sess["map_tower"].run(None, {"map": maps[i : i + 1]})[0] for i in range(n_map)]
    )
    single_fq = np.concatenate(
        [sess["query_tower"].run(None, {"query": query[i : i + 1]})[0] for i in range(len(query))]
    )
    single_head = [
        sess["head"].run(None, {"f_query": o_fq[:1], "p_map": o_pm[i : i + 1]}) for i in range(n_map)
    ]
    head_gap = max(
        float(np.abs(np.concatenate([r[k] for r in single_head]) - head[k]).max()) for k in range(len(head))
    )
    diffs = {
        "query_tower": float(np.abs(o_fq - f_q).max()),
        "map_tower": float(np.abs(o_pm - p_m).max()),
        "score": float(np.abs(head[0] - ref_score).max()),
        "batched_vs_single": float(
            max(np.abs(single_pm - o_pm).max(), np.abs(single_fq - o_fq).max(), head_gap)
        ),
    }
    if ref_off is not None:
        diffs["offset"] = float(np.abs(head[1] - ref_off).max())
    return diffs


def _training_data(root: Any) -> list[dict[str, Any]] | None:
    """The worlds and drawn ranges behind the checkpoint's data.root, when still on disk."""
    from planet_nn.data.roots import describe_roots

    if not root:
        return None
    try:
        return describe_roots(root)
    except PlanetNNError:
        return None


def export_checkpoint(args: argparse.Namespace) -> dict[str, Any]:
    """``planet-nn export`` once its flags are checked (``export/command.py``): the checkpoint
    exported, verified and moved into ``args.out``; returns what the command prints."""
    import shutil

    from planet_nn.data.roots import checkpoint_training_sun
    from planet_nn.models.checkpoint import load_checkpoint_model

    model, ckpt = load_checkpoint_model(args.checkpoint)
    check_finite_outputs(model, f"checkpoint {args.checkpoint}")
    data = ckpt["config"].get("data") if isinstance(ckpt["config"].get("data"), dict) else {}
    card = {
        "window_m": float(args.window_m),
        "trained_on": (
            "synthetic zones (data.synthetic=true): no dataset"
            if data.get("synthetic")
            else data.get("root", "not recorded")
        ),
        "training_data": None if data.get("synthetic") else _training_data(data.get("root")),
        "training_sun": checkpoint_training_sun(ckpt),
        "checkpoint": {
            "path": str(args.checkpoint),
            "step": ckpt.get("step"),
            "version": ckpt.get("version"),
        },
        "metrics": {"best": ckpt.get("best"), "val": ckpt.get("val")},
        "notes": args.notes,
    }
    # written and checked beside --out, then moved in: a refused model never lands in --out
    out = Path(args.out)
    stage = out.parent / f".{out.name}.export-tmp"
    shutil.rmtree(stage, ignore_errors=True)
    try:
        paths = export_onnx(model, stage, opset=args.opset, card=card)
        result: dict[str, Any] = {"out": str(args.out), "files": sorted(p.name for p in paths.values())}
        if not args.no_verify:
            parity = validate_onnx(model, stage)
            bad = [k for k, v in parity.items() if not np.isfinite(v)]
            if bad:
                raise DataError(
                    f"the ONNX export of {args.checkpoint} gives non-finite outputs ({', '.join(bad)} parity "
                    "is NaN); nothing was written to --out"
                )
            result["max_abs_diff"] = parity
            card_path = stage / "model_card.json"
            card_data = json.loads(card_path.read_text())
            card_data["parity"] = parity
            write_json_atomic(card_path, card_data)
            with atomic_open(stage / "model_card.md", "w") as f:
                f.write(card_markdown(card_data))
        out.mkdir(parents=True, exist_ok=True)
        for p in paths.values():
            os.replace(stage / p.name, out / p.name)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    return result


def check_finite_outputs(model: nn.Module, what: str, seed: int = 0) -> None:
    """DataError unless ``model``'s towers and head give finite numbers on random inputs.

    A diverged run's weights hold NaN or overflow; such a model would rank every place with
    a NaN score, so it is refused before anything is exported.
    """
    tensors = model.state_dict().items()
    bad = [k for k, t in tensors if t.is_floating_point() and not bool(torch.isfinite(t).all())]
    if bad:
        raise DataError(
            f"{what} holds non-finite weights (in {bad[0]}, {len(bad)} tensors); export a finite one"
        )
    c, (h, w) = model.cfg.in_channels, model.cfg.input_hw
    x = torch.from_numpy(np.random.default_rng(seed).random((2, c, h, w), dtype=np.float32))
    with eval_mode(model), torch.no_grad():
        f_q = model.encode_query(x)
        score = model.score_projected(f_q[:1], model.project_map(model.encode_map(x)))
    if not (bool(torch.isfinite(f_q).all()) and bool(torch.isfinite(score).all())):
        raise DataError(f"{what} gives non-finite outputs (NaN or inf) on test inputs; export a finite one")
