"""Registry of model builders: ``build_model(cfg)`` makes any model from its ``ModelConfig``."""

from __future__ import annotations

from collections.abc import Callable

from torch import nn

from planet_nn.errors import ConfigError
from planet_nn.models.config import ModelConfig
from planet_nn.models.siamese import MatchNet, MatchOffsetNet

MODEL_BUILDERS: dict[str, Callable[[ModelConfig], nn.Module]] = {
    "matchnet": MatchNet,
    "matchoffsetnet": MatchOffsetNet,
}


def register_model(name: str, builder: Callable[[ModelConfig], nn.Module]) -> None:
    """Add a builder under ``name`` (an existing name is an error, to catch typos)."""
    if name in MODEL_BUILDERS:
        raise ConfigError(f"model name {name!r} is already registered")
    MODEL_BUILDERS[name] = builder


def build_model(cfg: ModelConfig) -> nn.Module:
    """The model ``cfg.name`` built from ``cfg``; loads ``cfg.pretrained`` into its backbones.

    Unknown names raise ConfigError listing the valid ones. With ``pretrained`` set, the
    report of which keys were used is kept on the model as ``model.pretrained_report``.
    """
    builder = MODEL_BUILDERS.get(cfg.name)
    if builder is None:
        raise ConfigError(f"model.name {cfg.name!r} is unknown; valid names: {sorted(MODEL_BUILDERS)}")
    model = builder(cfg)
    if cfg.pretrained is not None:
        from planet_nn.models.weights import load_backbone_weights

        reports = [load_backbone_weights(tower.backbone, cfg.pretrained) for tower in model.towers()]
        model.pretrained_report = reports[0]
    return model
