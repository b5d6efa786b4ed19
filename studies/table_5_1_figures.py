"""The figures of Table 5.1: the three configurations on the 40-degree slope, and T_a
against slope angle beside the published points.

Every number a figure shows is computed first, in the process that computed the table
(:func:`figure_data`), and the drawing only draws: :func:`studies.table_5_1.run` draws in
a child process that imports matplotlib while the parent computes
(:mod:`studies.infra.figure_process`), so the child has nothing else to wait for.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import Platform
from admissible_energy.optim.targets import OPTIMISATION_ANGLE_DEG, published

from admissible_energy.studies.infra import manifest
from .drawing import contact_points, draw_configuration
from .figures import new_figure, save_png

FIGURE_FILES = ("configurations.png", "ta_vs_angle.png")
#: Slope angles of the T_a curves, deg.
CURVE_ANGLES_DEG = np.linspace(20.0, 45.0, 26)
COLOURS = {"default": "tab:gray", "max": "tab:green", "min": "tab:red"}


@dataclasses.dataclass(frozen=True)
class FigureData:
    """What the figures show, per configuration (default, max, min).

    Attributes
    ----------
    platform
        The platform drawn.
    names
        Configuration names.
    q_rad
        Joint angles of each configuration, rad, shape (3, 4).
    points
        World points of each configuration at the onset of contact with the 40-degree
        slope (:func:`studies.drawing.contact_points`), m.
    ta_40_J
        T_a of each configuration at 40 degrees, J.
    curves_J
        T_a of each configuration at :data:`CURVE_ANGLES_DEG`, J, shape (3, 26).
    """

    platform: Platform
    names: tuple[str, ...]
    q_rad: np.ndarray
    points: tuple[dict[str, np.ndarray], ...]
    ta_40_J: tuple[float, ...]
    curves_J: np.ndarray


def figure_data(table) -> FigureData:
    """The numbers of both figures for a :class:`studies.table_5_1.Table51`."""
    platform, theta = table.platform, math.radians(OPTIMISATION_ANGLE_DEG)
    rows = table.rows
    curves = np.array([[evaluate(platform, r.q_rad, math.radians(a)).Ta for a in CURVE_ANGLES_DEG] for r in rows])
    return FigureData(platform, tuple(r.configuration for r in rows), np.array([r.q_rad for r in rows]),
                      tuple(contact_points(platform, r.q_rad) for r in rows),
                      tuple(evaluate(platform, r.q_rad, theta).Ta for r in rows), curves)


def plot_configurations(data: FigureData, path: Path) -> None:
    """Draw the three configurations on a 40-degree slope into ``path`` (PNG)."""
    # Fixed margins: a layout engine would cost a third of the drawing time.
    fig = new_figure(figsize=(13, 3.0))
    axes = fig.subplots(1, 3)
    fig.subplots_adjust(left=0.05, right=0.99, bottom=0.16, top=0.84, wspace=0.12)
    theta = math.radians(OPTIMISATION_ANGLE_DEG)
    for ax, name, q_rad, points, ta in zip(axes, data.names, data.q_rad, data.points, data.ta_40_J):
        q = ", ".join(f"{math.degrees(v):.1f}" for v in q_rad)
        draw_configuration(ax, data.platform, q_rad, theta, f"{name}: [{q}] deg\nT_a(40 deg) = {ta:.3f} J", points)
    axes[0].set_ylabel("z (m)")
    save_png(fig, path)


def plot_ta_vs_angle(data: FigureData, path: Path) -> None:
    """T_a against slope angle for the three configurations, published points marked."""
    fig = new_figure(figsize=(6.4, 4.2))
    ax = fig.subplots()
    fig.subplots_adjust(left=0.11, right=0.98, bottom=0.12, top=0.97)
    for name, values in zip(data.names, data.curves_J):
        ax.plot(CURVE_ANGLES_DEG, values, color=COLOURS[name], label=f"{name} (computed)")
        pub = published(name)
        ax.plot(list(pub.Ta_J), list(pub.Ta_J.values()), "o", mfc="none", color=COLOURS[name],
                label=f"{name} (Table 5.1)")
    ax.set_xlabel("obstacle angle (deg)")
    ax.set_ylabel("T_a (J)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save_png(fig, path)


def draw_figures(data: FigureData, output: Path, command: str, identity: dict) -> None:
    """Draw both figures into ``output``, each entered into the manifest once written."""
    for name, plot in zip(FIGURE_FILES, (plot_configurations, plot_ta_vs_angle)):
        plot(data, output / name)
        manifest.record(output, [output / name], command, identity)
