"""The files of one simulated climb, planar (:mod:`studies.simulate`) or a robot card's
(:mod:`studies.robot_simulate`): ``climb.csv``, ``climb.json``, ``climb.png``, and the MJCF
of ``admissible mjcf``."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any, Callable

import numpy as np

from admissible_energy.studies.infra.atomic import write_text, write_with

#: The climb's files, in the order they are written.
CLIMB_FILES = ("climb.csv", "climb.json", "climb.png")


def write_climb_files(folder: Path, columns: dict[str, np.ndarray], summary: dict[str, Any],
                      draw: Callable[[Path], None]) -> list[str]:
    """Write the time series ``columns`` (name: shape (n,)) as ``climb.csv``, ``summary`` as
    ``climb.json`` and ``draw(path)``'s figure as ``climb.png`` into ``folder``, each
    atomically; returns a ``wrote <path>`` line for each."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(list(columns))
    writer.writerows(np.column_stack(list(columns.values())).tolist())
    write_text(folder / CLIMB_FILES[0], buf.getvalue())
    write_text(folder / CLIMB_FILES[1], json.dumps(summary, indent=2) + "\n")
    write_with(folder / CLIMB_FILES[2], draw)
    return [f"wrote {folder / name}" for name in CLIMB_FILES]


def energy_figure(columns: dict[str, np.ndarray], total_J: np.ndarray, Ta_J: float, Ta_label: str, panels: int,
                  height_in: float, drive_work_J: np.ndarray | None = None) -> tuple[Any, Any]:
    """A climb's figure (``panels`` rows, ``height_in`` inches tall): the rise of the centre of
    mass on top, then the kinetic and potential energies, their sum ``total_J`` (J, shape
    (n,)), the predicted ``Ta_J`` (J) labelled ``T_a = ... J`` and ``Ta_label``, and the
    drive's work ``drive_work_J`` (J, shape (n,)) if given; the lower panels are the
    caller's (:func:`finish_figure` saves it). Returns the figure and its axes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = columns["t_s"]
    fig, axes = plt.subplots(panels, 1, figsize=(8, height_in), constrained_layout=True)
    axes[0].plot(t, 1e3 * (columns["com_z_m"] - columns["com_z_m"][0]), color="k")
    axes[0].set_ylabel("COM height gain (mm)")
    axes[1].plot(t, columns["T_J"], label="kinetic T")
    axes[1].plot(t, columns["U_J"], label="potential U (gained)")
    axes[1].plot(t, total_J, label="T + U", color="k", lw=1)
    axes[1].axhline(Ta_J, color="tab:red", ls=":", label=f"T_a = {Ta_J:.3f} J{Ta_label}")
    if drive_work_J is not None:
        axes[1].plot(t, drive_work_J, label="drive work", color="tab:green", lw=1)
    axes[1].set_ylabel("energy (J)")
    axes[1].legend(fontsize=8, loc="best")
    return fig, axes


def finish_figure(fig: Any, axes: Any, path: Path, t_impact_s: float, t_compression_end_s: float, title: str,
                  title_size: float) -> None:
    """Mark the impact (dashed) and the end of compression (dotted) on every axis, title the
    top one and save the figure as a PNG at ``path``."""
    import matplotlib.pyplot as plt

    for ax in axes:
        ax.axvline(t_impact_s, color="tab:red", lw=0.8, ls="--")
        ax.axvline(t_compression_end_s, color="tab:purple", lw=0.8, ls=":")
    axes[0].set_title(title, fontsize=title_size)
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)


def write_mjcf(path: str, text: str) -> int:
    """Write the MJCF ``text`` to ``--output`` ``path`` (checked before the scene was built) and say so."""
    write_text(path, text, "--output")
    print(f"wrote {path}")
    return 0
