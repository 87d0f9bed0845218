"""Which world a world config describes: procedural, or on a real DTM + orthoimage."""

from __future__ import annotations

from planet_nn.world.config import WorldConfig
from planet_nn.world.terrain import World


def make_world(cfg: WorldConfig) -> World:
    """The world of ``cfg``: a :class:`~planet_nn.world.dtm.DtmWorld` when ``cfg.terrain`` is
    set, else the procedural :class:`~planet_nn.world.terrain.World`."""
    if cfg.terrain is not None:
        from planet_nn.world.dtm import DtmWorld

        return DtmWorld(cfg)
    return World(cfg)
