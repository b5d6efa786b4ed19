"""The robot card of the thesis platform in 3-D, written from its platform description.

Every number keeps the provenance it has in the platform file (published, estimated or
calibrated, with the source), and the differential's numbers, which the thesis does not
publish, are marked estimated with how (:mod:`dynamics.robot.thesis`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..platform import JOINTS, Platform
from ..platform import Quantity
from .thesis import CARD_GROUPS, ROCKER_MASS_SOURCE, SHAFT_SOURCE, SIDES, thesis_urdf

#: Default configuration [RE, RS, FS, FE], degrees (thesis 5.1, the neutral configuration).
DEFAULT_DEG = (45.0, 45.0, -45.0, -45.0)
WHEEL_WIDTH_M = 0.03
HEADER = """\
# The thesis's four-wheeled wheel-legged platform in 3-D, with its suspension differential.
# Written by `admissible thesis-card` from dynamics/descriptions/thesis_platform/thesis_platform.toml (calibrated);
# do not edit by hand: recalibrate the platform and regenerate. Every number keeps the
# provenance it has there; the differential (shaft, rockers) is not published and is estimated.
# Frames: x forward, y left, z up; joint angles about -y (counter-clockwise in the side view),
# zero angles as in the planar model. First matching [provenance] pattern applies.
"""


def _provenance(platform: Platform) -> list[str]:
    q = platform.quantities
    body = q["body.mass_kg"]
    entries = [
        ("link.body.*", "calibrated", "body of thesis_platform.toml (mass, COM and pitch inertia "
         f"{body.provenance}: {body.source}; roll and yaw inertias of a box scaled to the pitch inertia, estimated) "
         "less the two rockers"),
        ("link.*_rocker.*", "estimated", ROCKER_MASS_SOURCE),
    ]
    for part in ("upper", "lower", "wheel"):
        mass = q[f"rear.{part}.mass_kg"]
        entries.append((f"link.*_{part}_*.*", mass.provenance,
                        f"rear.{part} and front.{part} of thesis_platform.toml per side ({mass.source}); inertias "
                        "about the other axes estimated (dynamics.urdf)"))
    upper, lower = q["rear.upper.length_m"], q["rear.lower.length_m"]
    entries += [
        ("joint.differential_*.origin.*", "estimated", f"differential shaft: {SHAFT_SOURCE}"),
        ("joint.*_shoulder.origin.x", "published", "thesis A.1: 0.30 m between the shoulders, shaft midway"),
        ("joint.*_shoulder.origin.*", "estimated", "shoulder axes on the shaft's line (its height) on each side"),
        ("joint.*_elbow.origin.*", upper.provenance, f"upper link length along the link ({upper.source})"),
        ("joint.*_wheel.origin.*", lower.provenance, f"lower link length along the link ({lower.source})"),
        ("joint.*.rpy.*", "estimated", "frame conventions: zero joint angles as in the planar model"),
        ("joint.*.axis.*", "published", "thesis 3.2: every joint axis parallel to the ground, across the travel"),
    ]
    return [f'"{pattern}" = {{ provenance = "{prov}", source = "{source}" }}' for pattern, prov, source in entries]


def _joints(platform: Platform) -> list[str]:
    q = platform.quantities
    lines: list[str] = []
    defaults = dict(zip(JOINTS, DEFAULT_DEG))
    for limb in ("rear", "front"):
        for side, _ in SIDES:
            for kind in ("shoulder", "elbow"):
                group = next(g for g, (lb, k) in CARD_GROUPS.items() if lb == limb and k == kind)
                lines += [f"[joints.{limb}_{side}_{kind}]", 'role = "locked"',
                          f"limits_deg = {_q(q[f'joint_limits.{group}_deg'])}",
                          f"default_deg = {_est(defaults[group], 'thesis 5.1, the default configuration', 'published')}",
                          ""]
            lines += [f"[joints.{limb}_{side}_wheel]", 'role = "spin"', ""]
    lines += ["[joints.differential_left]", 'role = "locked"', 'pose = "settle"', "",
              "[joints.differential_right]", 'role = "coupled"', 'leader = "differential_left"',
              "ratio = " + _est(-1.0, "a differential turns the two sides equally in opposite directions; the "
                                "thesis kept it locked (6.1) and publishes no ratio"), ""]
    return lines


def _parameters(platform: Platform) -> list[str]:
    q, p = platform.quantities, platform.parameters
    lines: list[str] = []
    for limb in ("rear", "front"):
        for seg, child in (("upper", "elbow"), ("lower", "wheel")):
            length = p[f"{limb}.{seg}.length_m"]
            ratio = p[f"{limb}.{seg}.com_m"] / length
            targets = [f'"joint.{limb}_{s}_{child}.origin.x"' for s, _ in SIDES]
            targets += [f'"{ratio!r} * link.{limb}_{s}_{seg}_link.com.x"' for s, _ in SIDES]
            lines += [f"[parameters.{limb}_{seg}_length_m]", *_flat(q[f"{limb}.{seg}.length_m"]),
                      f"targets = [{', '.join(targets)}]", ""]
        masses = ", ".join(f'"link.{limb}_{s}_lower_link.mass"' for s, _ in SIDES)
        radii = ", ".join(f'"wheel.{limb}_{s}.radius"' for s, _ in SIDES)
        lines += [f"[parameters.{limb}_lower_mass_kg]", *_flat(q[f"{limb}.lower.mass_kg"]),
                  f"targets = [{masses}]", ""]
        lines += [f"[parameters.{limb}_wheel_radius_m]", *_flat(q[f"{limb}.wheel.radius_m"]),
                  f"targets = [{radii}]", ""]
    return lines


def _flat(quantity: Quantity) -> list[str]:
    return _fields(quantity)


def thesis_card(platform: Platform, urdf_name: str = "robot.urdf") -> str:
    """The card's TOML text (see the module docstring)."""
    q = platform.quantities
    lines = [HEADER, "[robot]", f'name = "{platform.name}, 3-D with its suspension differential"',
             f'urdf = "{urdf_name}"', "", "[provenance]", *_provenance(platform), ""]
    for limb in ("rear", "front"):
        for side, _ in SIDES:
            lines += [f"[wheels.{limb}_{side}]", f'link = "{limb}_{side}_wheel_link"',
                      f"radius_m = {_q(q[f'{limb}.wheel.radius_m'])}",
                      f"width_m = {_est(WHEEL_WIDTH_M, 'a 9 cm hobby wheel is about 3 cm wide')}", ""]
    lines += _joints(platform)
    lines += ["[groups]"] + [f'{g} = ["{lb}_left_{k}", "{lb}_right_{k}"]' for g, (lb, k) in CARD_GROUPS.items()] + [""]
    lines += ["[approach]", f"speed_m_s = {_q(q['approach.speed_m_s'])}",
              f"wheels_rolling = {_q(q['approach.wheels_rolling'])}", "",
              "[impact]", f"wheel_spins = {_q(q['impact.wheel_spins'])}", "",
              "[margins]", f"stability_m = {_q(q['margins.stability_m'])}",
              f"collision_m = {_q(q['margins.collision_m'])}", ""]
    lines += _parameters(platform)
    half = platform.track_width_m / 2
    corners = [[float(x), s * half, float(z)] for s in (1.0, -1.0) for x, z in platform.outline_m]
    outline = q["body.outline_m"]
    lines += ["[collision.body]", "points_m = " + _q(Quantity(corners, outline.provenance,
              f"outline of thesis_platform.toml ({outline.source}) at y = +-track/2"))]
    return "\n".join(lines) + "\n"


def thesis_robot_files(platform: Platform) -> dict[str, str]:
    """``{"robot.urdf": ..., "card.toml": ...}`` of the platform (see :func:`thesis_urdf`).

    Raises
    ------
    PlatformError
        If the platform's body cannot carry the card's rockers.
    """
    return {"robot.urdf": thesis_urdf(platform), "card.toml": thesis_card(platform)}


def write_thesis_files(files: dict[str, str], folder: str | Path) -> tuple[Path, Path]:
    """Write :func:`thesis_robot_files` into ``folder`` (atomically each); the URDF's and the card's paths."""
    import os
    import tempfile

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name in ("robot.urdf", "card.toml"):
        path = folder / name
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(files[name])
        os.replace(tmp, path)
        out.append(path)
    return out[0], out[1]


def write_thesis_robot(platform: Platform, folder: str | Path) -> tuple[Path, Path]:
    """Write ``robot.urdf`` and ``card.toml`` of the platform into ``folder`` (atomically
    each), both built before the folder is made."""
    return write_thesis_files(thesis_robot_files(platform), folder)


# --- TOML text of quantities ---------------------------------------------------------------------


def _toml_value(v: object) -> str:
    """A TOML value: booleans, strings, numbers (``repr`` of the float) and nested sequences of them."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return f'"{_escape(v)}"'
    return repr(float(v))


def _fields(quantity: Quantity) -> list[str]:
    """``value = ...``, ``provenance = ...``, ``source = ...`` of a quantity, as TOML lines."""
    return [f"value = {_toml_value(quantity.value)}", f'provenance = "{quantity.provenance}"',
            f'source = "{_escape(quantity.source)}"']


def _q(quantity: Quantity) -> str:
    """A quantity as an inline TOML table."""
    return "{ " + ", ".join(_fields(quantity)) + " }"


def _escape(text: str) -> str:
    """``text`` escaped for a TOML basic string."""
    return text.replace("\\", "\\\\").replace('"', '\\"')


def _est(value: object, source: str, provenance: str = "estimated") -> str:
    """A value the platform file does not hold, as an inline TOML table with its source and provenance."""
    return _q(Quantity(value, provenance, source))
