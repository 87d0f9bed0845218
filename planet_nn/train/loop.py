"""The plain training loop (``planet-nn train``: :mod:`planet_nn.train.command`).

One readable loop (nanoGPT style): AdamW, the learning rate from a pure function of the
step, gradient clipping, autocast passed in as a context, validation every N steps (loss,
accuracy, ROC AUC; with ``train.search_val`` also the evaluation's Best-N search over the val
zone, :mod:`planet_nn.train.search_val`), metrics to ``metrics.jsonl``, a tqdm bar,
``last.pt`` and ``best.pt`` written atomically, ``--resume`` that refuses a changed config,
and DDP under ``torchrun``.

Reproducibility: model init is seeded by ``seed``; pair tables, augmentation and data order
are functions of ``(seed, epoch, index)``; torch's global generator (dropout) is reseeded at
every micro-batch from ``(seed, step, micro-batch id)``. A resumed run therefore logs exactly
the losses an unstopped run logs, and an N-rank run does exactly the arithmetic of a
1-process run with ``grad_accum_steps = N`` (rank r's batch is the strided slice r::N of the
global batch, and so is micro-batch r; batch-norm statistics are per micro-batch in both).

Non-finite numbers: a step whose loss or gradient norm is not finite is skipped (no
optimiser update, as AMP's GradScaler does) and logged; after ``train.max_skipped_steps``
such steps in a row training stops with a :class:`TrainingError`. ``best.pt`` is only
written for a finite validation loss and metric and finite weights.

Run folder: ``config.yaml`` (resolved), ``metrics.jsonl``, ``curves.png`` (redrawn at every
validation; ``planet-nn curves RUN`` redraws it), ``last.pt``, ``best.pt``, and with
``train.keep_every`` the step checkpoints ``step_<N>.pt``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

import planet_nn
from planet_nn.config import require, save_config, to_dict
from planet_nn.data.datasets import make_loader, pair_dataset, set_loader_epoch, synthetic_zone
from planet_nn.data.roots import training_roots
from planet_nn.data.zone_arrays import ZoneArrays
from planet_nn.errors import ConfigError, TrainingError
from planet_nn.models import checkpoint as ckpt_io
from planet_nn.models.modes import eval_mode
from planet_nn.models.weights import load_state_dict_checked
from planet_nn.train.config import RunConfig
from planet_nn.train.curves import plot_run
from planet_nn.train.distributed import DistInfo, barrier, init_distributed, mean_over_ranks, shutdown
from planet_nn.train.metrics_log import MetricsLog, accuracy, roc_auc
from planet_nn.train.schedule import lr_at

# ----------------------------------------------------------------------------- pieces


def autocast_context(device: torch.device, amp: str) -> contextlib.AbstractContextManager:
    """The autocast context for ``amp`` ("none", "bf16", "fp16") on ``device``."""
    if amp == "none":
        return contextlib.nullcontext()
    if amp == "fp16" and device.type != "cuda":
        raise ConfigError("train.amp=fp16 needs CUDA (it relies on GradScaler); use bf16 on the CPU")
    dtype = torch.bfloat16 if amp == "bf16" else torch.float16
    return torch.autocast(device_type=device.type, dtype=dtype)


def micro_seed(seed: int, step: int, micro_id: int) -> int:
    """Seed of torch's global generator (dropout) for one micro-batch."""
    return int(np.random.SeedSequence([int(seed), int(step), int(micro_id), 9]).generate_state(1)[0])


def make_optimizer(model: torch.nn.Module, cfg: RunConfig) -> torch.optim.AdamW:
    """AdamW; weight decay on weight matrices and conv kernels only (not biases, norms)."""
    decay, no_decay = [], []
    for p in model.parameters():
        if p.requires_grad:
            (decay if p.ndim >= 2 else no_decay).append(p)
    groups = [
        {"params": decay, "weight_decay": cfg.train.weight_decay},
        {"params": no_decay, "weight_decay": 0.0},
    ]
    return torch.optim.AdamW(groups, lr=cfg.train.lr, betas=tuple(cfg.train.betas))


def _to_device(batch: dict[str, torch.Tensor], device: torch.device, channels_last: bool) -> dict:
    out = {}
    for k, v in batch.items():
        v = v.to(device, non_blocking=True)
        if channels_last and v.ndim == 4:
            v = v.contiguous(memory_format=torch.channels_last)
        out[k] = v
    return out


def _valid_hard_maps(batch: dict[str, torch.Tensor]) -> torch.Tensor | None:
    """(M, C, H, W) the batch's mined negatives that exist (positive pairs), or None."""
    if "hard_map" not in batch:
        return None
    valid = batch["hard_valid"]
    return batch["hard_map"][valid] if bool(valid.any()) else None


def distilled(loss, metrics, outputs, batch, hard_maps, teacher, cfg: RunConfig) -> tuple:
    """The micro-batch's loss blended with the teacher's score rows (``train.distill``)."""
    from planet_nn.train.distill import blend

    maps = batch["map"] if hard_maps is None else torch.cat([batch["map"], hard_maps], dim=0)
    scores = teacher.scores(batch["query"], maps)
    return blend(loss, metrics, outputs, scores, cfg.train.distill, cfg.model.temperature)


def initial_weights(source: str, model: torch.nn.Module) -> dict[str, torch.Tensor]:
    """``train.init_from``'s state dict for ``model``: an exported v0 folder's graphs'
    weights (``models/onnx_weights.py``) or a training checkpoint's ``model``."""
    path = Path(source)
    if path.is_dir():
        from planet_nn.models.onnx_weights import state_dict_from_export

        if not model.cfg.freeze_norm_stats:  # its folded norms hold no batch statistics
            raise ConfigError(
                f"train.init_from {source} is an export: its conv1 + norm2 folds come back as norms "
                "without batch statistics, so set model.freeze_norm_stats: true"
            )

        return state_dict_from_export(path, model)
    return ckpt_io.load_checkpoint(path)["model"]


def load_zones(cfg: RunConfig) -> tuple[list[ZoneArrays], list[ZoneArrays]]:
    """(train zones, val zones), one per world behind ``data.root`` (or synthetic ones).

    ``data.root`` is a dataset folder, a suite (its members) or a list of either; an
    evaluation-only dataset is a DataError before anything is loaded.
    """
    d = cfg.data
    if d.synthetic:
        h, w = cfg.model.input_hw
        kw = dict(n_locations=d.synthetic_locations, square_px=max(h, w), view_hw=(h, w))
        return (
            [synthetic_zone(d.train_zone, seed=cfg.seed, **kw)],
            [synthetic_zone(d.val_zone, seed=cfg.seed + 1, **kw)],
        )
    from planet_nn.data.shards import load_zone

    folders = training_roots(d.root)
    # v0 pairs are squares only: leave the views (most of a shard's bytes) unread
    skip = ("views", "twin_views") if cfg.mode == "v0" else ()
    train_zones = [
        load_zone(f, d.train_zone, verify=d.verify, skip=skip, shards=d.train_shards) for f in folders
    ]
    val_zones = [load_zone(f, d.val_zone, verify=d.verify, skip=skip) for f in folders]
    if d.twin_offsets is not None:
        from planet_nn.data.twin_offsets import ensure_twin_offsets

        hw = tuple(cfg.model.input_hw)
        for folder, zone in [*zip(folders, train_zones, strict=True), *zip(folders, val_zones, strict=True)]:
            zone.twin_offsets = ensure_twin_offsets(folder, zone, d.twin_offsets, hw, cfg.train.progress)
    return train_zones, val_zones


@torch.no_grad()
def evaluate(model: torch.nn.Module, loader, device: torch.device, amp_ctx, channels_last: bool) -> dict:
    """Validation loss, accuracy (score > 0) and ROC AUC of ``model`` (unwrapped) over ``loader``."""
    scores, labels, sums, n = [], [], {}, 0
    with eval_mode(model):
        for batch in loader:
            b = _to_device(batch, device, channels_last)
            with amp_ctx:
                out = model(b["query"], b["map"])
            _, metrics = model.loss({k: v.float() for k, v in out.items()}, b)
            bs = len(b["label"])
            for k, v in metrics.items():
                sums[k] = sums.get(k, 0.0) + v * bs
            n += bs
            scores.append(model.match_score(out).float().cpu().numpy())
            labels.append(b["label"].cpu().numpy())
    s, y = np.concatenate(scores), np.concatenate(labels)
    result = {k: v / max(n, 1) for k, v in sums.items()}
    result.update(acc=accuracy(s, y), auc=roc_auc(s, y), pairs=int(n))
    return result


def all_finite(state_dict: dict[str, torch.Tensor]) -> bool:
    """True when every floating-point tensor of ``state_dict`` holds only finite numbers."""
    return all(bool(torch.isfinite(v).all()) for v in state_dict.values() if v.is_floating_point())


LOWER_IS_BETTER = ("loss", "search_best_n_pct")  # best_metric values where lower is better


def _better(metric: str, value: float, best: float | None) -> bool:
    if value is None or not math.isfinite(value):
        return False
    if best is None:
        return True
    return value < best if metric in LOWER_IS_BETTER else value > best


def prepare_search_val(cfg: RunConfig, val_zones: list[ZoneArrays], from_root: bool) -> list | None:
    """The val zones made ready for ``train.search_val`` (None when it is not set).

    The map border left out is ``zone_margin_m``, else each dataset's ``orbital_margin_m`` (as
    the evaluation takes it), else 0 for zones given in memory.
    """
    sv = cfg.train.search_val
    if sv is None:
        return None
    from planet_nn.train.search_val import prepare

    if sv.zone_margin_m is not None or not from_root:
        margins = [sv.zone_margin_m or 0.0] * len(val_zones)
    else:
        from planet_nn.search.candidates import dataset_margins

        margins = [dataset_margins(f)[0] for f in training_roots(cfg.data.root)]
    return [prepare(z, m, sv) for z, m in zip(val_zones, margins, strict=True)]


# ----------------------------------------------------------------------------- the loop


def train(
    cfg: RunConfig,
    out_dir: str | Path,
    resume: bool = False,
    *,
    zones: tuple[ZoneArrays, ZoneArrays] | None = None,
    stop_at_step: int | None = None,
) -> Path:
    """Train ``cfg`` into ``out_dir``; return the path of ``best.pt`` (``last.pt`` if no best).

    ``zones`` = (train, val) ZoneArrays (or lists of them, one per world) replaces loading
    ``data.root`` (tests, notebooks).
    ``stop_at_step`` ends this process after that step with a checkpoint, as a pre-emption
    would; ``resume=True`` continues it.
    """
    info = init_distributed(cfg.train.device)
    threads = torch.get_num_threads()
    try:
        if cfg.train.threads:
            torch.set_num_threads(cfg.train.threads)
        best = _train(cfg, Path(out_dir), resume, zones, stop_at_step, info)
        # every rank done before the group is torn down: a rank that left while gloo still
        # sent to it aborted at exit (SIGABRT, once in 4 CI runs); on an error no barrier,
        # which could wait for a rank that died
        barrier(info)
        return best
    finally:
        torch.set_num_threads(threads)
        shutdown(info)


def _train(cfg, out, resume, zones, stop_at_step, info: DistInfo) -> Path:
    t = cfg.train
    device = info.device
    last_path, best_path = out / "last.pt", out / "best.pt"
    cfg_dict = to_dict(cfg)
    require(
        t.batch_size % (info.world_size * t.grad_accum_steps) == 0,
        f"train.batch_size ({t.batch_size}) must be divisible by world size x grad_accum_steps "
        f"({info.world_size} x {t.grad_accum_steps})",
    )
    state = None
    if resume:
        state = ckpt_io.load_checkpoint(last_path)
        ckpt_io.check_same_config(state["config"], cfg_dict, str(last_path))
    elif last_path.exists():
        raise ConfigError(
            f"{out} already holds a run (last.pt); pass --resume to continue it or choose another --out"
        )

    from planet_nn.models.registry import build_model

    torch.manual_seed(cfg.seed)
    model = build_model(cfg.model).to(device)  # before the data: a bad model config fails fast
    train_zones, val_zones = zones if zones is not None else load_zones(cfg)
    if isinstance(train_zones, ZoneArrays):
        train_zones, val_zones = [train_zones], [val_zones]
    if t.channels_last:
        model = model.to(memory_format=torch.channels_last)
    if state is not None:
        load_state_dict_checked(model, state["model"], str(last_path))
    elif t.init_from is not None:
        load_state_dict_checked(model, initial_weights(t.init_from, model), t.init_from)
    core = model
    if info.distributed:
        if t.sync_batchnorm and device.type == "cuda":
            model = torch.nn.SyncBatchNorm.convert_sync_batchnorm(model)
            core = model
        ids = [device.index] if device.type == "cuda" else None
        model = torch.nn.parallel.DistributedDataParallel(core, device_ids=ids)

    optimizer = make_optimizer(core, cfg)
    scaler = torch.amp.GradScaler("cuda") if t.amp == "fp16" else None
    amp_ctx = autocast_context(device, t.amp)
    if state is not None:
        optimizer.load_state_dict(state["optimizer"])
        if scaler is not None and state.get("scaler"):
            scaler.load_state_dict(state["scaler"])
        torch.set_rng_state(state["rng"]["torch"])

    hw = tuple(cfg.model.input_hw)
    train_ds = pair_dataset(
        train_zones,
        cfg.mode,
        cfg.data.pairs,
        hw,
        seed=cfg.seed,
        augment=cfg.data.augment,
        max_pairs=cfg.data.max_train_pairs,
    )
    val_pairs = dataclasses.replace(
        cfg.data.pairs,
        fixed=True,
        pairs_per_location=cfg.data.val_pairs_per_location or cfg.data.pairs.pairs_per_location,
        positive_fraction=cfg.data.val_positive_fraction or cfg.data.pairs.positive_fraction,
    )
    val_ds = pair_dataset(
        val_zones, cfg.mode, val_pairs, hw, seed=cfg.seed + 1, max_pairs=cfg.data.max_val_pairs
    )
    per_rank = t.batch_size // info.world_size
    loader = make_loader(
        train_ds,
        per_rank,
        shuffle=True,
        seed=cfg.seed,
        rank=info.rank,
        world_size=info.world_size,
        num_workers=cfg.data.num_workers,
        world_batches=cfg.data.world_batches,
    )
    val_loader = make_loader(
        val_ds,
        t.val_batch_size,
        shuffle=False,
        seed=cfg.seed,
        drop_last=False,
        num_workers=cfg.data.num_workers,
    )
    steps_per_epoch = len(loader.sampler) // per_rank  # world batches drop each world's last partial one
    if steps_per_epoch == 0:
        raise ConfigError(
            f"zone {train_zones[0].zone!r} gives {len(train_ds)} training pairs, fewer than one global batch "
            f"of {t.batch_size}; lower train.batch_size or raise data.pairs.pairs_per_location"
        )

    miner = None
    if cfg.data.hard_negatives is not None:
        from planet_nn.train.mining import HardNegativeMiner

        miner = HardNegativeMiner(
            cfg.data.hard_negatives, train_zones, hw, device, progress=t.progress and info.is_main
        )
        if state is not None and state.get("mined"):
            miner.load_state(state["mined"])
            miner.apply(train_ds)

    teacher = None
    if t.distill is not None:
        from planet_nn.train.distill import Teacher

        teacher = Teacher(t.distill, cfg.model.in_channels)

    from_root = zones is None and not cfg.data.synthetic
    searches = prepare_search_val(cfg, val_zones, from_root) if info.is_main else None

    step = int(state["step"]) if state is not None else 0
    best = dict(state["best"]) if state is not None else {"metric": t.best_metric, "value": None, "step": 0}
    last_val: dict[str, float] = dict(state.get("val", {})) if state is not None else {}
    if info.is_main:
        out.mkdir(parents=True, exist_ok=True)
        ckpt_io.clean_stale_tmp(out)
        save_config(cfg, out / "config.yaml")
    log = MetricsLog(out / "metrics.jsonl", enabled=info.is_main, keep_until_step=step if resume else None)

    def snapshot() -> dict[str, Any]:
        return {
            "version": planet_nn.__version__,
            "config": cfg_dict,
            "model": ckpt_io.cpu_state_dict(core),
            "optimizer": optimizer.state_dict(),
            "schedule": {
                "step": step,
                "base_lr": t.lr,
                "min_lr": t.min_lr,
                "warmup_steps": t.warmup_steps,
                "total_steps": t.steps,
            },
            "scaler": scaler.state_dict() if scaler is not None else {},
            "mined": miner.state() if miner is not None else {},
            "step": step,
            "best": dict(best),
            "val": dict(last_val),
            "rng": {
                "torch": torch.get_rng_state(),
                "cuda": torch.cuda.get_rng_state_all() if device.type == "cuda" else [],
            },
        }

    bar = tqdm(
        total=t.steps, initial=step, disable=not (info.is_main and t.progress), desc="train", unit="step"
    )
    accum = t.grad_accum_steps
    skipped = 0  # non-finite steps in a row
    end = t.steps if stop_at_step is None else min(t.steps, stop_at_step)
    model.train()
    tic = time.perf_counter()
    while step < end:
        epoch, within = divmod(step, steps_per_epoch)
        if miner is not None and miner.due(epoch):
            record = miner.mine(core, epoch)
            miner.apply(train_ds)
            log.write({"step": step, "split": "mine", **record})
            tic = time.perf_counter()  # the round is not training time
        set_loader_epoch(loader, epoch, start_batch=within)
        for batch in loader:
            lr = lr_at(step, t.lr, t.warmup_steps, t.steps, t.min_lr)
            for group in optimizer.param_groups:
                group["lr"] = lr
            optimizer.zero_grad(set_to_none=True)
            sums: dict[str, float] = {}
            for m in range(accum):
                micro = {k: v[m::accum] for k, v in batch.items()}
                b = _to_device(micro, device, t.channels_last)
                torch.manual_seed(micro_seed(cfg.seed, step, info.rank * accum + m))
                sync = model.no_sync() if info.distributed and m < accum - 1 else contextlib.nullcontext()
                with sync:
                    hard_maps = _valid_hard_maps(b)
                    with amp_ctx:
                        outputs = model(b["query"], b["map"], hard_maps)
                    outputs = {k: v.float() for k, v in outputs.items()}
                    loss, metrics = core.loss(outputs, b)
                    if teacher is not None:
                        loss, metrics = distilled(loss, metrics, outputs, b, hard_maps, teacher, cfg)
                    loss = loss / accum
                    (scaler.scale(loss) if scaler is not None else loss).backward()
                for k, v in metrics.items():
                    sums[k] = sums.get(k, 0.0) + v / accum
            if scaler is not None:
                scaler.unscale_(optimizer)
            # max_norm inf measures without clipping (the grads are multiplied by exactly 1)
            grad_norm = float(torch.nn.utils.clip_grad_norm_(core.parameters(), t.grad_clip or math.inf))
            finite = math.isfinite(grad_norm) and math.isfinite(sums.get("loss", 0.0))
            if info.distributed:  # every rank must take the same decision
                finite = mean_over_ranks({"finite": float(finite)}, info)["finite"] == 1.0
            if scaler is not None:
                scaler.step(optimizer)  # skips a step with inf/nan grads itself and lowers the scale
                scaler.update()
            elif finite:
                optimizer.step()
            skipped = 0 if finite else skipped + 1
            if skipped > t.max_skipped_steps:
                kept = (
                    f"{last_path} holds the last finite state" if last_path.exists() else "nothing was saved"
                )
                raise TrainingError(
                    f"training stopped at step {step + 1}: the loss or gradient was not finite in "
                    f"{skipped} steps in a row (loss {sums.get('loss', float('nan')):g}, grad norm "
                    f"{grad_norm:g}); lower train.lr (now {t.lr:g}) or raise train.max_skipped_steps; "
                    f"{kept}"
                )
            step += 1
            bar.update(1)

            if step % t.log_every == 0 or step == t.steps:
                record = mean_over_ranks(sums, info)
                if info.is_main:
                    pairs_s = t.batch_size * t.log_every / max(time.perf_counter() - tic, 1e-9)
                    log.write(
                        {
                            "step": step,
                            "split": "train",
                            "lr": lr,
                            "grad_norm": grad_norm,
                            "skipped": skipped,
                            **record,
                            "pairs_per_s": pairs_s,
                        }
                    )
                    bar.set_postfix(loss=f"{record.get('loss', float('nan')):.4f}")
                tic = time.perf_counter()

            validate = step % t.val_every == 0 or step == t.steps
            if validate and info.is_main:
                last_val = evaluate(core, val_loader, device, amp_ctx, t.channels_last)
                if searches is not None and (step % t.search_val.every == 0 or step == t.steps):
                    from planet_nn.train.search_val import search_best_n

                    last_val.update(search_best_n(core, searches, t.search_val, hw[0]))
                log.write({"step": step, "split": "val", **last_val})
                plot_run(out)
                ok = math.isfinite(last_val.get("loss", 0.0)) and all_finite(core.state_dict())
                if ok and _better(t.best_metric, last_val.get(t.best_metric), best["value"]):
                    best = {"metric": t.best_metric, "value": float(last_val[t.best_metric]), "step": step}
                    ckpt_io.save_checkpoint(best_path, snapshot())
            if info.is_main and (step % t.ckpt_every == 0 or step == end or validate):
                ckpt_io.save_checkpoint(last_path, snapshot())
            if info.is_main and t.keep_every and step % t.keep_every == 0:
                ckpt_io.save_checkpoint(out / f"step_{step:06d}.pt", snapshot())
            if step >= end:
                break
    bar.close()
    return best_path if best_path.exists() else last_path
