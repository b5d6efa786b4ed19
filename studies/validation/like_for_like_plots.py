"""Figures of the like-for-like study (:mod:`.like_for_like`): the thesis's Figs 5.4/5.5, 5.7 and 5.8 in silico."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from admissible_energy.dynamics.simulation.noise import track

from .like_for_like import HEIGHTS, INDICATORS, MANOEUVRE_ANGLES_DEG, ONSET_ANGLES_DEG, LikeForLike
from .plots import THESIS_STYLE, pyplot, save_figure
from .published import MANOEUVRE_CORRELATIONS

#: R^2 the thesis published as numbers, by (height, indicator).
PUBLISHED_R2 = {("U_g - W_f", "T_a"): 0.920, ("U_g", "T_a-COM"): 0.921}
_INDICATOR_STYLE = {"T_a": "k-", "T_a-COM": "k--", "T_a-ul": "k:"}


def rear_wheel_figure(study: LikeForLike, folder: Path) -> Path:
    """The neutral configuration's rear wheel centre height around impact at 25 and 30 deg (Figs 5.4/5.5)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.4), constrained_layout=True, sharey=True)
    for ax, angle in zip(axes, (25.0, 30.0)):
        s = study.cases["thesis_default", angle].signals
        seen = track(s, study.noise, np.random.default_rng(0))
        t0 = s.t_impact_s
        near = (s.t >= t0 - 0.01) & (s.t <= t0 + 0.06)
        rest = np.interp(t0, s.t, s.wheels[:, 0, 1])
        ax.plot(1e3 * (s.t[near] - t0), 1e3 * (s.wheels[near, 0, 1] - rest), "k-", lw=1.5, label="simulated")
        frames = (seen.t >= t0 - 0.01) & (seen.t <= t0 + 0.06)
        ax.plot(1e3 * (seen.t[frames] - t0), 1e3 * (seen.rear_wheel[frames, 1] - rest), ".", ms=1.5,
                color="tab:orange", label="as tracked (5000 fps, 0.75 mm)")
        ax.axhline(2.0, color="tab:red", ls=":", lw=1, label="video at 30 deg: 2 mm in 40 ms")
        ax.set_title(f"{angle:g} deg", fontsize=9)
        ax.set_xlabel("time after impact (ms)")
    axes[0].set_ylabel("rear wheel centre rise (mm)")
    axes[0].legend(fontsize=7, loc="upper left")
    fig.suptitle("Rear wheel at impact, neutral configuration, thesis conditions (as thesis Figs 5.4/5.5)", fontsize=9)
    return save_figure(fig, folder / "like_for_like_rear_wheel.png")


def onset_figure(study: LikeForLike, folder: Path) -> Path:
    """Measured energy after impact against angle for the three configurations, beside the indicators (Fig 5.7)."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.6), constrained_layout=True, sharey=True)
    angles = np.array(ONSET_ANGLES_DEG)
    for ax, (name, (color, marker, label)) in zip(axes, THESIS_STYLE.items()):
        for ind, style in _INDICATOR_STYLE.items():
            ax.plot(angles, [study.cases[name, a].indicators[ind] for a in angles], style, lw=1, label=ind)
        measured = np.array([[d.onset[name, a] for a in angles] for d in study.draws])
        lo, mid, hi = np.percentile(measured, [5, 50, 95], axis=0)
        ax.errorbar(angles, mid, yerr=[mid - lo, hi - mid], fmt=marker, color=color, capsize=3,
                    label="measured, 3-run mean (5-95 %)")
        ax.plot(angles, [study.cases[name, a].summary["E_after_J"] for a in angles], "x", color="0.4",
                label="simulated E_after")
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("slope angle (deg)")
    axes[0].set_ylabel("energy after impact (J)")
    axes[0].legend(fontsize=7)
    fig.suptitle("Energy after impact measured as in 5.3, against the indicators (as thesis Fig 5.7)", fontsize=9)
    return save_figure(fig, folder / "like_for_like_onset.png")


def correlation_figure(study: LikeForLike, folder: Path) -> Path:
    """U_g and U_g - W_f of the nine averaged cases against each indicator (Fig 5.8 as we read it)."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(11, 6.4), constrained_layout=True)
    for i, h in enumerate(HEIGHTS):
        for j, ind in enumerate(INDICATORS):
            ax = axes[i, j]
            for name, (color, marker, label) in THESIS_STYLE.items():
                x = [study.cases[name, a].indicators[ind] for a in MANOEUVRE_ANGLES_DEG]
                y = np.array([[d.heights[name, a][i] for a in MANOEUVRE_ANGLES_DEG] for d in study.draws])
                ax.errorbar(x, y.mean(axis=0), yerr=y.std(axis=0, ddof=1), fmt=marker, color=color, capsize=2,
                            label=label)
            r2 = np.median([d.r2[h, ind] for d in study.draws])
            key = "U_g - W_f (whole run)" if h == "U_g - W_f" else "U_g"
            ax.set_title(f"R$^2$ {r2:.3f} (median); thesis: {MANOEUVRE_CORRELATIONS[ind, key]}", fontsize=8)
            ax.set_xlabel(f"{ind} (J)")
            ax.set_ylabel(f"{h} (J)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Full manoeuvre (5.4), nine cases, 5-run means over the noise draws (sd bars)", fontsize=9)
    return save_figure(fig, folder / "like_for_like_correlations.png")


def r2_figure(study: LikeForLike, folder: Path) -> Path:
    """Histograms of R^2 over the noise draws, the published values marked."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(11, 5.4), constrained_layout=True, sharex=True)
    for i, h in enumerate(HEIGHTS):
        for j, ind in enumerate(INDICATORS):
            ax = axes[i, j]
            ax.hist([d.r2[h, ind] for d in study.draws], bins=np.linspace(0, 1, 41), color="0.6")
            ax.axvline(study.truth.r2[h, ind], color="k", lw=1, label="simulated, true")
            if (h, ind) in PUBLISHED_R2:
                ax.axvline(PUBLISHED_R2[h, ind], color="tab:red", ls="--", label="published")
            ax.set_title(f"{h} vs {ind}", fontsize=9)
            ax.legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("R$^2$ over the nine averaged cases")
    return save_figure(fig, folder / "like_for_like_r2.png")


def write_figures(study: LikeForLike, folder: Path) -> list[Path]:
    """Every figure of the study; returns their paths."""
    return [rear_wheel_figure(study, folder), onset_figure(study, folder), correlation_figure(study, folder),
            r2_figure(study, folder)]
