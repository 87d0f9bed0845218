"""Configs of the search room: candidate grid, sliding-window search, hybrid search, evaluation.

Every field has a default and a comment; ranges are checked in ``__post_init__``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

from planet_nn.config import require

METHODS = ("model", "sad", "ssd", "ncc", "random")
SUN_ALIGN_ROTATIONS = ("quarter", "exact")  # how sun alignment turns query and windows


def is_heading_step(step_deg: float) -> bool:
    """Whether ``step_deg`` is a heading alignment's bin: 0 (no bins, the heading itself) or a
    step that divides 90 deg (1, 2, 3, 5, 6, 9, 10, 15, 18, 30, 45, 90), so every quarter turn
    of a bin is a bin too."""
    step = float(step_deg)
    return step == 0.0 or (0.0 < step <= 90.0 and abs(90.0 / step - round(90.0 / step)) < 1e-9)


# A rotation look turns the light with the images; past this the model would see a sun from
# where no training family lit its maps (the two-sun family's azimuths lie within 45 deg of
# its mean). Rotation looks: search/looks.py.
MAX_ROTATION_LOOK_DEG = 45.0
# what every refusal of rotation looks' angles says
ROTATION_LOOKS_RULE = (
    f"each angle once, in (0, {MAX_ROTATION_LOOK_DEG:g}] deg (each gives the looks +a and -a)"
)


def are_rotation_looks(angles_deg: list[float]) -> bool:
    """Whether ``angles_deg`` are rotation looks' angles: each finite, in (0,
    ``MAX_ROTATION_LOOK_DEG``] and given once (each stands for the looks +a and -a)."""
    angles = [float(a) for a in angles_deg]
    in_range = all(math.isfinite(a) and 0.0 < a <= MAX_ROTATION_LOOK_DEG for a in angles)
    return in_range and len(set(angles)) == len(angles)


@dataclasses.dataclass
class GridConfig:
    """A regular grid of square candidate windows over a map region."""

    window_m: float = 50.0  # side of one candidate window, metres (thesis: 50 m)
    step_m: float = 5.0  # distance between neighbouring window centres, metres (thesis: 5 m)

    def __post_init__(self) -> None:
        require(self.window_m > 0, f"grid.window_m must be positive, got {self.window_m}")
        require(self.step_m > 0, f"grid.step_m must be positive (e.g. 5), got {self.step_m}")


@dataclasses.dataclass
class SlidingConfig:
    """Sliding-window search over a map index."""

    top_n: int = 100  # number of places returned per query
    nms_radius_m: float = 0.0  # returned places are at least this far apart; 0 = no suppression
    chunk_rows: int = 2048  # candidates scored per chunk (docs/design.md: ~2048 avoids big temporaries)
    batch_size: int = 32  # candidate windows per forward when building an index

    def __post_init__(self) -> None:
        require(self.top_n >= 1, f"search.top_n must be at least 1, got {self.top_n}")
        require(self.nms_radius_m >= 0, f"search.nms_radius_m must be >= 0, got {self.nms_radius_m}")
        require(self.chunk_rows >= 1, f"search.chunk_rows must be at least 1, got {self.chunk_rows}")
        require(self.batch_size >= 1, f"search.batch_size must be at least 1, got {self.batch_size}")


@dataclasses.dataclass
class HybridConfig:
    """Hybrid search for v1 (thesis 4.4.1.4): uniform sampling, then proximity search."""

    density_step_m: float = 20.0  # spacing d of the uniform first-pass candidates, metres
    top_n: int = 5  # first-pass candidates refined by proximity search
    ring_m: float = 2.0  # spacing of the extra candidates rendered around each predicted point
    ring_points: int = 4  # extra candidates per step (0, 4 or 8 around the predicted point)
    max_iterations: int = 8  # proximity steps per refined candidate at most
    min_improvement: float = 1e-4  # stop when the best score grows by less than this
    max_offset_m: float = 30.0  # predicted offsets are clipped to this length, metres
    start_nms_m: float = 0.0  # refined first-pass candidates are at least this far apart; 0 = plain top n

    def __post_init__(self) -> None:
        require(self.density_step_m > 0, f"hybrid.density_step_m must be positive, got {self.density_step_m}")
        require(self.top_n >= 1, f"hybrid.top_n must be at least 1, got {self.top_n}")
        require(self.ring_m > 0, f"hybrid.ring_m must be positive, got {self.ring_m}")
        require(
            self.ring_points in (0, 4, 8), f"hybrid.ring_points must be 0, 4 or 8, got {self.ring_points}"
        )
        require(self.max_iterations >= 1, f"hybrid.max_iterations must be >= 1, got {self.max_iterations}")
        require(self.min_improvement >= 0, f"hybrid.min_improvement must be >= 0, got {self.min_improvement}")
        require(self.max_offset_m > 0, f"hybrid.max_offset_m must be positive, got {self.max_offset_m}")
        require(self.start_nms_m >= 0, f"hybrid.start_nms_m must be >= 0, got {self.start_nms_m}")


@dataclasses.dataclass
class RegionConfig:
    """One search region of an evaluation."""

    name: str = "sub300"  # label used in tables, JSON keys and file names
    size_m: float | None = 300.0  # side of a square region centred on the zone; null = whole map
    step_m: float | None = None  # grid step for this region; null = grid.step_m
    num_queries: int = 50  # test locations evaluated in this region (thesis: 50 and 300)

    def __post_init__(self) -> None:
        require(
            bool(self.name) and self.name.isidentifier(), f"region name must be a word, got {self.name!r}"
        )
        require(self.size_m is None or self.size_m > 0, f"region {self.name}: size_m must be positive")
        require(self.step_m is None or self.step_m > 0, f"region {self.name}: step_m must be positive")
        require(self.num_queries >= 1, f"region {self.name}: num_queries must be at least 1")


@dataclasses.dataclass
class V1EvalConfig:
    """The v1 part of ``planet-nn evaluate``: pre-rendered first pass and hybrid search."""

    candidates: str | None = None  # candidate file (planet-nn candidates); null = <out>/candidates_<zone>.npz
    step_m: float = 5.0  # density d of the first-pass candidates when the file is rendered here, metres
    part_size: int = 64  # candidates per resumable part when the file is rendered here
    hybrid: HybridConfig = dataclasses.field(default_factory=HybridConfig)  # proximity search (4.4.1.4)
    hybrid_queries: int | None = None  # queries that also get the hybrid search (first ones); null = all
    tracks_queries: int = 3  # queries whose refinement tracks are drawn (tracks_<region>.png)

    def __post_init__(self) -> None:
        require(self.step_m > 0, f"v1.step_m must be positive (e.g. 5), got {self.step_m}")
        require(self.part_size >= 1, f"v1.part_size must be >= 1, got {self.part_size}")
        require(
            self.hybrid_queries is None or self.hybrid_queries >= 0,
            f"v1.hybrid_queries must be >= 0 or null, got {self.hybrid_queries}",
        )
        require(self.tracks_queries >= 0, f"v1.tracks_queries must be >= 0, got {self.tracks_queries}")


@dataclasses.dataclass
class EvalConfig:
    """``planet-nn evaluate``: Best-N evaluation of a model against classical baselines."""

    dataset: str = "DATA"  # dataset root written by `planet-nn generate`
    zone: str = "test"  # zone of the dataset to evaluate on
    out: str = "runs/eval"  # output folder (JSON, PNG figures, resolved config)
    methods: list[str] = dataclasses.field(
        default_factory=lambda: list(METHODS)
    )  # model, sad, ssd, ncc, random
    grid: GridConfig = dataclasses.field(default_factory=GridConfig)  # candidate windows
    search: SlidingConfig = dataclasses.field(default_factory=SlidingConfig)  # sliding-window search
    regions: list[RegionConfig] = dataclasses.field(
        default_factory=lambda: [RegionConfig(), RegionConfig(name="zone", size_m=None, num_queries=300)]
    )  # thesis: a 300 m sub-region and the whole zone
    distances_m: list[float] = dataclasses.field(
        default_factory=lambda: [0.0, 2.5, 5.0, 7.5, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0, 50.0]
    )  # d values of the Best-N curve, metres
    input_px: int = 224  # side of the model's input image; candidate windows are resized to it
    overlay_queries: int = 3  # queries drawn in the top-N overlay figure (thesis fig. 4.9)
    overlay_top_n: int = 10  # squares drawn per query in the overlay
    seed: int = 0  # query selection and the random baseline
    index_dir: str | None = None  # where map indexes are cached; null = <out>/index
    zone_margin_m: float | None = None  # map margin around the zone; null = DATA/config.yaml orbital_margin_m
    sun_align: bool = False  # turn query + map windows toward the model's sun (search/sun_align.py)
    model_sun_azimuth_deg: float | None = None  # the model's training sun azimuth; null = its model card
    # quarter: np.rot90 turns (light within 45 deg of the model's); exact: turned by the angle
    # itself, windows resampled from the map and queries reprojected (search/sun_rotation.py)
    sun_align_rotation: str = "quarter"
    # turn each query and its windows by the rover's heading modulo 90 deg, so its cameras lie
    # along the image axes as in a training set of rovers facing north (search/sun_rotation.py)
    heading_align: bool = False
    # heading alignment's turn rounded to a multiple of this (0 = the heading itself): one map
    # index per bin, 90 / step of them, instead of one per heading (search/sun_rotation.py)
    heading_step_deg: float = 0.0
    mirror: bool = False  # also score each pair mirrored across the model's sun line (search/mirrored.py)
    # also score each pair turned by +a and -a deg for every a here, rank by the mean of the
    # looks (search/looks.py); [] = off
    rotation_looks_deg: list[float] = dataclasses.field(default_factory=list)
    v1: V1EvalConfig | None = None  # evaluate a v1 model (4 views vs twin views); null = v0
    v0_model: str | None = None  # v1 evaluations: a v0 checkpoint or export for the v0 row (or --v0-model)
    keep_scores: bool = True  # write scores_<region>.npz: every method's (Q, N) scores, 4 bytes each
    refine_top: int = 0  # re-rank the model's top K places by the best window in each cell; 0 = off
    refine_divisions: int = 3  # sub-cell windows per cell side (odd): a fine grid at grid.step_m / this
    figures: bool = True  # draw the PNG figures; false where only results.json is read (selection)

    # added after results were published: left out of the saved config while at their default
    LATER_DEFAULTS: ClassVar[dict[str, Any]] = {
        "v1": None,
        "v0_model": None,
        "keep_scores": True,
        "mirror": False,
        "rotation_looks_deg": [],
        "refine_top": 0,
        "refine_divisions": 3,
        "figures": True,
        "sun_align_rotation": "quarter",
        "heading_align": False,
        "heading_step_deg": 0.0,
    }

    def __post_init__(self) -> None:
        for m in self.methods:
            require(m in METHODS, f"unknown method {m!r} in methods; choose from {list(METHODS)}")
        require(len(self.methods) > 0, "methods must name at least one of " + ", ".join(METHODS))
        require(len(self.regions) > 0, "regions must hold at least one region")
        names = [r.name for r in self.regions]
        require(len(set(names)) == len(names), f"region names must be unique, got {names}")
        require(all(d >= 0 for d in self.distances_m), "distances_m must be >= 0")
        require(
            5.0 in self.distances_m and 10.0 in self.distances_m,
            f"distances_m must include 5 and 10 (recall radii), got {self.distances_m}",
        )
        require(self.input_px >= 16, f"input_px must be at least 16, got {self.input_px}")
        require(self.overlay_queries >= 0, "overlay_queries must be >= 0")
        require(self.overlay_top_n >= 1, "overlay_top_n must be at least 1")
        require(self.zone_margin_m is None or self.zone_margin_m >= 0, "zone_margin_m must be >= 0")
        require(
            self.sun_align_rotation in SUN_ALIGN_ROTATIONS,
            f"sun_align_rotation must be one of {list(SUN_ALIGN_ROTATIONS)}, got {self.sun_align_rotation!r}",
        )
        require(
            self.sun_align or self.sun_align_rotation == "quarter",
            "sun_align_rotation: exact turns the sun alignment's way of turning; set sun_align: true too",
        )
        require(
            not (self.heading_align and self.sun_align_rotation == "exact"),
            "heading_align turns by the rover's heading; it cannot go with sun_align_rotation: exact",
        )
        require(
            is_heading_step(self.heading_step_deg),
            f"heading_step_deg must be 0 or divide 90 deg (e.g. 5, 10, 15), got {self.heading_step_deg:g}",
        )
        require(
            self.heading_step_deg == 0.0 or self.heading_align,
            "heading_step_deg rounds the heading alignment's turn; set heading_align: true too",
        )
        require(
            are_rotation_looks(self.rotation_looks_deg),
            f"rotation_looks_deg: {ROTATION_LOOKS_RULE}, got {self.rotation_looks_deg}",
        )
        require(self.refine_top >= 0, f"refine_top must be >= 0 (0 = off), got {self.refine_top}")
        require(
            self.refine_divisions >= 3 and self.refine_divisions % 2 == 1,
            f"refine_divisions must be odd and at least 3, got {self.refine_divisions}",
        )
