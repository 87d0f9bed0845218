"""The render room as the generator uses it: typed render settings and the two renderers.

:func:`resolve_render_settings` turns the data config's ``render`` / ``artefacts`` /
``reproject`` dicts into typed configs once, at the entry; workers receive the result.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from planet_nn.base.rig_config import RigConfig
from planet_nn.data.config import DataConfig
from planet_nn.errors import ConfigError
from planet_nn.geometry.config import ReprojectConfig
from planet_nn.render.config import ArtefactConfig, SurfaceRenderConfig

TWIN_CHUNK = 4  # twin-world locations rendered at once (memory bound; the bytes do not depend on it)


@dataclasses.dataclass(frozen=True)
class RenderSettings:
    """How a dataset renders: rover views (with artefacts), twin views (clean), reprojection."""

    rover: SurfaceRenderConfig  # the rover's cameras, camera artefacts included
    twin: SurfaceRenderConfig  # the twin world's views: the rover's settings without artefacts
    reproject: ReprojectConfig  # views -> top-down square of the data config's square_m / image_px


def resolve_render_settings(cfg: DataConfig) -> RenderSettings:
    """The typed render settings of a data config (a ConfigError names a wrong key)."""
    from planet_nn.config import from_dict

    src = "data config"
    if "artefacts" in cfg.render or "device" in cfg.render:
        raise ConfigError("set artefacts and device at the top of the data config, not under render:")
    render = {**cfg.render, "device": cfg.device, "artefacts": cfg.artefacts}
    # rover views get the camera artefacts; twin views are clean renders of orbital products
    rover = from_dict(SurfaceRenderConfig, render, src, "render.")
    # A twin view's pixels do not depend on which locations share its batch, so twin views
    # render TWIN_CHUNK at a time: a batch of 16 held 0.4 GB of sweep arrays and ran slower.
    chunk = min(rover.chunk_locations, TWIN_CHUNK)
    twin = dataclasses.replace(rover, artefacts=ArtefactConfig(), chunk_locations=chunk)
    for key in ("square_m", "out_px"):
        if key in cfg.reproject:
            raise ConfigError(f"reproject.{key} is set by the data config's square_m / image_px; remove it")
    reproject = {**cfg.reproject, "square_m": cfg.square_m, "out_px": cfg.image_px}
    reproject_cfg = from_dict(ReprojectConfig, reproject, src, "reproject.")
    return RenderSettings(rover=rover, twin=twin, reproject=reproject_cfg)


class RenderAPI:
    """The rover renderer, camera artefacts and reprojection, configured once per process."""

    def __init__(self, rig: RigConfig, settings: RenderSettings) -> None:
        from planet_nn.base.camera import Rig

        self.rig = Rig(rig)
        self.settings = settings
        self.rover_cfg = settings.rover
        self.twin_cfg = settings.twin
        self.reproject_cfg = settings.reproject

    def rig_dict(self) -> dict[str, Any]:
        from planet_nn.config import to_dict

        return to_dict(self.rig.cfg)

    def rover(self, terrain: Any, x: float, y: float, yaw: float, seed: int, sun: Any):
        """One location's views (4, H, W) uint8, top-down (S, S) uint8 and ground height z.

        ``terrain``: the zone's prepared ShadedTerrain (its cast shadows are for ``sun``).
        """
        import torch

        from planet_nn.geometry.reproject import reproject_to_ground
        from planet_nn.render.surface import render_views

        g = torch.Generator().manual_seed(seed)
        pos = torch.tensor([[x, y]], dtype=torch.float64)
        out = render_views(terrain, pos, self.rig, sun, self.rover_cfg, generator=g, heading_rad=yaw)
        views = out["image"]  # (1, V, H, W) in [0, 1], artefacts applied
        topdown = reproject_to_ground(views, self.rig, self.reproject_cfg, heading_rad=yaw)  # (1, S, S)
        z = float(terrain.height_at(pos[:, 0].float(), pos[:, 1].float())[0])
        return to_uint8(views[0]), to_uint8(topdown[0]), z

    def twin(self, shaded_twin: Any, xy: np.ndarray, yaw: np.ndarray, sun: Any) -> np.ndarray:
        """Twin-world views (B, V, H, W) uint8 at positions ``xy`` (B, 2) with headings ``yaw``."""
        import torch

        from planet_nn.render.surface import render_views

        pos = torch.as_tensor(xy, dtype=torch.float64)
        out = render_views(shaded_twin, pos, self.rig, sun, self.twin_cfg, heading_rad=torch.as_tensor(yaw))
        return to_uint8(out["image"])


def to_uint8(image: Any) -> np.ndarray:
    """A float image tensor in [0, 1] as uint8 numpy (rounded)."""
    import torch

    return (image.detach().float().clamp(0, 1) * 255.0).round().to(torch.uint8).cpu().numpy()
