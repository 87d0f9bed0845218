"""Camera artefacts of thesis section 2.2.4 as seeded post-processing, for domain randomisation.

Applied in the order a camera produces them: lens distortion, defocus blur, motion blur,
vignetting, exposure (gain, gamma), sensor noise (shot + read + film grain), clipping to
[0, 1], quantisation. Each artefact is off by default and, when on, happens to an image
with its ``probability`` and draws its strength uniformly from its range. All random
numbers come from one CPU ``torch.Generator``, so a seed gives the same bytes on any device.
"""

from __future__ import annotations

import math

import torch

from planet_nn.errors import InputError
from planet_nn.render.config import ArtefactConfig


def _uniform(n: int, lo_hi: tuple[float, float], g: torch.Generator) -> torch.Tensor:
    lo, hi = float(lo_hi[0]), float(lo_hi[1])
    return lo + (hi - lo) * torch.rand(n, generator=g, dtype=torch.float64)


def _chosen(n: int, probability: float, g: torch.Generator) -> torch.Tensor:
    """(n,) bool: which images get an artefact (always draws, so later draws do not shift)."""
    return torch.rand(n, generator=g, dtype=torch.float64) < probability


def _enabled(cfg: ArtefactConfig) -> bool:
    probs = (
        cfg.exposure.probability,
        cfg.vignetting.probability,
        cfg.blur.probability,
        cfg.blur.motion_probability,
        cfg.noise.probability,
        cfg.distortion.probability,
    )
    return any(p > 0 for p in probs) or cfg.quantise_bits > 0


def _intrinsics(rig, n_views: int, height_px: int, width_px: int) -> torch.Tensor:
    """(V, 3, 3) intrinsics per view; without a rig a 90 deg horizontal field of view."""
    if rig is not None:
        return rig.intrinsics()
    f = width_px / 2.0
    K = torch.tensor([[f, 0.0, (width_px - 1) / 2.0], [0.0, f, (height_px - 1) / 2.0], [0.0, 0.0, 1.0]])
    return K.double().expand(n_views, 3, 3)


def apply_artefacts(
    images: torch.Tensor, cfg: ArtefactConfig, generator: torch.Generator | None = None, rig=None
) -> torch.Tensor:
    """Randomised camera artefacts on ``images`` (B, V, H, W) in [0, 1]; same shape and device.

    ``generator``: a CPU generator; None uses a generator seeded with 0 (still deterministic).
    ``rig``: the :class:`~planet_nn.base.camera.Rig` (for the intrinsics of vignetting and
    distortion); None assumes a 90 deg horizontal field of view and square pixels.
    With every artefact off the input is returned unchanged and no random number is drawn.
    """
    if images.dim() != 4:
        raise InputError(f"artefacts expect images (B, V, H, W), got shape {tuple(images.shape)}")
    if not _enabled(cfg):
        return images
    if generator is None:
        generator = torch.Generator().manual_seed(0)
    B, V, H, W = images.shape
    n = B * V
    dev = images.device
    x = images.reshape(n, 1, H, W).float().clone()
    K = _intrinsics(rig, V, H, W).repeat(B, 1, 1)  # (n, 3, 3) float64, view of image k = k % V

    # Every draw happens whatever is selected, so enabling one artefact never shifts another.
    d_on = _chosen(n, cfg.distortion.probability, generator)
    d_k1 = _uniform(n, cfg.distortion.k1, generator)
    b_on = _chosen(n, cfg.blur.probability, generator)
    b_sigma = _uniform(n, cfg.blur.sigma_px, generator)
    m_on = _chosen(n, cfg.blur.motion_probability, generator)
    lo, hi = cfg.blur.motion_length_px
    m_len = torch.randint(int(lo), int(hi) + 1, (n,), generator=generator)
    m_angle = 360.0 * torch.rand(n, generator=generator, dtype=torch.float64)
    v_on = _chosen(n, cfg.vignetting.probability, generator)
    v_s = _uniform(n, cfg.vignetting.strength, generator)
    e_on = _chosen(n, cfg.exposure.probability, generator)
    e_gain = _uniform(n, cfg.exposure.gain, generator)
    e_gamma = _uniform(n, cfg.exposure.gamma, generator)
    n_on = _chosen(n, cfg.noise.probability, generator)
    n_fw = _uniform(n, cfg.noise.full_well, generator)
    n_read = _uniform(n, cfg.noise.read_sigma, generator)
    n_grain = _uniform(n, cfg.noise.grain_sigma, generator)

    if bool(d_on.any()):
        x = _distortion(x, d_on, d_k1, K)
    if bool(b_on.any()):
        x = _defocus(x, b_on, b_sigma)
    if bool(m_on.any()):
        x = _motion(x, m_on, m_len, m_angle)
    if bool(v_on.any()):
        x = _vignetting(x, v_on, v_s, K)
    if bool(e_on.any()):
        sel = e_on.to(dev)
        gain = e_gain.float().to(dev)[:, None, None, None]
        gamma = e_gamma.float().to(dev)[:, None, None, None]
        exposed = (x * gain).clamp(0.0, 1.0) ** gamma
        x = torch.where(sel[:, None, None, None], exposed, x)
    if bool(n_on.any()):
        x = _noise(x, n_on, n_fw, n_read, n_grain, cfg.noise.grain_size_px, generator)
    x = x.clamp(0.0, 1.0)
    if cfg.quantise_bits > 0:
        levels = float(2**cfg.quantise_bits - 1)
        x = torch.round(x * levels) / levels
    return x.reshape(B, V, H, W).to(images.dtype)


def _distortion(x: torch.Tensor, on: torch.Tensor, k1: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
    from planet_nn.base.camera import distortion_grids, resample

    idx = on.nonzero()[:, 0]
    H, W = x.shape[-2:]
    out = x.clone()
    for i in idx.tolist():
        dist = torch.tensor([float(k1[i]), 0.0, 0.0, 0.0, 0.0], dtype=torch.float64)
        to_distorted, _ = distortion_grids(K[i], dist, H, W)
        out[i : i + 1] = resample(x[i : i + 1], to_distorted)
    return out


def _defocus(x: torch.Tensor, on: torch.Tensor, sigma: torch.Tensor) -> torch.Tensor:
    from kornia.filters import gaussian_blur2d

    idx = on.nonzero()[:, 0].to(x.device)
    s = sigma[on].float().clamp_min(1e-3).to(x.device)
    k = 2 * int(math.ceil(3.0 * float(s.max()))) + 1
    k = max(k, 3)
    blurred = gaussian_blur2d(x[idx], (k, k), torch.stack([s, s], -1), border_type="replicate")
    out = x.clone()
    out[idx] = blurred
    return out


def _motion(x: torch.Tensor, on: torch.Tensor, length: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    from kornia.filters import motion_blur

    out = x.clone()
    for i in on.nonzero()[:, 0].tolist():
        k = int(length[i]) | 1  # kornia needs an odd kernel
        if k < 3:
            continue
        ang = torch.tensor([float(angle[i])], device=x.device)
        out[i : i + 1] = motion_blur(
            x[i : i + 1], k, ang, torch.zeros(1, device=x.device), border_type="replicate"
        )
    return out


def _vignetting(x: torch.Tensor, on: torch.Tensor, strength: torch.Tensor, K: torch.Tensor) -> torch.Tensor:
    H, W = x.shape[-2:]
    dev = x.device
    u = torch.arange(W, dtype=torch.float64)
    v = torch.arange(H, dtype=torch.float64)
    xn = (u[None, None, :] - K[:, 0, 2, None, None]) / K[:, 0, 0, None, None]  # (n, 1, W)
    yn = (v[None, :, None] - K[:, 1, 2, None, None]) / K[:, 1, 1, None, None]  # (n, H, 1)
    cos4 = (1.0 / (1.0 + xn * xn + yn * yn)) ** 2  # cos^4 of the off-axis angle
    s = torch.where(on, strength, torch.zeros_like(strength))[:, None, None]
    factor = (1.0 - s * (1.0 - cos4)).float().to(dev)  # (n, H, W)
    return x * factor[:, None]


def _noise(
    x: torch.Tensor,
    on: torch.Tensor,
    full_well: torch.Tensor,
    read_sigma: torch.Tensor,
    grain_sigma: torch.Tensor,
    grain_size_px: float,
    g: torch.Generator,
) -> torch.Tensor:
    from kornia.filters import gaussian_blur2d

    n, _, H, W = x.shape
    dev = x.device
    z = torch.randn(n, 1, H, W, generator=g).to(dev)
    grain = torch.randn(n, 1, H, W, generator=g).to(dev)
    k = 2 * int(math.ceil(3.0 * grain_size_px)) + 1
    grain = gaussian_blur2d(grain, (k, k), (grain_size_px, grain_size_px), border_type="reflect")
    grain = grain / grain.std(dim=(-1, -2), keepdim=True).clamp_min(1e-6)  # unit std after blurring
    fw = full_well.float().to(dev)[:, None, None, None]
    rd = read_sigma.float().to(dev)[:, None, None, None]
    gr = grain_sigma.float().to(dev)[:, None, None, None]
    sigma = torch.sqrt(x.clamp_min(0.0) / fw + rd * rd)  # shot noise variance grows with signal
    noisy = x + sigma * z + gr * grain
    return torch.where(on.to(dev)[:, None, None, None], noisy, x)
