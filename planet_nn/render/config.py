"""Config dataclasses of the surface renderer and the camera artefacts."""

from __future__ import annotations

import dataclasses
import math

from planet_nn.base.photometry import PhotometryConfig
from planet_nn.config import require


def _range_ok(r: tuple[float, float], lo: float = -math.inf, hi: float = math.inf) -> bool:
    return lo <= r[0] <= r[1] <= hi


@dataclasses.dataclass
class ExposureArtefact:
    """Exposure / gain error: the image multiplied by a random gain, then gamma."""

    probability: float = 0.0  # chance per image
    gain: tuple[float, float] = (0.7, 1.3)  # uniform range of the gain
    gamma: tuple[float, float] = (1.0, 1.0)  # uniform range of the gamma (1 = linear)


@dataclasses.dataclass
class VignettingArtefact:
    """Darkening away from the optical centre: 1 - s (1 - cos^4 of the off-axis angle)."""

    probability: float = 0.0  # chance per image
    strength: tuple[float, float] = (0.3, 0.8)  # uniform range of s (1 = the full cos^4 law)


@dataclasses.dataclass
class BlurArtefact:
    """Defocus (Gaussian) and linear motion blur."""

    probability: float = 0.0  # chance per image of defocus blur
    sigma_px: tuple[float, float] = (0.3, 1.2)  # uniform range of the Gaussian sigma, pixels
    motion_probability: float = 0.0  # chance per image of motion blur
    motion_length_px: tuple[int, int] = (3, 7)  # range of the motion kernel length, pixels (odd used)


@dataclasses.dataclass
class NoiseArtefact:
    """Sensor noise: photon shot noise, read noise and spatially correlated film grain."""

    probability: float = 0.0  # chance per image
    full_well: tuple[float, float] = (2000.0, 20000.0)  # electrons at image value 1 (shot noise)
    read_sigma: tuple[float, float] = (0.002, 0.01)  # read noise sigma, image units
    grain_sigma: tuple[float, float] = (0.0, 0.02)  # film grain amplitude, image units
    grain_size_px: float = 0.8  # Gaussian correlation length of the grain, pixels


@dataclasses.dataclass
class DistortionArtefact:
    """Random radial lens distortion, for training against an uncalibrated lens."""

    probability: float = 0.0  # chance per image
    k1: tuple[float, float] = (-0.15, 0.05)  # uniform range of k1 (negative = barrel)


@dataclasses.dataclass
class ArtefactConfig:
    """Camera artefacts of thesis section 2.2.4 applied after rendering; all off by default."""

    exposure: ExposureArtefact = dataclasses.field(default_factory=ExposureArtefact)  # gain / gamma
    vignetting: VignettingArtefact = dataclasses.field(default_factory=VignettingArtefact)  # lens falloff
    blur: BlurArtefact = dataclasses.field(default_factory=BlurArtefact)  # defocus and motion
    noise: NoiseArtefact = dataclasses.field(default_factory=NoiseArtefact)  # shot, read, grain
    distortion: DistortionArtefact = dataclasses.field(default_factory=DistortionArtefact)  # random k1
    quantise_bits: int = 0  # round to 2^bits - 1 levels at the end; 0 = keep floats

    def __post_init__(self) -> None:
        for name in ("exposure", "vignetting", "blur", "noise", "distortion"):
            p = getattr(self, name).probability
            require(0 <= p <= 1, f"artefacts.{name}.probability must be in [0, 1], got {p}")
        require(0 <= self.blur.motion_probability <= 1, "artefacts.blur.motion_probability must be in [0, 1]")
        require(
            _range_ok(self.exposure.gain, 0.0),
            f"artefacts.exposure.gain must be 0 <= lo <= hi, got {self.exposure.gain}",
        )
        require(
            _range_ok(self.exposure.gamma, 1e-3),
            f"artefacts.exposure.gamma must be 0 < lo <= hi, got {self.exposure.gamma}",
        )
        require(
            _range_ok(self.vignetting.strength, 0.0, 1.0),
            "artefacts.vignetting.strength must be a range in [0, 1]",
        )
        require(
            _range_ok(self.blur.sigma_px, 0.0),
            f"artefacts.blur.sigma_px must be 0 <= lo <= hi, got {self.blur.sigma_px}",
        )
        require(
            _range_ok(self.blur.motion_length_px, 1), "artefacts.blur.motion_length_px must be 1 <= lo <= hi"
        )
        require(_range_ok(self.noise.full_well, 1.0), "artefacts.noise.full_well must be 1 <= lo <= hi")
        require(_range_ok(self.noise.read_sigma, 0.0), "artefacts.noise.read_sigma must be 0 <= lo <= hi")
        require(_range_ok(self.noise.grain_sigma, 0.0), "artefacts.noise.grain_sigma must be 0 <= lo <= hi")
        require(self.noise.grain_size_px > 0, "artefacts.noise.grain_size_px must be positive")
        require(
            _range_ok(self.distortion.k1, -1.0, 1.0), "artefacts.distortion.k1 must be a range in [-1, 1]"
        )
        require(
            0 <= self.quantise_bits <= 16,
            f"artefacts.quantise_bits must be in [0, 16], got {self.quantise_bits}",
        )


@dataclasses.dataclass
class SurfaceRenderConfig:
    """The column-sweep rover-view renderer (docs/design.md, "Rendering rover views fast")."""

    near_m: float = 0.5  # first sample along each column's ground ray, metres (camera depth)
    far_m: float = 1500.0  # last sample, metres; terrain beyond it is sky
    samples: int = 400  # samples per column, spaced geometrically from near_m to far_m
    level_scale: float = 1.0  # level-camera pixels per output pixel (>1 supersamples the sweep)
    planet_radius_m: float = 1737400.0  # curvature drop d^2 / 2R of distant terrain; 0 = flat planet
    shadows: bool = True  # cast shadows (a shadow map per terrain layer)
    ambient: float = 0.0  # fraction of the albedo seen in shadow (earthshine, scattered light)
    exposure: float = (
        3.0  # radiance -> image value gain for shaded worlds (twin worlds use the texture as is)
    )
    photometry: PhotometryConfig = dataclasses.field(default_factory=PhotometryConfig)  # reflectance law
    artefacts: ArtefactConfig = dataclasses.field(
        default_factory=ArtefactConfig
    )  # camera artefacts (off by default)
    device: str = "cpu"  # torch device of the render: cpu, cuda, cuda:1, ...
    chunk_locations: int = 16  # locations rendered at once (bounds memory)

    def __post_init__(self) -> None:
        require(
            0 < self.near_m < self.far_m, f"render: need 0 < near_m < far_m, got {self.near_m}, {self.far_m}"
        )
        require(self.samples >= 8, f"render.samples must be >= 8, got {self.samples}")
        require(self.level_scale > 0, f"render.level_scale must be positive, got {self.level_scale}")
        require(self.planet_radius_m >= 0, f"render.planet_radius_m must be >= 0, got {self.planet_radius_m}")
        require(0 <= self.ambient <= 1, f"render.ambient must be in [0, 1], got {self.ambient}")
        require(self.exposure > 0, f"render.exposure must be positive, got {self.exposure}")
        require(self.chunk_locations >= 1, f"render.chunk_locations must be >= 1, got {self.chunk_locations}")
