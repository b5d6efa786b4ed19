"""Tables, figures and the report of the 3-D studies (:mod:`studies.robot3d_study`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from admissible_energy.studies.infra.atomic import write_with

JOINT_COLUMNS = ("rear_left_shoulder", "rear_left_elbow", "rear_right_shoulder", "rear_right_elbow",
                 "front_left_shoulder", "front_left_elbow", "front_right_shoulder", "front_right_elbow")


def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    """Rows as a CSV table, written atomically."""
    import pandas as pd

    frame = pd.DataFrame(list(rows))
    write_with(path, lambda tmp: frame.to_csv(tmp, index=False, float_format="%.10g"))


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        lines.append("| " + " | ".join(f"{v:.4f}" if isinstance(v, float) else str(v) for v in row) + " |")
    return lines


def _terrain(row: dict[str, Any]) -> str:
    return "one-sided (left)" if row["side"] == "left" else f"yaw {row['yaw_deg']:g}"


def checks_markdown(pinocchio: dict[str, dict[str, float]], equivalence: dict[str, dict[str, float]]) -> str:
    """``checks.md``: Pinocchio agreement per robot and the planar equivalence."""
    lines = ["# 3-D model checks", "",
             "Computed by `admissible robot3d` (studies/robot3d_checks.py). Largest relative difference between "
             "the symbolic 3-D model and Pinocchio (CRBA, COM, frame Jacobians), random configurations and random "
             "design parameters within +-30 % of the card's:", ""]
    keys = list(next(iter(pinocchio.values())))
    lines += _table(["robot", *keys], [[name, *(f"{v:.1e}" for v in worst.values())]
                                       for name, worst in pinocchio.items()])
    lines += ["", "The thesis platform's 3-D card (differential locked) against the planar model, symmetric "
              "configurations within the joint limits, unyawed slopes of 5-85 degrees, speeds 0.3-3 m/s:", ""]
    lines += _table(["wheel spins", "cases", "largest energy difference (J)", "largest impulse difference (N s)",
                     "same active contacts"],
                    [[k, v["cases"], f"{v['energy_J']:.1e}", f"{v['impulse_Ns']:.1e}", f"{v['same_contacts']}/{v['cases']}"]
                     for k, v in equivalence.items()])
    return "\n".join(lines) + "\n"


def report_markdown(diff: list[dict], optima: list[dict], rover: list[dict], rover_optima: list[dict],
                    wall_s: float) -> str:
    """``report.md``: the differential study and the rover study."""
    lines = ["# 3-D studies: the thesis platform's differential, and a rocker-bogie rover", "",
             "Computed by `admissible robot3d`. Energies in J; angles in degrees; the slope's yaw "
             "is that of its fall line from the direction of travel, positive to the left (the front-left wheel "
             "then meets it first). Model checks: `checks.md`.", "",
             "## 1. Default configuration [45 45 -45 -45], differential locked and unlocked", "",
             "The thesis kept its suspension differential locked; unlocked, the two sides' suspension sub-"
             "assemblies turn in opposite directions about the differential shaft at impact.", ""]
    lines += _table(["slope", "terrain", "first contact", "T", "T_a locked", "T_a unlocked", "gain", "contacts locked",
                     "contacts unlocked"],
                    [[f"{r['angle_deg']:g}", _terrain(r), r["first_contact"], r["T"], r["locked_Ta"], r["unlocked_Ta"],
                      r["gain_J"], r["locked_contacts"], r["unlocked_contacts"]] for r in diff])
    lines += ["", f"## 2. Maximum T_a at {optima[0]['angle_deg']:g} degrees, differential locked and unlocked", "",
              "Left and right limbs optimised apart where the terrain is asymmetric (tied on the symmetric slope); "
              "every optimum verified (pose re-solved, impact QP, constraints on Pinocchio). Joint angles: rear "
              "left shoulder/elbow, rear right, front left, front right; dif. = settled differential angle.", ""]
    rows = []
    for r in optima:
        q = " ".join(f"{r[f'{j}_deg']:.1f}" for j in JOINT_COLUMNS)
        rows.append([_terrain(r), r["differential"], r["Ta"], r["Ta_ul"], q, f"{r['differential_left_deg']:.2f}",
                     r["contacts"]])
    lines += _table(["terrain", "differential", "T_a", "T_a-ul", "q (deg)", "dif. (deg)", "contacts"], rows)
    lines += ["", "### What unlocking buys", ""]
    lines += _gains(diff, optima)
    lines += ["", "## 3. Example robot: a six-wheeled rocker-bogie rover", "",
              "`dynamics/descriptions/rocker_bogie/` (an illustrative design, every number estimated): passive rockers "
              "joined by a differential, passive bogies, a front strut on a locked knee. T_a with the struts "
              "straight down, rocker and bogies passive at impact, and with them locked (rigid):", ""]
    lines += _table(["slope", "yaw", "first contact", "T", "T_a", "T_a rigid", "T_a-ul", "contacts"],
                    [[f"{r['angle_deg']:g}", f"{r['yaw_deg']:g}", r["first_contact"], r["T"], r["Ta"], r["Ta_rigid"], r["Ta_ul"],
                      r["contacts"]] for r in rover])
    lines += ["", "Best front-strut angles (maximum T_a; left and right apart on the yawed slope):", ""]
    lines += _table(["slope", "yaw", "T_a", "knee left", "knee right", "contacts", "binding"],
                    [[f"{r['angle_deg']:g}", f"{r['yaw_deg']:g}", r["Ta"], f"{r['front_left_knee_deg']:.2f}",
                      f"{r['front_right_knee_deg']:.2f}", r["contacts"], r["binding"] or "none"] for r in rover_optima])
    return "\n".join(lines) + "\n"


def _gains(diff: list[dict], optima: list[dict]) -> list[str]:
    symmetric = [r for r in diff if r["yaw_deg"] == 0.0 and r["side"] == "both"]
    asym = [r for r in diff if not (r["yaw_deg"] == 0.0 and r["side"] == "both")]
    best = max(asym, key=lambda r: r["gain_J"])
    pairs = {}
    for r in optima:
        pairs.setdefault((r["yaw_deg"], r["side"]), {})[r["differential"]] = r["Ta"]
    opt_gain = {k: v["unlocked"] - v["locked"] for k, v in pairs.items()}
    (yaw, side), top = max(opt_gain.items(), key=lambda kv: kv[1])
    terrain = "the one-sided slope" if side == "left" else f"yaw {yaw:g}"
    return [f"- On the symmetric slope unlocking changes nothing (largest difference "
            f"{max(abs(r['gain_J']) for r in symmetric):.1e} J): the impact cannot excite the differential.",
            f"- On asymmetric terrain, in the default configuration, unlocking raises T_a by up to "
            f"{best['gain_J']:.4f} J ({100 * best['gain_J'] / best['locked_Ta']:.1f} %, {best['angle_deg']:g} deg, "
            f"{_terrain(best)}).",
            f"- At the optima, the best unlocked T_a exceeds the best locked one by up to {top:.4f} J ({terrain}); "
            f"gains on every terrain: " + ", ".join(f"{'left' if s == 'left' else f'yaw {y:g}'}: {g:+.4f} J"
                                                    for (y, s), g in opt_gain.items()) + "."]


def plot_differential(path: Path, diff: list[dict], optima: list[dict]) -> None:
    """T_a against yaw: default configuration at both angles, optima at 35 degrees; locked and unlocked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for angle in sorted({r["angle_deg"] for r in diff}):
        rows = [r for r in diff if r["angle_deg"] == angle and r["side"] == "both"]
        yaws = [r["yaw_deg"] for r in rows]
        ax.plot(yaws, [r["locked_Ta"] for r in rows], "o-", label=f"default, {angle:g} deg, locked")
        ax.plot(yaws, [r["unlocked_Ta"] for r in rows], "s--", label=f"default, {angle:g} deg, unlocked")
    for role, style in (("locked", "^-"), ("unlocked", "v--")):
        rows = [r for r in optima if r["differential"] == role and r["side"] == "both"]
        ax.plot([r["yaw_deg"] for r in rows], [r["Ta"] for r in rows], style, label=f"max T_a, 35 deg, {role}")
    ax.set_xlabel("slope yaw (deg)")
    ax.set_ylabel("T_a (J)")
    ax.set_title("Thesis platform: suspension differential locked and unlocked")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    write_with(path, lambda tmp: fig.savefig(tmp, dpi=130, format="png"))
    plt.close(fig)


def plot_rover(path: Path, rover: list[dict]) -> None:
    """The rover's T, T_a (passive and rigid suspension) against slope angle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for yaw in sorted({r["yaw_deg"] for r in rover}):
        rows = [r for r in rover if r["yaw_deg"] == yaw]
        angles = [r["angle_deg"] for r in rows]
        ax.plot(angles, [r["Ta"] for r in rows], "o-", label=f"T_a, yaw {yaw:g}, rocker-bogie passive")
        ax.plot(angles, [r["Ta_rigid"] for r in rows], "s--", label=f"T_a, yaw {yaw:g}, rocker-bogie locked")
    ax.plot(angles, [r["T"] for r in rows], "k:", label="T (before impact)")
    ax.set_xlabel("slope angle (deg)")
    ax.set_ylabel("energy (J)")
    ax.set_title("Example rocker-bogie rover")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    write_with(path, lambda tmp: fig.savefig(tmp, dpi=130, format="png"))
    plt.close(fig)

