"""Camera artefacts: off by default, seeded, and each doing what its model says."""

from __future__ import annotations

import math

import pytest
import torch

from planet_nn.base.camera import Rig
from planet_nn.base.rig_config import RigConfig
from planet_nn.config import from_dict
from planet_nn.errors import ConfigError
from planet_nn.render.artefacts import apply_artefacts
from planet_nn.render.config import (
    ArtefactConfig,
    BlurArtefact,
    DistortionArtefact,
    ExposureArtefact,
    NoiseArtefact,
    VignettingArtefact,
)

RIG = Rig(RigConfig())


def checker(B=2, V=4, H=144, W=256) -> torch.Tensor:
    i = torch.arange(H)[:, None] // 4
    j = torch.arange(W)[None, :] // 4
    return (0.2 + 0.5 * ((i + j) % 2)).float().expand(B, V, H, W).contiguous()


def gen(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


def test_off_by_default_is_the_identity():
    x = checker()
    assert apply_artefacts(x, ArtefactConfig(), gen(0)) is x


def test_same_seed_same_bytes_other_seed_differs():
    cfg = ArtefactConfig(
        exposure=ExposureArtefact(probability=0.5),
        vignetting=VignettingArtefact(probability=0.5),
        blur=BlurArtefact(probability=0.5, motion_probability=0.3),
        noise=NoiseArtefact(probability=1.0),
        distortion=DistortionArtefact(probability=0.3),
        quantise_bits=8,
    )
    x = checker()
    a = apply_artefacts(x, cfg, gen(1), rig=RIG)
    b = apply_artefacts(x, cfg, gen(1), rig=RIG)
    c = apply_artefacts(x, cfg, gen(2), rig=RIG)
    assert torch.equal(a, b) and not torch.equal(a, c)
    assert a.shape == x.shape and float(a.min()) >= 0.0 and float(a.max()) <= 1.0


def test_exposure_gain_and_gamma():
    x = torch.full((1, 4, 8, 8), 0.25)
    cfg = ArtefactConfig(exposure=ExposureArtefact(probability=1.0, gain=(2.0, 2.0), gamma=(2.0, 2.0)))
    assert torch.allclose(apply_artefacts(x, cfg, gen(0)), torch.full_like(x, 0.25))  # (0.25 * 2) ** 2


def test_vignetting_follows_cos4():
    x = torch.ones(1, 4, 144, 256)
    cfg = ArtefactConfig(vignetting=VignettingArtefact(probability=1.0, strength=(1.0, 1.0)))
    y = apply_artefacts(x, cfg, gen(0), rig=RIG)
    K = RIG.cameras[0].K
    xn = (0 - float(K[0, 2])) / float(K[0, 0])
    yn = (0 - float(K[1, 2])) / float(K[1, 1])
    corner = 1.0 / (1.0 + xn * xn + yn * yn) ** 2
    assert float(y[0, 0, 0, 0]) == pytest.approx(corner, rel=1e-4)
    assert float(y[0, 0, 72, 128]) > 0.999  # the optical centre keeps its brightness


def test_noise_statistics():
    x = torch.full((2, 4, 144, 256), 0.4)
    fw, rd = 1000.0, 0.01
    cfg = ArtefactConfig(
        noise=NoiseArtefact(probability=1.0, full_well=(fw, fw), read_sigma=(rd, rd), grain_sigma=(0.0, 0.0))
    )
    y = apply_artefacts(x, cfg, gen(0))
    expect = math.sqrt(0.4 / fw + rd * rd)
    assert float((y - x).std()) == pytest.approx(expect, rel=0.05)
    assert abs(float((y - x).mean())) < 1e-3
    grain = ArtefactConfig(
        noise=NoiseArtefact(
            probability=1.0, read_sigma=(0, 0), full_well=(1e9, 1e9), grain_sigma=(0.02, 0.02)
        )
    )
    z = apply_artefacts(x, grain, gen(0)) - x
    # Film grain is spatially correlated: neighbours move together.
    corr = float((z[..., 1:] * z[..., :-1]).mean() / (z * z).mean())
    assert corr > 0.3 and float(z.std()) == pytest.approx(0.02, rel=0.1)


def test_blur_smooths_and_distortion_bends():
    x = checker()
    blurred = apply_artefacts(
        x, ArtefactConfig(blur=BlurArtefact(probability=1.0, sigma_px=(1.5, 1.5))), gen(0)
    )
    assert float(blurred.var()) < 0.6 * float(x.var())
    moved = apply_artefacts(
        x, ArtefactConfig(blur=BlurArtefact(motion_probability=1.0, motion_length_px=(7, 7))), gen(0)
    )
    assert float(moved.var()) < 0.8 * float(x.var())
    bent = apply_artefacts(
        x, ArtefactConfig(distortion=DistortionArtefact(probability=1.0, k1=(-0.2, -0.2))), gen(0), rig=RIG
    )
    assert torch.allclose(bent[..., 70:74, 126:130], x[..., 70:74, 126:130], atol=0.05)  # centre stays
    assert float((bent - x)[..., :20, :40].abs().mean()) > 0.05  # corners move


def test_quantisation_levels():
    x = torch.rand(1, 4, 16, 16, generator=gen(3))
    y = apply_artefacts(x, ArtefactConfig(quantise_bits=4), gen(0))
    assert torch.allclose(y * 15, torch.round(y * 15), atol=1e-5)
    assert float((y - x).abs().max()) <= 0.5 / 15 + 1e-6


def test_bad_artefact_configs_are_config_errors():
    with pytest.raises(ConfigError, match="probability"):
        from_dict(ArtefactConfig, {"noise": {"probability": 1.5}})
    with pytest.raises(ConfigError, match="gain"):
        from_dict(ArtefactConfig, {"exposure": {"gain": [1.5, 0.5]}})
    with pytest.raises(ConfigError, match="unknown key"):
        from_dict(ArtefactConfig, {"blur": {"sigma": [1, 2]}})
