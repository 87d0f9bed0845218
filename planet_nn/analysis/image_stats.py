"""Image statistics of an orbital map, the same for a synthetic map and a real crop.

Every statistic takes one grey image (H, W) float in [0, 1] at a known pixel size and is
computed on the image divided by its own mean (``normalise``): 1 is the mean level, so two
images of different exposure compare, while contrast (how far pixels stray from the mean)
is kept.

- :func:`grey_histogram`: density of I / mean(I) over fixed bins, plus the coefficient of
  variation, skewness and the share of dark (< 0.25 mean: shadow) and bright (> 2 mean) pixels;
- :func:`power_spectrum`: the radially averaged power spectrum of the zero-mean image (Hann
  window) against spatial frequency in cycles per metre, and its log-log slope between two
  wavelengths;
- :func:`local_contrast`: the mean standard deviation of I / mean(I) in square windows of a
  few sizes (metres).
"""

from __future__ import annotations

import cv2
import numpy as np

HIST_BINS = np.linspace(0.0, 3.0, 61)  # I / mean(I); values above 3 land in the last bin
DARK, BRIGHT = 0.25, 2.0  # shadow and bright-slope thresholds, in units of the mean level
SLOPE_WAVELENGTHS_M = (2.0, 50.0)  # power-law fit range: above the PSF, below the map size
CONTRAST_WINDOWS_M = (4.0, 16.0, 64.0)


def normalise(image: np.ndarray) -> np.ndarray:
    """(H, W) float64 image / its mean."""
    image = np.asarray(image, dtype=np.float64)
    mean = image.mean()
    return image / mean if mean > 0 else image


def grey_histogram(image: np.ndarray) -> dict:
    """Histogram of I / mean(I) on ``HIST_BINS`` (a density) and its summary numbers."""
    x = normalise(image).ravel()
    density, _ = np.histogram(np.clip(x, 0, HIST_BINS[-1] - 1e-9), bins=HIST_BINS, density=True)
    sd = x.std()
    return {
        "bins": HIST_BINS.tolist(),
        "density": density.tolist(),
        "cv": float(sd),  # std / mean, since the mean is 1
        "skewness": float(((x - 1.0) ** 3).mean() / sd**3) if sd > 0 else 0.0,
        "dark_fraction": float((x < DARK).mean()),
        "bright_fraction": float((x > BRIGHT).mean()),
    }


def radial_spectrum(image: np.ndarray, res_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(f, P): radially averaged power of the zero-mean, Hann-windowed I / mean(I) at spatial
    frequencies ``f`` (cycles per metre, one bin per frequency step of the shorter side)."""
    x = normalise(image)
    x = x - x.mean()
    h, w = x.shape
    window = np.outer(np.hanning(h), np.hanning(w))
    power = np.abs(np.fft.fftshift(np.fft.fft2(x * window))) ** 2 / (window**2).sum()
    fy = np.fft.fftshift(np.fft.fftfreq(h, d=res_m))
    fx = np.fft.fftshift(np.fft.fftfreq(w, d=res_m))
    radius = np.hypot(*np.meshgrid(fy, fx, indexing="ij"))
    step = 1.0 / (min(h, w) * res_m)
    ring = np.rint(radius / step).astype(np.int64)
    n = min(h, w) // 2
    keep = (ring >= 1) & (ring <= n)
    total = np.bincount(ring[keep], weights=power[keep], minlength=n + 1)[1:]
    count = np.bincount(ring[keep], minlength=n + 1)[1:]
    return np.arange(1, n + 1) * step, total / np.maximum(count, 1)


def power_spectrum(image: np.ndarray, res_m: float) -> dict:
    """The radial spectrum and its slope ``beta`` in P ~ f^beta between SLOPE_WAVELENGTHS_M."""
    f, p = radial_spectrum(image, res_m)
    lo, hi = 1.0 / SLOPE_WAVELENGTHS_M[1], 1.0 / SLOPE_WAVELENGTHS_M[0]
    sel = (f >= lo) & (f <= hi) & (p > 0)
    beta = float(np.polyfit(np.log(f[sel]), np.log(p[sel]), 1)[0]) if sel.sum() >= 3 else float("nan")
    return {
        "freq_per_m": f.tolist(),
        "power": p.tolist(),
        "slope": beta,
        "fit_wavelengths_m": SLOPE_WAVELENGTHS_M,
    }


def local_contrast(image: np.ndarray, res_m: float, windows_m=CONTRAST_WINDOWS_M) -> dict:
    """Mean standard deviation of I / mean(I) in square windows of ``windows_m`` (metres);
    windows wider than half the image are left out."""
    x = normalise(image).astype(np.float32)
    out = {}
    for size_m in windows_m:
        k = max(2, int(round(size_m / res_m)))
        if 2 * k > min(x.shape):  # too few whole windows for a mean
            continue
        mean = cv2.blur(x, (k, k), borderType=cv2.BORDER_REFLECT)
        sq = cv2.blur(x * x, (k, k), borderType=cv2.BORDER_REFLECT)
        half = k // 2  # only windows wholly inside the image
        std = np.sqrt(np.clip(sq - mean * mean, 0, None))[half : x.shape[0] - half, half : x.shape[1] - half]
        out[f"{size_m:g}"] = float(std.mean())
    return out
