"""Figures of the validation study (written atomically, drawn from the table)."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from admissible_energy.studies.infra.atomic import write_with
from .analysis import HEIGHT_ENERGIES, INDICATORS, fit, ok, with_net
from .grid import THESIS_CASES

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Each thesis configuration's (colour, marker, label) in the figures.
THESIS_STYLE = {"thesis_default": ("tab:blue", "o", "default"), "thesis_max": ("tab:green", "^", "max T_a"),
                "thesis_min": ("tab:red", "v", "min T_a")}


def pyplot() -> ModuleType:
    """``matplotlib.pyplot`` with the non-interactive Agg backend selected (figures without a display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` as PNG (110 dpi, atomically), close it and return ``path``."""
    write_with(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    pyplot().close(fig)
    return path


def _trend(ax, x, y, style: str, label: str) -> None:
    f = fit(x, y)
    if np.isfinite(f.slope):
        xs = np.linspace(np.nanmin(x), np.nanmax(x), 2)
        ax.plot(xs, f.slope * xs + f.intercept, style, lw=1.2, label=f"{label}: R$^2$ = {f.r2:.3f}, rank {f.spearman:.2f}")


def impact_figure(df: pd.DataFrame, folder: Path) -> Path:
    """Simulated energy after impact against T_a, T_a-COM and T_a-ul, and the error histogram."""
    plt = pyplot()
    rows = ok(df, "impact")
    fig, axes = plt.subplots(1, 4, figsize=(16, 4.2), constrained_layout=True)
    for ax, (column, label) in zip(axes, INDICATORS):
        scatter = ax.scatter(rows[column], rows["E_after_J"], c=rows["angle_deg"], s=6, cmap="viridis")
        top = float(np.nanmax([rows[column].max(), rows["E_after_J"].max()])) if len(rows) else 1.0
        ax.plot([0, top], [0, top], "k--", lw=0.8, label="equal")
        ax.set_xlabel(f"{label} (J)")
        ax.set_ylabel("simulated energy after impact (J)")
        ax.legend(fontsize=8, loc="upper left")
    fig.colorbar(scatter, ax=axes[2], label="slope angle (deg)")
    error = (100 * (rows["E_after_J"] / rows["Ta_J"] - 1.0)).dropna()
    outside = int((error.abs() > 5.0).sum())
    axes[3].hist(error.clip(-5.0, 5.0), bins=50, range=(-5.0, 5.0), color="0.4")
    axes[3].set_title(f"{outside} cases beyond +-5 % shown at the edges" if outside else "", fontsize=8)
    for edge in (-2, 2):
        axes[3].axvline(edge, color="tab:red", ls=":", lw=1)
    axes[3].set_xlabel("energy after impact vs T_a (%)")
    axes[3].set_ylabel("cases")
    fig.suptitle("Impact check: coasting climbs, rigid joints, energy just after impact (gravity-corrected)")
    return save_figure(fig, folder / "impact_energy.png")


def manoeuvre_figure(df: pd.DataFrame, folder: Path, drive: str) -> Path:
    """Figs. 5.9-5.11 of the thesis, simulated: U_g (and U_g - W_f, both ways) against each indicator."""
    plt = pyplot()
    rows = ok(df, "manoeuvre", drive=drive)
    targets = [(y, f"{label} (J)") for y, label in HEIGHT_ENERGIES if drive == "thesis" or y == "U_g_J"]
    rows = with_net(rows)
    fig, axes = plt.subplots(len(targets), 3, figsize=(14, 4.3 * len(targets)), squeeze=False,
                             constrained_layout=True)
    thesis = rows[rows["case"].isin(list(THESIS_CASES))]
    others = rows[~rows["case"].isin(list(THESIS_CASES))]
    for i, (y, ylabel) in enumerate(targets):
        for j, (x, xlabel) in enumerate(INDICATORS):
            ax = axes[i, j]
            ax.scatter(others[x], others[y], s=6, color="0.6", label=f"{len(others)} further climbs")
            for case, (color, marker, name) in THESIS_STYLE.items():
                sel = thesis[thesis["case"] == case]
                ax.scatter(sel[x], sel[y], color=color, marker=marker, s=40, label=f"thesis {name}", zorder=3)
            _trend(ax, thesis[x], thesis[y], "k-", "thesis 9")
            _trend(ax, rows[x], rows[y], "k:", "all")
            ax.set_xlabel(f"{xlabel} (J)")
            ax.set_ylabel(ylabel)
            ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"Full manoeuvre, {drive} protocol: height energy against the indicators (thesis Figs. 5.9-5.11)")
    return save_figure(fig, folder / f"manoeuvre_{drive}.png")


def optimised_figure(df: pd.DataFrame, folder: Path) -> Path:
    """Height gain of the optimised configurations and the neutral one, by angle and protocol."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for ax, drive in zip(axes, ("coast", "thesis")):
        opt = ok(df, "optimised", drive=drive)
        neutral = ok(df, "manoeuvre", drive=drive, case="thesis_default")
        series = [("neutral [45 45 -45 -45]", neutral)] + [(c, g) for c, g in opt.groupby("case")]
        for label, g in series:
            g = g.sort_values("angle_deg")
            ax.plot(g["angle_deg"], g["U_g_J"], "-o" if len(g) > 1 else "s", label=label, ms=4)
        ax.set_xlabel("slope angle (deg)")
        ax.set_ylabel("U_g (J)")
        ax.set_title(f"{drive} protocol", fontsize=10)
        ax.legend(fontsize=7)
    fig.suptitle("Optimised configurations (optimise max/min T_a) against the neutral one")
    return save_figure(fig, folder / "optimised.png")
