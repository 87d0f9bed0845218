"""A gridded terrain patch (height + albedo) that renderers sample at arbitrary points.

Both the synthetic world and the twin world (orbital DEM + orbital image) are handed to the
renderers as :class:`Raster` objects, or as a :class:`RasterStack` of a fine near-field patch
over a coarse far-field one.
"""

from __future__ import annotations

import dataclasses

import torch
import torch.nn.functional as F

from planet_nn.base.mapgeo import MapGeo
from planet_nn.errors import InputError


@dataclasses.dataclass
class Raster:
    """Height and albedo on a north-up grid described by ``geo``.

    ``height_m``: (H, W) float32, metres, z up.
    ``albedo``: (H, W) float32 in [0, 1]: normal albedo of the regolith; for the twin world,
    the orbital image's brightness with its shading already baked in (``shading_baked``).
    """

    height_m: torch.Tensor  # (H, W) metres
    albedo: torch.Tensor  # (H, W) in [0, 1]
    geo: MapGeo  # where the grid lies in world metres
    shading_baked: bool = False  # True for twin worlds: do not shade the texture again

    def __post_init__(self) -> None:
        shape = (self.geo.height_px, self.geo.width_px)
        if tuple(self.height_m.shape) != shape or tuple(self.albedo.shape) != shape:
            raise InputError(
                f"raster fields must be {shape} to match the georeference, got height "
                f"{tuple(self.height_m.shape)} and albedo {tuple(self.albedo.shape)}"
            )

    @property
    def device(self) -> torch.device:
        return self.height_m.device

    def to(self, device: torch.device | str) -> Raster:
        return dataclasses.replace(self, height_m=self.height_m.to(device), albedo=self.albedo.to(device))

    def contains(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """Boolean mask of points inside the raster's footprint."""
        x0, y0, x1, y1 = self.geo.bounds
        return (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)

    def sample(self, field: torch.Tensor, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """Bilinear sample of ``field`` (H, W) at world points ``x``, ``y`` (any equal shape).

        Points outside the footprint take the nearest border value.
        """
        return sample_grid(field, self.geo, x, y)

    def height_at(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return self.sample(self.height_m, x, y)

    def albedo_at(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return self.sample(self.albedo, x, y)


@dataclasses.dataclass
class RasterStack:
    """Rasters from finest to coarsest; a point is sampled from the finest that holds it."""

    layers: list[Raster]

    def __post_init__(self) -> None:
        if not self.layers:
            raise InputError("a RasterStack needs at least one raster")

    @property
    def shading_baked(self) -> bool:
        return self.layers[0].shading_baked

    def _blend(self, name: str, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        out = getattr(self.layers[-1], name)(x, y)
        for layer in reversed(self.layers[:-1]):
            inside = layer.contains(x, y)
            if bool(inside.any()):
                out = torch.where(inside, getattr(layer, name)(x, y), out)
        return out

    def height_at(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return self._blend("height_at", x, y)

    def albedo_at(self, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        return self._blend("albedo_at", x, y)


def sample_grid(field: torch.Tensor, geo: MapGeo, x: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Bilinear sample of a (H, W) or (C, H, W) grid at world points; border padding.

    Returns a tensor of ``x.shape`` (or (C, *x.shape)).
    """
    squeeze = field.dim() == 2
    grid_field = field[None, None] if squeeze else field[None]
    # Normalised coordinates for align_corners=False: -1 is the outer edge of pixel 0, i.e.
    # gx = 2 (x - x_min) / width - 1 and gy = 2 (y_max - y) / height - 1, computed in place in
    # the grid's two slots (the same operations in the same order, so the same numbers as on
    # separate tensors, without their temporaries: GBs for a whole zone's layer)
    grid = torch.empty((*x.shape, 2), dtype=torch.promote_types(x.dtype, y.dtype))
    gx, gy = grid[..., 0], grid[..., 1]
    gx.copy_(x).sub_(geo.x_min_m).mul_(2.0).div_(geo.width_px * geo.res_m).sub_(1.0)
    gy.copy_(y).neg_().add_(geo.y_max_m).mul_(2.0).div_(geo.height_px * geo.res_m).sub_(1.0)
    grid = grid.reshape(1, 1, -1, 2).to(grid_field.dtype)
    out = F.grid_sample(grid_field, grid, mode="bilinear", padding_mode="border", align_corners=False)
    out = out.reshape(out.shape[1], *x.shape)
    return out[0] if squeeze else out
