"""Pictures of the thesis's three configurations climbing in the thesis's conditions.

``admissible validate --pictures [--output DIR]`` simulates the configurations of Table
5.1 (the compliant tyre, servo joints) coasting and driven by the thesis's protocol, at
25, 30 and 40 degrees (18 climbs, a few seconds each), and writes into ``DIR``:

- ``pictures_strip_coast.png``, ``pictures_strip_driven.png``: snapshots of each
  configuration at 30 degrees (MuJoCo's renderer where OpenGL works, else the matplotlib
  side view of :mod:`studies.animation`);
- ``pictures_driven_series.png``: driven at 30 degrees, the centre of mass's rise, the
  kinetic energy, the drive's work and the front wheels' slip against time;
- ``pictures_contacts.png``: when each wheel touches the ground and the slope (driven, 30 degrees);
- ``pictures_waterfall.png``: per case, the energy from T before impact through the
  impact, the work after it and the energy left at the top to U_g;
- ``pictures_friction.png``: the friction sensitivity of the validation study, read
  from its ``sensitivity.csv`` and ``drive_sensitivity.csv`` in ``DIR``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from admissible_energy.dynamics.simulation import events

from .grid import THESIS_CASES
from .like_for_like import thesis_conditions
from .plots import THESIS_STYLE, pyplot, save_figure

ANGLES_DEG = (25.0, 30.0, 40.0)
STRIP_ANGLE_DEG = 30.0
#: Snapshot instants: before impact, at it, after it (s from the impact), the highest point and the end.
SNAPSHOTS_S = (-0.15, 0.0, 0.05)
TILE_PX = (320, 200)


def simulate_all() -> dict[tuple[str, float, str], tuple[object, object]]:
    """(robot, result) of every picture's climb, by (configuration, angle, drive)."""
    from admissible_energy.dynamics.simulation.climb import simulate_climb
    from admissible_energy.dynamics.simulation.robot import build_robot

    platform, params = thesis_conditions()
    out = {}
    for name, q_deg in THESIS_CASES.items():
        for angle in ANGLES_DEG:
            for drive in ("coast", "thesis"):
                result = simulate_climb(platform, params, [math.radians(v) for v in q_deg], math.radians(angle),
                                        None, drive, "servo", keep_recording=True)
                out[name, angle, drive] = (build_robot(platform, params, result.scene()), result)
    return out


def _snapshot_steps(result) -> list[int]:
    rec = result.recording
    times = [result.t_impact_s + dt for dt in SNAPSHOTS_S] + [result.t_top_s, float(rec.t[-1])]
    return [int(np.clip(np.searchsorted(rec.t, t), 0, len(rec) - 1)) for t in times]


def _tiles(robot, result, steps: list[int]) -> list[np.ndarray]:
    """Side-view images of the recorded steps: MuJoCo's renderer, or matplotlib without OpenGL."""
    from ..animation import Camera, render_frames

    frames, _ = render_frames(robot, result, np.array(steps), "auto", TILE_PX, Camera(distance_m=1.1, follow_height=True))
    return frames


def strip_figure(climbs: dict, drive: str, folder: Path) -> Path:
    """Snapshots of the three configurations at :data:`STRIP_ANGLE_DEG` (one row each)."""
    plt = pyplot()
    labels = [f"{1e3 * dt:+.0f} ms" for dt in SNAPSHOTS_S] + ["highest point", "end"]
    fig, axes = plt.subplots(3, len(labels), figsize=(12, 4.6), constrained_layout=True)
    for row, name in enumerate(THESIS_CASES):
        robot, result = climbs[name, STRIP_ANGLE_DEG, drive]
        steps = _snapshot_steps(result)
        for col, (image, k) in enumerate(zip(_tiles(robot, result, steps), steps)):
            ax = axes[row, col]
            ax.imshow(image)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{labels[col]} (t = {result.recording.t[k]:.2f} s)", fontsize=7)
        axes[row, 0].set_ylabel(THESIS_STYLE[name][2], fontsize=8)
    what = "coasting at 1.13 m/s" if drive == "coast" else "driven (thesis protocol: 2.2 s at 4 rev/s, then stop)"
    fig.suptitle(f"Table 5.1 configurations {what}, {STRIP_ANGLE_DEG:g} deg slope, compliant tyre, servo joints; "
                 "times from the impact", fontsize=9)
    return save_figure(fig, folder / f"pictures_strip_{'coast' if drive == 'coast' else 'driven'}.png")


def _slip(robot, result) -> np.ndarray:
    """Front wheels' slip speed (rim speed minus the wheel centre's speed), m/s, shape (n,)."""
    rec = result.recording
    radius = robot.platform.parameters["front.wheel.radius_m"]
    centre = rec.wheels[:, 2, [0, 2]]
    speed = np.linalg.norm(np.gradient(centre, rec.dt, axis=0), axis=1)
    return -rec.qvel[:, robot.wheel_dofs[2]] * radius - speed


def series_figure(climbs: dict, folder: Path) -> Path:
    """Driven time series at :data:`STRIP_ANGLE_DEG`: height, kinetic energy, drive work, slip."""
    from admissible_energy.dynamics.simulation.energy import energy_book

    plt = pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), constrained_layout=True, sharex=True)
    for name, (color, _, label) in THESIS_STYLE.items():
        robot, result = climbs[name, STRIP_ANGLE_DEG, "thesis"]
        rec = result.recording
        book = energy_book(robot, rec)
        axes[0].plot(rec.t, 1e3 * (rec.com[:, 2] - rec.com[0, 2]), color=color, label=label)
        axes[1].plot(rec.t, rec.kinetic, color=color)
        axes[2].plot(rec.t, book.drive, color=color)
        axes[3].plot(rec.t, _slip(robot, result), color=color, lw=0.8)
        for ax in axes:
            ax.axvline(result.t_impact_s, color=color, lw=0.6, ls=":")
    for ax, text in zip(axes, ("COM rise (mm)", "kinetic energy (J)", "drive work (J)", "front wheel slip (m/s)")):
        ax.set_ylabel(text)
    axes[0].legend(fontsize=8)
    axes[3].set_xlabel("time (s); dotted: impact")
    fig.suptitle(f"Driven climbs (thesis protocol), {STRIP_ANGLE_DEG:g} deg, compliant tyre, servo joints", fontsize=9)
    return save_figure(fig, folder / "pictures_driven_series.png")


def contacts_figure(climbs: dict, folder: Path) -> Path:
    """When each left wheel touches each surface, driven at :data:`STRIP_ANGLE_DEG`."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 4.8), constrained_layout=True, sharex=True)
    rows = [(0, 0, "rear on ground"), (0, 1, "rear on slope"), (2, 0, "front on ground"), (2, 1, "front on slope")]
    for ax, name in zip(axes, THESIS_CASES):
        robot, result = climbs[name, STRIP_ANGLE_DEG, "thesis"]
        rec = result.recording
        forces = events.normal_forces(robot, rec)
        for y, (wheel, surface, _) in enumerate(rows):
            on = forces[:, wheel, surface] > 0.0
            edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(int), [0]])))
            spans = [(rec.t[a], rec.t[min(b, len(rec) - 1)] - rec.t[a]) for a, b in zip(edges[::2], edges[1::2])]
            ax.broken_barh(spans, (y - 0.35, 0.7), color=THESIS_STYLE[name][0])
        ax.set_yticks(range(len(rows)), [r[2] for r in rows], fontsize=7)
        ax.axvline(result.t_impact_s, color="k", lw=0.6, ls=":")
        ax.set_title(THESIS_STYLE[name][2], fontsize=8)
    axes[-1].set_xlabel("time (s); dotted: impact")
    fig.suptitle(f"Contact timeline, left wheels, driven, {STRIP_ANGLE_DEG:g} deg", fontsize=9)
    return save_figure(fig, folder / "pictures_contacts.png")


def waterfall_steps(result) -> list[tuple[str, float]]:
    """The energy's steps from T before impact to U_g, J: (label, change); the last is U_g itself."""
    s = result
    steps = [("T before", s.T_before_J), ("impact", s.E_after_J - s.T_before_J)]
    if s.drive != "coast":
        steps.append(("drive W_f", s.W_f_J))
    steps += [("terrain W_c", s.W_c_J), ("servos", s.W_servo_J + s.W_joint_friction_J), ("left at top", -s.T_top_J)]
    steps.append(("other", s.U_g_J - sum(v for _, v in steps)))
    return steps + [("U_g", s.U_g_J)]


def waterfall_figure(climbs: dict, folder: Path) -> Path:
    """One waterfall per case, coasting (top three rows' left block) and driven."""
    plt = pyplot()
    fig, axes = plt.subplots(3, 6, figsize=(15, 7.5), constrained_layout=True)
    for row, name in enumerate(THESIS_CASES):
        for block, drive in enumerate(("coast", "thesis")):
            for col, angle in enumerate(ANGLES_DEG):
                ax = axes[row, 3 * block + col]
                _, result = climbs[name, angle, drive]
                steps = waterfall_steps(result)
                level, top = 0.0, 0.0
                for i, (label, value) in enumerate(steps):
                    if i == 0 or label == "U_g":
                        ax.bar(i, value, color="0.4")
                        level = value
                    else:
                        ax.bar(i, value, bottom=level, color="tab:green" if value >= 0 else "tab:red")
                        level += value
                    top = max(top, level)
                ax.set_ylim(min(0.0, level) * 1.05, 1.05 * top)
                ax.axhline(result.Ta_J, color="tab:blue", ls="--", lw=0.8)
                ax.set_xticks(range(len(steps)), [s[0] for s in steps], rotation=70, fontsize=6)
                ax.tick_params(axis="y", labelsize=7)
                ax.set_title(f"{THESIS_STYLE[name][2]}, {angle:g} deg, {'coast' if drive == 'coast' else 'driven'}",
                             fontsize=7)
    fig.suptitle("Energy from impact to the highest point (J): grey T before impact and U_g, red losses, green gains; "
                 "dashed T_a", fontsize=9)
    return save_figure(fig, folder / "pictures_waterfall.png")


def friction_figure(folder: Path) -> Path | None:
    """The friction variants of the validation study's sensitivity tables in ``folder``; ``None`` without them."""
    import pandas as pd

    coast_path, drive_path = folder / "sensitivity.csv", folder / "drive_sensitivity.csv"
    if not (coast_path.exists() and drive_path.exists()):
        return None
    coast, drive = pd.read_csv(coast_path).set_index("name"), pd.read_csv(drive_path).set_index("name")
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    mu = {"frictionless_slope": 0.0, "friction_0.5": 0.5, "baseline": 0.8, "friction_1.2": 1.2}
    names = [n for n in mu if n in coast.index]
    axes[0].plot([mu[n] for n in names], [coast.loc[n, "mean_Ug_over_Ta"] for n in names], "o-", label="mean U_g / T_a")
    axes[0].plot([mu[n] for n in names], [coast.loc[n, "r2_Ug_Ta"] for n in names], "s--", label="R$^2$ U_g vs T_a")
    axes[0].set_xlabel("friction coefficient (all contacts; 0: the slope only)")
    axes[0].set_title("coasting (sensitivity.csv)", fontsize=9)
    axes[0].legend(fontsize=8)
    mu_d = {"slope_friction_0.6": 0.6, "baseline": 0.8, "slope_friction_1.2": 1.2}
    names = [n for n in mu_d if n in drive.index]
    x = [mu_d[n] for n in names]
    axes[1].plot(x, [drive.loc[n, "mean_U_g_J"] for n in names], "o-", label="mean U_g (J)")
    axes[1].plot(x, [drive.loc[n, "mean_U_g_minus_W_f_run_J"] for n in names], "s-", label="mean U_g - W_f (J)")
    twin = axes[1].twinx()
    twin.plot(x, [drive.loc[n, "r2_run_Ta"] for n in names], "k^--", label="R$^2$ U_g - W_f vs T_a")
    twin.set_ylim(0, 1)
    twin.set_ylabel("R$^2$")
    axes[1].set_xlabel("slope friction coefficient")
    axes[1].set_title("driven, thesis protocol (drive_sensitivity.csv)", fontsize=9)
    axes[1].legend(fontsize=8, loc="center left")
    twin.legend(fontsize=8, loc="lower right")
    return save_figure(fig, folder / "pictures_friction.png")


def write_pictures(folder: Path) -> list[Path]:
    """Simulate the pictures' climbs and write every picture into ``folder``; returns the paths."""
    folder = Path(folder)
    climbs = simulate_all()
    paths = [strip_figure(climbs, "coast", folder), strip_figure(climbs, "thesis", folder),
             series_figure(climbs, folder), contacts_figure(climbs, folder), waterfall_figure(climbs, folder)]
    friction = friction_figure(folder)
    return paths + ([friction] if friction is not None else [])
