"""Loading weights from local files: checked state dicts and ImageNet ResNet backbones.

Two jobs:

- :func:`load_state_dict_checked` loads a full model state dict (e.g. a training
  checkpoint) and, when it does not fit, names the first offending key (missing,
  unexpected or of another shape) instead of torch's wall of text.
- :func:`load_backbone_weights` loads a backbone file (``.safetensors`` or a torch file
  read with ``weights_only=True``) into a :class:`ResNetV2`, in one of three key layouts:

  * ``planet_nn`` / ``timm``: timm's ``resnetv2`` names (``stem.conv``,
    ``stages.S.blocks.B.norm1``, ``norm``) are ours, so they load one to one. timm's BiT
    variants (``resnetv2_50x1_bit``) use weight-standardised convs and GroupNorm: their
    conv and norm weights load by name and shape, but our BatchNorm running statistics
    stay at their initial values (reported as missing) and weight standardisation is not
    applied, so the features are an initialisation, not the BiT features.
  * ``torchvision``: torchvision's ResNet is v1 (post-activation: conv -> BN -> ReLU,
    ReLU after the residual add). Convolutions map by name (``layerL.B.convN`` ->
    ``stages.L-1.blocks.B.convN``, ``conv1`` -> ``stem.conv``, ``downsample.0`` ->
    ``downsample.conv``). Each v1 BatchNorm normalises the output of its conv, which is
    the input of the next conv, so ``bnN`` feeds our pre-activation ``norm(N+1)``, a
    block's last BN feeds the next block's ``norm1``, the stem's ``bn1`` feeds the first
    block's ``norm1`` and the last block's last BN feeds the final ``norm``. Shortcut BNs
    (``downsample.1``) and ``fc`` have no place and are reported as unused. Because the
    residual stream of v1 is normalised and rectified where v2's is not, the loaded network
    does NOT compute torchvision's features: it is a sensible initialisation only.

  Every mapped key must have the target's shape, otherwise :class:`DataError` names it.
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Mapping
from pathlib import Path

import torch
from torch import nn

from planet_nn.errors import DataError

_PREFIXES = ("module.", "model.", "backbone.", "encoder.")


@dataclasses.dataclass
class LoadReport:
    """What a backbone load used: target keys filled, source keys unused, target keys missed."""

    source: str  # file (or "<state_dict>") the weights came from
    layout: str  # "timm" (also planet_nn's own) or "torchvision"
    loaded: list[str]  # backbone keys that received a tensor
    unused: list[str]  # source keys that have no place in the backbone
    missing: list[str]  # backbone keys left at their initial value


def read_state_dict(path: str | os.PathLike) -> dict[str, torch.Tensor]:
    """Tensors of a local ``.safetensors`` or torch file; wrappers like {"state_dict": ...} unwrapped."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"weight file {path} does not exist; give a local .safetensors or .pt file")
    try:
        if path.suffix == ".safetensors":
            from safetensors.torch import load_file

            obj = load_file(str(path))
        else:
            obj = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any reader failure means an unusable file
        raise DataError(f"cannot read weights from {path}: {type(exc).__name__}: {exc}") from None
    for key in ("state_dict", "model", "model_state_dict"):
        if isinstance(obj, Mapping) and isinstance(obj.get(key), Mapping):
            obj = obj[key]
            break
    if not isinstance(obj, Mapping) or not all(isinstance(v, torch.Tensor) for v in obj.values()):
        raise DataError(f"{path} does not hold a state dict of tensors")
    return dict(obj)


def load_state_dict_checked(module: nn.Module, state_dict: Mapping[str, torch.Tensor], source: str) -> None:
    """``module.load_state_dict(strict=True)``, but a misfit is a DataError naming the first
    offending key: one the model lacks, one of another shape, or one the file lacks."""
    own = module.state_dict()
    for key, value in state_dict.items():
        if key not in own:
            raise DataError(
                f"{source} does not fit this model: key {key!r} is not in this model "
                f"({type(module).__name__}); a checkpoint of another architecture or config?"
            )
        if tuple(value.shape) != tuple(own[key].shape):
            raise DataError(
                f"{source} does not fit this model: key {key!r} has shape {tuple(value.shape)} there but "
                f"{tuple(own[key].shape)} in the model (another architecture: depth, width, channels?)"
            )
    missing = [k for k in own if k not in state_dict]
    if missing:
        raise DataError(
            f"{source} does not fit this model: it lacks the key {missing[0]!r} "
            "(a checkpoint of another architecture or config?)"
        )
    module.load_state_dict(dict(state_dict), strict=True)


def _strip_prefixes(sd: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    out = {}
    for key, value in sd.items():
        changed = True
        while changed:
            changed = False
            for p in _PREFIXES:
                if key.startswith(p):
                    key, changed = key[len(p) :], True
        out[key] = value
    return out


def detect_layout(keys: list[str]) -> str:
    """``"torchvision"`` (``layer1.0.conv1``) or ``"timm"`` (``stages.0.blocks.0``)."""
    if any(k.startswith("layer1.") for k in keys) and "conv1.weight" in keys:
        return "torchvision"
    if any(k.startswith(("stem.conv", "stages.")) for k in keys):
        return "timm"
    raise DataError(
        f"weights do not look like a ResNet (first keys: {keys[:3]}); expected timm or torchvision"
    )


_TV_BLOCK = re.compile(r"^layer(\d)\.(\d+)\.(conv|bn)(\d)\.(.+)$")
_TV_DOWN = re.compile(r"^layer(\d)\.(\d+)\.downsample\.0\.weight$")


def torchvision_key_map(backbone: nn.Module, keys: list[str]) -> dict[str, str]:
    """source key -> backbone key for a torchvision ResNet state dict (see the module doc)."""
    blocks = [(s, b) for s, stage in enumerate(backbone.stages) for b in range(len(stage.blocks))]
    n_convs = 3 if backbone.depth >= 50 else 2
    nxt = {blocks[i]: blocks[i + 1] for i in range(len(blocks) - 1)}
    mapping = {}
    for key in keys:
        if key == "conv1.weight":
            mapping[key] = "stem.conv.weight"
        elif key.startswith("bn1."):
            mapping[key] = f"stages.0.blocks.0.norm1.{key[4:]}"
        elif m := _TV_DOWN.match(key):
            mapping[key] = f"stages.{int(m[1]) - 1}.blocks.{m[2]}.downsample.conv.weight"
        elif m := _TV_BLOCK.match(key):
            s, b, kind, n, rest = int(m[1]) - 1, int(m[2]), m[3], int(m[4]), m[5]
            if kind == "conv":
                mapping[key] = f"stages.{s}.blocks.{b}.conv{n}.{rest}"
            elif n < n_convs:
                mapping[key] = f"stages.{s}.blocks.{b}.norm{n + 1}.{rest}"
            elif (s, b) in nxt:
                s2, b2 = nxt[(s, b)]
                mapping[key] = f"stages.{s2}.blocks.{b2}.norm1.{rest}"
            elif (s, b) == blocks[-1]:
                mapping[key] = f"norm.{rest}"
    return mapping


def load_backbone_weights(
    backbone: nn.Module, weights: str | os.PathLike | Mapping[str, torch.Tensor]
) -> LoadReport:
    """Load ImageNet-style ResNet weights (file or state dict) into ``backbone``, by name.

    Returns a :class:`LoadReport`. A mapped key whose shape differs (another depth, width or
    input channels) is a DataError naming the key; so is a file from which nothing maps.
    """
    source = "<state_dict>" if isinstance(weights, Mapping) else str(weights)
    sd = _strip_prefixes(weights if isinstance(weights, Mapping) else read_state_dict(weights))
    keys = list(sd)
    layout = detect_layout(keys)
    own = backbone.state_dict()
    mapping = (
        torchvision_key_map(backbone, keys) if layout == "torchvision" else {k: k for k in keys if k in own}
    )
    new_state = {}
    for src, dst in mapping.items():
        if dst not in own:
            continue
        if tuple(sd[src].shape) != tuple(own[dst].shape):
            raise DataError(
                f"{source}: key {src!r} (-> {dst!r}) has shape {tuple(sd[src].shape)} but the backbone "
                f"needs {tuple(own[dst].shape)}; ImageNet weights need depth 50 (or the file's depth), "
                "width 1.0 and 3 input channels"
            )
        new_state[dst] = sd[src].to(own[dst].dtype)
    if not new_state:
        raise DataError(f"{source}: no key maps onto the backbone (first keys: {keys[:3]})")
    backbone.load_state_dict(new_state, strict=False)
    used_src = {s for s, d in mapping.items() if d in new_state}
    return LoadReport(
        source=source,
        layout=layout,
        loaded=sorted(new_state),
        unused=[k for k in keys if k not in used_src],
        missing=[k for k in own if k not in new_state],
    )


def freeze_backbone(model: nn.Module) -> int:
    """Freeze every tower's backbone of a Siamese model (thesis: a fixed extractor).

    Sets ``requires_grad=False`` on the backbone parameters and keeps their BatchNorm layers
    in eval mode from now on (the model's ``train()`` honours ``model.backbone_frozen``).
    Stems and heads stay trainable. Returns the number of frozen parameters.
    """
    count = 0
    for tower in model.towers():
        tower.backbone.requires_grad_(False)
        tower.backbone.eval()
        count += sum(p.numel() for p in tower.backbone.parameters())
    model.backbone_frozen = True
    return count
