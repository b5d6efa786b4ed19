"""Impacts beyond the first one with a slope: the rear wheels' slope impact, two slopes' corner, step edges.

``python -m admissible_energy.studies.terrain_study --output DIR`` simulates 75
coasting climbs with rigid joints and the stiff contact (the impact model's own regime)
and writes ``terrain_impacts.csv`` and ``terrain_impacts.md``:

- *rear wheels on the slope*: the thesis's three configurations and three more, at
  slopes of 10-25 degrees and 2.5 m/s, fast enough for the rear wheels to reach the
  slope; the prediction is :func:`dynamics.simulation.second_impact.rear_slope_impact`
  (T_a of the instant before the rear wheels touch), the simulated value the energy at
  the end of their compression, corrected for the potential energy gained over it;
- *front wheels on the second slope*: the same configurations on two slopes in sequence,
  the front wheels, rolling on the first, meeting the steeper second
  (:func:`dynamics.simulation.second_impact.corner_impact`);
- *first contact with other terrains*: a plateau, two slopes, a concave arc and steps
  below the wheel radius (met at their edge), each against
  :func:`dynamics.indicators.evaluate` at the angle of the first contact; each step beside
  the slope plane of its edge contact's angle (the same impact in the model).

The simulated energy after impact is gravity-corrected as the first-impact validation's
(``E_after``). The error is ``simulated / predicted - 1``; ``within`` is the fraction within 2 % (the
first-impact validation's tolerance).
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from pathlib import Path

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError

#: Configurations [RE, RS, FS, FE], deg: the thesis's three (Table 5.1) and three within the joint limits.
CONFIGURATIONS = {"thesis_default": (45.0, 45.0, -45.0, -45.0), "thesis_max": (85.0, 70.0, -16.0, 7.7),
                  "thesis_min": (20.5, 72.0, -72.0, -62.0), "cfg_a": (60.0, 30.0, -30.0, -60.0),
                  "cfg_b": (20.0, 60.0, -60.0, -20.0), "cfg_c": (70.0, 50.0, -50.0, -10.0)}
REAR_ANGLES_DEG = (10.0, 15.0, 20.0, 25.0)
REAR_SPEED_M_S = 2.5
#: Other terrains: (label, kind, --angle deg or None, sizes, speed m/s).
TERRAINS = (
    ("plateau", "plateau", 20.0, {"height_m": 0.1}, 2.0),
    ("two-slopes", "two-slopes", 10.0, {"length_m": 0.3, "second_angle_deg": 30.0}, 2.0),
    ("arc", "arc", None, {"radius_m": 0.5, "end_angle_deg": 60.0}, 2.0),
    ("step 10 mm", "step", None, {"height_m": 0.01}, 1.0),
    ("step 20 mm", "step", None, {"height_m": 0.02}, 1.0),
    ("step 30 mm", "step", None, {"height_m": 0.03}, 1.0),
    ("step 40 mm", "step", None, {"height_m": 0.04}, 1.0),
)
#: Two slopes in sequence: (first angle deg, second angle deg, first length m, speed m/s).
CORNERS = ((5.0, 25.0, 0.2, 2.0), (10.0, 30.0, 0.3, 2.0), (10.0, 40.0, 0.3, 2.5))
TOLERANCE = 0.02
COLUMNS = ("part", "configuration", "terrain", "angle_deg", "speed_m_s", "T_J", "predicted_J", "simulated_J",
           "error", "active_contacts", "status")


def rows() -> list[dict[str, object]]:
    """Every climb of the study as a row of :data:`COLUMNS`."""
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.dynamics.simulation.climb import simulate_climb
    from admissible_energy.dynamics.simulation.parameters import load_parameters
    from admissible_energy.dynamics.simulation.second_impact import corner_impact, rear_slope_impact

    platform, params = load_platform(), load_parameters()
    out = []
    for name, q in CONFIGURATIONS.items():
        for angle in REAR_ANGLES_DEG:
            row = {"part": "rear wheels on the slope", "configuration": name, "terrain": "slope", "angle_deg": angle,
                   "speed_m_s": REAR_SPEED_M_S}
            try:
                climb = simulate_climb(platform, params, np.radians(q), math.radians(angle), REAR_SPEED_M_S)
                check = rear_slope_impact(platform, params, climb)
            except AdmissibleError as exc:
                out.append({**row, "status": f"failed: {exc}"})
                continue
            if check is None:
                out.append({**row, "status": "rear wheels never reached the slope"})
                continue
            out.append({**row, "T_J": check.prediction.T, "predicted_J": check.prediction.Ta,
                        "simulated_J": check.E_after_J, "error": check.error,
                        "active_contacts": " ".join(check.prediction.active_contacts), "status": "ok"})
    for name, q in CONFIGURATIONS.items():
        for first, second, length, speed in CORNERS:
            sizes = {"length_m": length, "second_angle_deg": second}
            row = {"part": "front wheels on the second slope", "configuration": name,
                   "terrain": f"two slopes {first:g} then {second:g} deg", "angle_deg": second, "speed_m_s": speed}
            try:
                climb = simulate_climb(platform, params, np.radians(q), math.radians(first), speed,
                                       terrain="two-slopes", terrain_sizes=sizes)
                check = corner_impact(platform, params, climb)
            except AdmissibleError as exc:
                out.append({**row, "status": f"failed: {exc}"})
                continue
            if check is None:
                out.append({**row, "status": "front wheels never reached the second slope"})
                continue
            out.append({**row, "T_J": check.prediction.T, "predicted_J": check.prediction.Ta,
                        "simulated_J": check.E_after_J, "error": check.error,
                        "active_contacts": " ".join(check.prediction.active_contacts), "status": "ok"})
    for name in ("thesis_default", "thesis_max", "cfg_a"):
        for label, kind, angle, sizes, speed in TERRAINS:
            row = {"part": "first contact", "configuration": name, "terrain": label, "speed_m_s": speed}
            try:
                climb = simulate_climb(platform, params, np.radians(CONFIGURATIONS[name]),
                                       None if angle is None else math.radians(angle), speed, terrain=kind,
                                       terrain_sizes=sizes, keep_recording=False)
            except AdmissibleError as exc:
                out.append({**row, "status": f"failed: {exc}"})
                continue
            out.append(_first_contact_row(row, climb))
            if kind == "step":  # the slope plane of the edge contact's angle, for comparison
                plane = simulate_climb(platform, params, np.radians(CONFIGURATIONS[name]), math.radians(climb.angle_deg),
                                       speed, keep_recording=False)
                out.append(_first_contact_row({**row, "terrain": f"slope plane at the {label}'s angle"}, plane))
    return out


def _first_contact_row(row: dict[str, object], climb) -> dict[str, object]:
    """A row of a first contact: the simulated energy after impact against evaluate's T_a."""
    pred = climb.prediction
    return {**row, "angle_deg": climb.angle_deg, "T_J": pred.T_J, "predicted_J": pred.Ta_J,
            "simulated_J": climb.E_after_J, "error": climb.E_after_J / pred.Ta_J - 1.0,
            "active_contacts": " ".join(pred.active_contacts),
            "status": "ok" + (f"; other parts touched: {' '.join(climb.other_contacts)}" if climb.other_contacts
                              else "")}


def report(table: list[dict[str, object]]) -> str:
    """Markdown summary of the rows: per part and terrain, n, mean, range and share within 2 %."""
    lines = ["# Impacts beyond the first contact with a slope", "",
             "Coasting climbs, rigid joints, the stiff contact. Error: simulated energy after impact "
             "(gravity-corrected) over the predicted T_a, minus 1; within: share within 2 %.", "",
             "| part | terrain | n | mean error | min | max | within 2 % |", "|---|---|---|---|---|---|---|"]
    groups: dict[tuple[str, str], list[float]] = {}
    failed = []
    for row in table:
        if row["status"].startswith("ok"):
            groups.setdefault((str(row["part"]), str(row["terrain"])), []).append(float(row["error"]))
        else:
            failed.append(row)
    for (part, terrain), errors in groups.items():
        e = np.array(errors)
        lines.append(f"| {part} | {terrain} | {len(e)} | {e.mean():+.2%} | {e.min():+.2%} | {e.max():+.2%} | "
                     f"{np.mean(np.abs(e) <= TOLERANCE):.0%} |")
    if failed:
        lines += ["", "Not compared:", ""]
        lines += [f"- {r['configuration']} {r['terrain']} {r.get('angle_deg', '')}: {r['status']}" for r in failed]
    return "\n".join(lines) + "\n"


def csv_text(table: list[dict[str, object]]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in table:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buffer.getvalue()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="terrain_study", description=__doc__.splitlines()[0])
    parser.add_argument("--output", required=True, help="folder for terrain_impacts.csv and terrain_impacts.md")
    args = parser.parse_args(argv)
    folder = Path(args.output)
    folder.mkdir(parents=True, exist_ok=True)
    table = rows()
    (folder / "terrain_impacts.csv").write_text(csv_text(table), encoding="utf-8")
    (folder / "terrain_impacts.md").write_text(report(table), encoding="utf-8")
    sys.stdout.write(report(table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
