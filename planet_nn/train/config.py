"""The run config of ``planet-nn train``: ``seed``, ``model:``, ``train:`` and ``data:`` sections.

``model:`` is :class:`planet_nn.models.config.ModelConfig`; ``train:`` is :class:`TrainConfig`
(optimiser, schedule, precision, validation, checkpoints); ``data:`` is
:class:`TrainDataConfig` (dataset folder, zones, pair sampling, augmentation).
``train.batch_size`` is the *global* batch: it is split over ranks and then over
``grad_accum_steps`` micro-batches, so one config means the same arithmetic on any number of
processes.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar, Literal

from planet_nn.config import require
from planet_nn.data.augment_config import AugmentConfig
from planet_nn.data.pairs import PairConfig
from planet_nn.data.twin_offsets import TwinOffsetConfig
from planet_nn.models.config import ModelConfig


@dataclasses.dataclass
class SearchValConfig:
    """The evaluation's Best-N search over each val zone during training (``train.search_val``).

    The whole val zone's map windows on a ``step_m`` grid are the candidates and up to
    ``num_queries`` of its locations the queries (the ``planet-nn evaluate`` protocol).
    """

    every: int = 2000  # search every this many steps (a multiple of val_every) and after the last
    distance_m: float = 5.0  # Best N within this distance of the truth, metres
    step_m: float = 5.0  # spacing of the candidate windows, metres (the evaluation's grid.step_m)
    num_queries: int = 300  # val locations searched per zone (drawn as the evaluation draws them)
    seed: int = 0  # seed of the query draw (the evaluation's seed)
    zone_margin_m: float | None = None  # map border left out; null = the dataset's orbital_margin_m
    batch_size: int = 256  # candidate windows per forward while building the index

    def __post_init__(self) -> None:
        require(self.every >= 1, "train.search_val.every must be >= 1")
        require(self.step_m > 0, "train.search_val.step_m must be positive")
        # a truth between grid centres then always has a candidate within distance_m
        require(
            self.distance_m >= self.step_m * 0.7072,
            f"train.search_val.distance_m ({self.distance_m:g}) must be at least step_m / sqrt(2) "
            f"({self.step_m * 0.7072:.2f}): a truth between grid points would have no candidate that near",
        )
        require(self.num_queries >= 1, "train.search_val.num_queries must be >= 1")
        require(self.zone_margin_m is None or self.zone_margin_m >= 0, "train.search_val.zone_margin_m >= 0")
        require(self.batch_size >= 1, "train.search_val.batch_size must be >= 1")


@dataclasses.dataclass
class DistillConfig:
    """A teacher whose in-batch scores the student learns (``train.distill``, v0 contrastive;
    planet_nn.train.distill)."""

    teacher: str = ""  # exported v0 model folder or ensemble folder (planet-nn export / ensemble)
    weight: float = 0.5  # share of the loss from the teacher; 1 - weight stays InfoNCE on the labels
    temperature: float | None = None  # softmax temperature of both score rows; null = model.temperature
    threads: int = 1  # onnxruntime threads of the teacher

    def __post_init__(self) -> None:
        require(bool(self.teacher), "train.distill.teacher must name an exported model or ensemble folder")
        require(0.0 <= self.weight <= 1.0, f"train.distill.weight must be in [0, 1], got {self.weight}")
        require(
            self.temperature is None or self.temperature > 0,
            f"train.distill.temperature must be positive, got {self.temperature}",
        )
        require(self.threads >= 0, "train.distill.threads must be >= 0")


@dataclasses.dataclass
class TrainConfig:
    """Optimisation, precision, validation and checkpointing (the ``train:`` section)."""

    steps: int = 2000  # optimiser steps in the whole run
    batch_size: int = 32  # global batch: pairs per optimiser step over all ranks together
    grad_accum_steps: int = 1  # micro-batches per rank per step (each rank's batch split strided)
    lr: float = 1e-3  # peak learning rate of AdamW
    min_lr: float = 1e-5  # learning rate at the end of the cosine decay
    warmup_steps: int = 100  # linear warm-up steps before the cosine decay
    weight_decay: float = 0.05  # AdamW decoupled weight decay (not on biases and norm layers)
    betas: tuple[float, float] = (0.9, 0.999)  # AdamW betas
    grad_clip: float = 1.0  # clip the global gradient norm to this (0 = no clipping)
    max_skipped_steps: int = (
        20  # a step with a non-finite loss or gradient is skipped; stop after this many in a row
    )
    amp: Literal["none", "bf16", "fp16"] = "none"  # autocast precision; fp16 (with GradScaler) CUDA only
    channels_last: bool = False  # channels_last memory format (with bf16 on CPU: 3-4x faster here)
    device: str = "auto"  # "cpu", "cuda" or "auto" (cuda when available); torchrun ranks use their GPU
    threads: int = 0  # torch CPU threads per process (0 = leave torch's default)
    sync_batchnorm: bool = False  # CUDA multi-GPU only: batch-norm statistics over all ranks
    val_every: int = 200  # validate every this many steps (and after the last step)
    val_batch_size: int = 64  # pairs per validation batch
    ckpt_every: int = 200  # write last.pt every this many steps (and after the last step)
    # also keep step_<N>.pt every this many steps (0 = none): checkpoints to choose between
    # later on another validation config (e.g. the selection family), never on a held-out set
    keep_every: int = 0
    log_every: int = 10  # write a training record to metrics.jsonl every this many steps
    # validation metric that selects best.pt; search_best_n_pct needs search_val (lower is better)
    best_metric: Literal["auc", "loss", "acc", "search_best_n_pct"] = "auc"
    # a sliding-window search over each val zone every few steps, as planet-nn evaluate runs it
    # (planet_nn.train.search_val); null = pair metrics only
    search_val: SearchValConfig | None = None
    # learn an exported model's (an ensemble's) in-batch scores as well as the labels; null = labels only
    distill: DistillConfig | None = None
    progress: bool = True  # show a tqdm progress bar (rank 0)
    # start from these weights instead of a random init: a training checkpoint (.pt) or an
    # exported v0 folder (its graphs' weights, models/onnx_weights.py); the optimiser starts
    # afresh. null = random init
    init_from: str | None = None

    # added after configs were saved: left out of the saved config while at their default
    LATER_DEFAULTS: ClassVar[dict[str, Any]] = {"init_from": None}

    def __post_init__(self) -> None:
        require(self.steps >= 1, f"train.steps must be >= 1, got {self.steps}")
        require(self.batch_size >= 1, f"train.batch_size must be >= 1, got {self.batch_size}")
        require(self.grad_accum_steps >= 1, "train.grad_accum_steps must be >= 1")
        require(self.lr > 0, f"train.lr must be positive, got {self.lr}")
        require(0 <= self.min_lr <= self.lr, "train.min_lr must be in [0, train.lr]")
        require(self.warmup_steps >= 0, "train.warmup_steps must be >= 0")
        require(self.weight_decay >= 0, "train.weight_decay must be >= 0")
        require(all(0 <= b < 1 for b in self.betas), "train.betas must be in [0, 1)")
        require(self.grad_clip >= 0, "train.grad_clip must be >= 0")
        require(self.max_skipped_steps >= 0, "train.max_skipped_steps must be >= 0")
        require(
            self.device in ("cpu", "cuda", "auto"),
            f"train.device must be cpu, cuda or auto, got {self.device!r}",
        )
        require(self.threads >= 0, "train.threads must be >= 0")
        require(self.keep_every >= 0, "train.keep_every must be >= 0 (0 keeps no step checkpoints)")
        for name in ("val_every", "val_batch_size", "ckpt_every", "log_every"):
            require(getattr(self, name) >= 1, f"train.{name} must be >= 1")
        require(
            self.best_metric != "search_best_n_pct" or self.search_val is not None,
            "train.best_metric: search_best_n_pct needs a train.search_val section (e.g. {every: 2000})",
        )
        require(
            self.search_val is None or self.search_val.every % self.val_every == 0,
            "train.search_val.every must be a multiple of train.val_every (the search runs at a validation)",
        )


@dataclasses.dataclass
class HardNegativeConfig:
    """Negatives mined from the zone map by the model itself (``data.hard_negatives``, v0 contrastive).

    At the start of a mining epoch the model scores every location's top-down query against
    windows of its zone's map on a ``grid_m`` grid; the ``top_k`` best-scoring windows that do
    not overlap the location's square become its mined negatives until the next mining, and
    every positive pair carries one of them (``planet_nn.train.mining``).
    """

    start_epoch: int = 1  # first epoch that mines (before it, random negatives: a random model mines noise)
    every_epochs: int = 1  # mine again every this many epochs
    grid_m: float = 10.0  # spacing of the map windows searched, metres
    top_k: int = 8  # mined negatives kept per location; each epoch's positive pair draws one
    batch_size: int = 256  # images per forward while mining

    def __post_init__(self) -> None:
        require(self.start_epoch >= 0, "data.hard_negatives.start_epoch must be >= 0")
        require(self.every_epochs >= 1, "data.hard_negatives.every_epochs must be >= 1")
        require(self.grid_m > 0, "data.hard_negatives.grid_m must be positive")
        require(self.top_k >= 1, "data.hard_negatives.top_k must be >= 1")
        require(self.batch_size >= 1, "data.hard_negatives.batch_size must be >= 1")


@dataclasses.dataclass
class TrainDataConfig:
    """Where the pairs come from (the ``data:`` section)."""

    root: str | list[str] = "data/luna_tiny"  # dataset folder, suite folder (multi-world) or a list of them
    train_zone: str = "train"  # zone whose locations are trained on
    val_zone: str = "val"  # zone whose locations are validated on
    verify: bool = True  # check every shard's sha256 when loading
    max_train_pairs: int | None = None  # use only the first N pairs of each epoch (null = all)
    # train on the first N shards of each train zone only (null = all): with rover_blocks a
    # sub-area of the zone, for training-size ablations or a zone still being generated
    train_shards: int | None = None
    max_val_pairs: int | None = 1024  # validate on the first N pairs of the fixed val table (null = all)
    val_pairs_per_location: int | None = None  # pairs per val location (null = pairs.pairs_per_location)
    val_positive_fraction: float | None = (
        None  # share of matches among val pairs (null = pairs.positive_fraction)
    )
    num_workers: int = 0  # DataLoader worker processes per rank
    world_batches: bool = False  # every training batch from one world (in-batch negatives share its sun)
    pairs: PairConfig = dataclasses.field(default_factory=PairConfig)  # pair sampling
    augment: AugmentConfig = dataclasses.field(default_factory=AugmentConfig)  # photometric augmentation
    synthetic: bool = False  # ignore root and train on synthetic zones (tests, benchmarks, smoke runs)
    synthetic_locations: int = 256  # locations per synthetic zone
    # v1: twin renders at offsets from every location (matches and 10-30 m near misses),
    # rendered once into DATA/cache/twin_offsets/; null = pair with other locations' stored views
    twin_offsets: TwinOffsetConfig | None = None
    # v0 contrastive: negatives the model itself confuses with the truth, mined from the zone
    # map every few epochs (null = random / near / look-alike negatives only)
    hard_negatives: HardNegativeConfig | None = None

    def __post_init__(self) -> None:
        require(bool(self.root), "data.root must name the dataset folder (or a list of folders)")
        require(self.num_workers >= 0, "data.num_workers must be >= 0")
        require(
            self.max_train_pairs is None or self.max_train_pairs >= 1, "data.max_train_pairs must be >= 1"
        )
        require(self.max_val_pairs is None or self.max_val_pairs >= 1, "data.max_val_pairs must be >= 1")
        require(self.synthetic_locations >= 2, "data.synthetic_locations must be >= 2")
        require(
            self.val_positive_fraction is None or 0 < self.val_positive_fraction < 1,
            "data.val_positive_fraction must be in (0, 1): validation needs matches and non-matches",
        )
        require(
            self.val_pairs_per_location is None or self.val_pairs_per_location >= 1,
            "data.val_pairs_per_location must be >= 1 (or null)",
        )


@dataclasses.dataclass
class RunConfig:
    """A whole training run: what ``configs/model/*.yaml`` hold."""

    seed: int = 0  # seed of model init, pair sampling, augmentation, data order and dropout
    model: ModelConfig = dataclasses.field(default_factory=ModelConfig)  # the network
    train: TrainConfig = dataclasses.field(default_factory=TrainConfig)  # the optimisation
    data: TrainDataConfig = dataclasses.field(default_factory=TrainDataConfig)  # the pairs

    def __post_init__(self) -> None:
        augment = self.data.augment
        turned = augment.paired_mirror_deg is not None or augment.paired_rotation_deg > 0
        turns_squares = augment.paired_dihedral or turned
        require(
            not (turns_squares and self.mode == "v1"),
            "data.augment.paired_dihedral, paired_mirror_deg and paired_rotation_deg turn top-down squares "
            "(v0); v1 pairs are perspective views",
        )
        require(
            self.data.twin_offsets is None or self.mode == "v1",
            "data.twin_offsets renders twin views for v1 pairs; a v0 (matchnet) run does not use them",
        )
        require(
            self.data.hard_negatives is None or (self.mode == "v0" and self.model.objective == "contrastive"),
            "data.hard_negatives mines extra InfoNCE negatives: it needs a matchnet with "
            "model.objective: contrastive",
        )
        require(
            self.train.distill is None or (self.mode == "v0" and self.model.objective == "contrastive"),
            "train.distill learns a teacher's in-batch score rows through the InfoNCE embeddings: it "
            "needs a matchnet with model.objective: contrastive",
        )
        require(
            self.train.search_val is None
            or (self.mode == "v0" and self.model.input_hw[0] == self.model.input_hw[1]),
            "train.search_val searches top-down queries over the orbital map: it needs a v0 model "
            "(matchnet) with a square model.input_hw",
        )
        want = 1 if self.mode == "v0" else 4
        require(
            self.model.in_channels == want,
            f"model.in_channels must be {want} for {self.model.name} ({self.mode} pairs give "
            f"{'one grey top-down image' if want == 1 else '4 stacked views'} per side), "
            f"got {self.model.in_channels}",
        )

    @property
    def mode(self) -> str:
        """Pair mode the model trains on: "v0" (MatchNet) or "v1" (MatchOffsetNet)."""
        return "v1" if self.model.name == "matchoffsetnet" else "v0"
