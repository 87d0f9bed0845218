"""The realism figure: 2 x 2 panels, the real NAC crops against each synthetic set."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from planet_nn.viz import _save

STYLES = {"real": {"color": "black", "lw": 2.2}}
OTHER_COLOURS = ["tab:orange", "tab:blue", "tab:green", "tab:red"]


def _style(name: str, k: int) -> dict:
    return STYLES.get(name, {"color": OTHER_COLOURS[k % len(OTHER_COLOURS)], "lw": 1.6})


def plot_realism(path: str | os.PathLike, sets: dict, res_m: float) -> Path:
    """``sets``: name -> summary (``realism.summarise``); one curve per set in each panel."""
    fig = Figure(figsize=(11, 8.5), layout="constrained")
    (ah, ap), (ac, ak) = fig.subplots(2, 2)
    for k, (name, s) in enumerate(sets.items()):
        st = _style(name, k)
        bins = np.asarray(s["histogram"]["bins"])
        ah.plot(
            (bins[:-1] + bins[1:]) / 2, s["histogram"]["density"], label=f"{name} ({s['maps']} maps)", **st
        )
        ap.loglog(
            s["spectrum"]["freq_per_m"],
            s["spectrum"]["power"],
            label=f"{name}: slope {s['mean']['spectrum_slope']:.2f}",
            **st,
        )
        keys = [k2 for k2 in s["mean"] if k2.startswith("local_contrast_")]
        sizes = [float(k2.removeprefix("local_contrast_").removesuffix("m")) for k2 in keys]
        ac.errorbar(
            sizes, [s["mean"][k2] for k2 in keys], [s["std"][k2] for k2 in keys], capsize=3, label=name, **st
        )
        if s["craters"]["per_km2"] is not None:
            dens = np.asarray(s["craters"]["per_km2"], dtype=float)
            ak.loglog(
                s["craters"]["d_m"],
                np.where(dens > 0, dens, np.nan),
                "o-",
                label=f"{name}: b = {s['craters']['slope_b_mean']:.2f}",
                **st,
            )
    ah.set(xlabel="grey level / image mean", ylabel="density", title="grey-level histogram")
    ap.set(xlabel="spatial frequency (cycles / m)", ylabel="power", title="radially averaged power spectrum")
    ac.set(xscale="log", xlabel="window side (m)", ylabel="mean std of grey / mean", title="local contrast")
    ak.set(xlabel="crater diameter D (m)", ylabel="N(>= D) per km²", title="crater density (catalogues)")
    for ax in (ah, ap, ac, ak):
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3, which="both")
    fig.suptitle(f"synthetic orbital maps against real LROC NAC crops, all at {res_m:g} m/px", fontsize=11)
    return _save(fig, path)
