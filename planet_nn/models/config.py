"""``ModelConfig``: the ``model:`` section of a training config, plus named presets.

Defaults reproduce the thesis's v0 network (PLaNNet, section 4.3.1.3) except that the
backbone trains from scratch (no weights can be downloaded here) and sees one grey channel.
``PRESETS`` holds the recommended blocks for ``configs/model/{v0,v0_tiny,v1,v1_tiny}.yaml``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar, Literal

from planet_nn.config import from_dict, require


@dataclasses.dataclass
class ModelConfig:
    """Architecture and loss of a Siamese matcher; see ``planet_nn.models.registry``."""

    name: str = "matchnet"  # registered model (models.registry): "matchnet" (v0), "matchoffsetnet" (v1)
    depth: int = 50  # pre-activation ResNet depth: 18 or 34 (basic blocks), 50 (bottleneck)
    width: float = 1.0  # channel multiplier of the backbone (1.0 = standard ResNet widths)
    in_channels: int = 1  # channels per side: 1 (grey v0 top-down image) or 4 (v1: 4 stacked views)
    input_hw: tuple[int, int] = (224, 224)  # (height, width) px of each side's image
    grey_to_rgb: bool = False  # v0: replicate the grey channel to 3 (ImageNet weights expect RGB)
    input_mean: float = 0.5  # images in [0, 1] are standardised as (x - mean) / std before the net
    input_std: float = 0.25  # see input_mean
    # "fixed": (x - input_mean) / input_std; "image": each image to zero mean, unit std over
    # its imaged (non-zero) pixels, unimaged pixels to 0, so exposure and contrast drop out;
    # "image_all": the same over every pixel (v0: an orbital shadow clipped to 0 stays dark)
    input_norm: Literal["fixed", "image", "image_all"] = "fixed"
    shared_towers: bool = False  # one backbone for query and map (True) or one per side (False)
    pool_grid: int = 1  # final pooling: 1 = global average (thesis); g = g x g layout kept (D = C g^2)
    head_dim: int = 256  # hidden units of the head's first layer (thesis: 256)
    dropout: float = 0.3  # dropout after the head's hidden layer (thesis: 30%)
    objective: Literal["classifier", "contrastive"] = "classifier"  # thesis CE head or InfoNCE
    temperature: float = 0.07  # InfoNCE softmax temperature (contrastive only)
    embed_dim: int = 128  # size of the normalised embedding (contrastive only)
    offset_loss_weight: float = 1.0  # v1: weight of the smooth-L1 offset loss on matching pairs
    match_radius_m: float = 5.0  # v1: offsets are predicted in units of this radius (output scale)
    stem_channels: int = 32  # v1: channels of the learned stem's hidden conv layers
    stem_stride: int = 1  # v1: stride of the stem's first conv (2 halves large views' resolution)
    stem_out_channels: int = 3  # v1: channels the stem hands the backbone (3 = RGB, for weights)
    # v1: how the 4 views meet the backbone. "stacked": as 4 channels of one image through a
    # learned stem (global features); "strip": each view through the backbone on its own (a
    # batch of 4), the feature maps pooled to strip_rows x strip_cols per view and laid side
    # by side in azimuth order, so what lies where around the rover survives to the head
    view_layout: Literal["stacked", "strip"] = "stacked"
    strip_rows: int = 1  # v1 strip: feature rows kept per view (1 = pooled over elevation)
    strip_cols: int = 4  # v1 strip: feature columns kept per view (azimuth sectors)
    offset_hidden: int = 0  # v1: a second hidden layer of this size before the offset output (0 = none)
    # v1 offset head: "mlp" on the head's hidden layer (W_q f_q + W_m f_m), "correlation" of
    # the two feature panoramas over shifts of up to corr_rows x corr_cols, or "disparity": each
    # view's shift between the two sides, per cell of a grid, by a soft-argmax over shifts of up
    # to disp_rows x disp_cols, then an MLP (strip layout only, both)
    offset_head: Literal["mlp", "correlation", "disparity"] = "mlp"
    corr_rows: int = 1
    corr_cols: int = 2
    # which backbone stage's map the correlation compares: 4 = the final one (stride 32, the
    # strip), 1, 2 or 3 = a finer one (stride 4 / 8 / 16) at full resolution, appended to the
    # features (the disparity head needs a finer one)
    corr_stage: int = 4
    disp_rows: int = 1  # disparity head: vertical shifts of up to this many feature rows each way
    disp_cols: int = 6  # disparity head: horizontal shifts (6 columns of stride 4 = 24 px)
    disp_grid: tuple[int, int] = (3, 4)  # disparity head: cells per view (row bands, column blocks)
    freeze_backbone: bool = False  # keep the backbone fixed (eval mode, no gradient), as the thesis
    pretrained: str | None = None  # local weight file for the backbone(s) (.safetensors/.pt) or null
    # every BatchNorm keeps its running statistics in training (eval mode; its scale and shift
    # still learn): for training on from an export's weights (models/onnx_weights.py)
    freeze_norm_stats: bool = False

    # added after configs were saved: left out of the saved config while at their default
    LATER_DEFAULTS: ClassVar[dict[str, Any]] = {"freeze_norm_stats": False}

    def __post_init__(self) -> None:
        require(self.depth in (18, 34, 50), f"model.depth must be 18, 34 or 50, got {self.depth}")
        require(0.0625 <= self.width <= 4.0, f"model.width must be in [0.0625, 4], got {self.width}")
        require(self.in_channels >= 1, f"model.in_channels must be >= 1, got {self.in_channels}")
        h, w = self.input_hw
        require(h >= 32 and w >= 32, f"model.input_hw must be at least 32 x 32 px, got {self.input_hw}")
        require(self.input_std > 0, f"model.input_std must be positive, got {self.input_std}")
        require(self.head_dim >= 1, f"model.head_dim must be >= 1, got {self.head_dim}")
        require(1 <= self.pool_grid <= 8, f"model.pool_grid must be in [1, 8], got {self.pool_grid}")
        require(0.0 <= self.dropout < 1.0, f"model.dropout must be in [0, 1), got {self.dropout}")
        require(self.temperature > 0, f"model.temperature must be positive, got {self.temperature}")
        require(self.embed_dim >= 1, f"model.embed_dim must be >= 1, got {self.embed_dim}")
        require(self.offset_loss_weight >= 0, "model.offset_loss_weight must be >= 0")
        require(self.match_radius_m > 0, f"model.match_radius_m must be positive, got {self.match_radius_m}")
        require(self.stem_channels >= 1, "model.stem_channels must be >= 1")
        require(self.stem_stride in (1, 2, 4), f"model.stem_stride must be 1, 2 or 4, got {self.stem_stride}")
        require(self.stem_out_channels >= 1, "model.stem_out_channels must be >= 1")
        require(
            1 <= self.strip_rows <= 8 and 1 <= self.strip_cols <= 16,
            "model.strip_rows / strip_cols out of range",
        )
        require(self.offset_hidden >= 0, "model.offset_hidden must be >= 0")
        require(self.corr_rows >= 0 and self.corr_cols >= 0, "model.corr_rows / corr_cols must be >= 0")
        require(self.corr_stage in (1, 2, 3, 4), f"model.corr_stage must be 1-4, got {self.corr_stage}")
        require(
            self.offset_head == "mlp" or self.view_layout == "strip",
            f"model.offset_head {self.offset_head!r} compares feature panoramas: set model.view_layout strip",
        )
        require(
            self.offset_head != "disparity" or self.corr_stage < 4,
            "model.offset_head 'disparity' compares fine feature maps: set model.corr_stage to 1, 2 or 3",
        )
        require(
            self.disp_rows >= 0 and self.disp_cols >= 1 and min(self.disp_grid) >= 1,
            "model.disp_rows must be >= 0, disp_cols >= 1 and both disp_grid cells >= 1",
        )
        require(
            self.view_layout == "stacked" or self.name == "matchoffsetnet",
            "model.view_layout 'strip' lays out v1's 4 views; v0 (matchnet) takes one image",
        )
        require(
            not (self.grey_to_rgb and self.in_channels != 1),
            f"model.grey_to_rgb needs in_channels 1, got {self.in_channels}",
        )
        if self.pretrained is not None:
            require(
                self.backbone_in_channels == 3,
                f"model.pretrained weights expect 3 input channels but the backbone gets "
                f"{self.backbone_in_channels}; set grey_to_rgb: true (v0) or stem_out_channels: 3 (v1)",
            )

    @property
    def backbone_in_channels(self) -> int:
        """Channels the backbone's first conv sees."""
        if self.name == "matchoffsetnet":
            return 1 if self.view_layout == "strip" else self.stem_out_channels
        return 3 if self.grey_to_rgb else self.in_channels


def model_config_from_dict(d: dict[str, Any], source: str = "<model config>") -> ModelConfig:
    """A ``ModelConfig`` from a plain dict (e.g. ``checkpoint["config"]["model"]``)."""
    return from_dict(ModelConfig, d, source=source, prefix="model.")


# Named ``model:`` blocks. Tiny ones train in minutes on 2 CPU cores. The v1 ones are the
# first v1 (4 views stacked as channels); configs/model/v1*.yaml hold the measured recipe
# (view_layout: strip, correlation offset head), which these blocks plus overrides reach.
PRESETS: dict[str, dict[str, Any]] = {
    "v0": {"name": "matchnet", "depth": 50, "width": 1.0, "in_channels": 1, "input_hw": [224, 224]},
    "v0_tiny": {
        "name": "matchnet",
        "depth": 18,
        "width": 0.25,
        "in_channels": 1,
        "input_hw": [64, 64],
        "head_dim": 64,
    },
    "v1": {
        "name": "matchoffsetnet",
        "depth": 50,
        "width": 1.0,
        "in_channels": 4,
        "input_hw": [144, 256],
        "stem_stride": 1,
    },
    "v1_tiny": {
        "name": "matchoffsetnet",
        "depth": 18,
        "width": 0.25,
        "in_channels": 4,
        "input_hw": [72, 128],
        "head_dim": 64,
        "stem_channels": 16,
    },
}


def preset(name: str, **overrides: Any) -> ModelConfig:
    """The named preset (``v0``, ``v0_tiny``, ``v1``, ``v1_tiny``) with field overrides."""
    require(name in PRESETS, f"model preset {name!r} is unknown; valid: {list(PRESETS)}")
    return model_config_from_dict({**PRESETS[name], **overrides}, source=f"preset {name}")
