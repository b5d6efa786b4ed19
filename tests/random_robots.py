"""Random robot trees with their cards, for checks of the 3-D model against Pinocchio.

A random tree has a base link and a mixture of revolute, continuous, prismatic and fixed
joints at random origins, orientations and axes (not aligned with the frame axes), links
with full random inertia tensors in rotated inertial frames, a coupled pair of joints,
and a few wheels at leaves (tyres with rounded edges, discs off their link origins along
the axis). Its card gives every movable joint a role and declares
design parameters on joint origins, masses, COM offsets, inertias and a wheel radius.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def _rotation(rng: np.random.Generator) -> np.ndarray:
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    return Q * np.sign(np.diag(R))


def _inertial(rng: np.random.Generator, reach_m: float = 0.3) -> str:
    """A random box's inertial, edges up to ``reach_m`` (a wheel's within its radius, so that
    it spins with less than ``m r^2``)."""
    mass = rng.uniform(0.1, 2.0)
    a, b, c = rng.uniform(0.02, 0.3, 3) * reach_m / 0.3
    diag = mass / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
    R = _rotation(rng)
    I = R @ np.diag(diag) @ R.T
    xyz = " ".join(repr(float(v)) for v in rng.uniform(-0.1, 0.1, 3))
    rpy = " ".join(repr(float(v)) for v in rng.uniform(-1.0, 1.0, 3))
    return (f'<inertial><origin xyz="{xyz}" rpy="{rpy}"/><mass value="{float(mass)!r}"/>'
            f'<inertia ixx="{float(I[0, 0])!r}" ixy="{float(I[0, 1])!r}" ixz="{float(I[0, 2])!r}" iyy="{float(I[1, 1])!r}" iyz="{float(I[1, 2])!r}" '
            f'izz="{float(I[2, 2])!r}"/></inertial>')


def random_robot(rng: np.random.Generator, folder: Path, n_joints: int = 7, n_wheels: int = 3) -> Path:
    """Write ``robot.urdf`` and ``card.toml`` of a random tree into ``folder``; return the card's path."""
    links = ['<link name="base">' + _inertial(rng) + "</link>"]
    joints, cards = [], []
    names = ["base"]
    movable: list[tuple[str, str]] = []
    kinds = ["revolute", "continuous", "prismatic", "fixed"]
    for i in range(n_joints):
        kind = kinds[i % len(kinds)] if i < len(kinds) else str(rng.choice(kinds))
        parent = str(rng.choice(names))
        child = f"link{i}"
        links.append(f'<link name="{child}">{_inertial(rng)}</link>')
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        joints.append(_joint(f"j{i}", kind, parent, child, rng, axis))
        names.append(child)
        if kind != "fixed":
            movable.append((f"j{i}", kind))
    for k in range(n_wheels):
        parent = names[-1 - k]
        child = f"wheel{k}"
        radius = rng.uniform(0.03, 0.2)
        links.append(f'<link name="{child}">{_inertial(rng, radius)}</link>')
        axis = rng.normal(size=3)
        joints.append(_joint(f"axle{k}", "continuous", parent, child, rng, axis / np.linalg.norm(axis)))
        cards.append(f'[wheels.w{k}]\nlink = "{child}"\nradius_m = {_q(radius)}\n'
                     f'width_m = {_q(0.03)}\ntyre_radius_m = {_q(rng.uniform(0.0, 0.015))}\n'
                     f'centre_offset_m = {_q(0.02 * k - 0.01)}\n')
    (folder / "robot.urdf").write_text('<?xml version="1.0"?>\n<robot name="random">\n' + "\n".join(links + joints)
                                       + "\n</robot>\n", encoding="utf-8")
    card = ['[robot]\nname = "random tree"\nurdf = "robot.urdf"\n',
            '[provenance]\n"*" = { provenance = "estimated", source = "random test robot" }\n', *cards]
    leader, follower = movable[0][0], movable[1][0]
    for name, kind in movable:
        unit = "m" if kind == "prismatic" else "deg"
        if name == follower:
            card.append(f'[joints.{name}]\nrole = "coupled"\nleader = "{leader}"\nratio = {_q(rng.uniform(-2, 2))}\n')
        else:
            role = "passive" if rng.uniform() < 0.3 else "locked"
            card.append(f'[joints.{name}]\nrole = "{role}"\nlimits_{unit} = {_q([-1.0, 1.0])}\n'
                        f'default_{unit} = {_q(0.0)}\n')
    card += [f'[joints.axle{k}]\nrole = "spin"\n' for k in range(n_wheels)]
    card.append("[approach]\nspeed_m_s = " + _q(1.0) + "\nwheels_rolling = " + _q(True) + "\n")
    card.append('[impact]\nwheel_spins = { value = "free", provenance = "estimated", source = "test" }\n')
    card.append("[margins]\nstability_m = " + _q(0.01) + "\ncollision_m = " + _q(0.01) + "\n")
    card.append(_parameters(folder))
    path = folder / "card.toml"
    path.write_text("\n".join(card), encoding="utf-8")
    return path


def _joint(name: str, kind: str, parent: str, child: str, rng: np.random.Generator, axis: np.ndarray) -> str:
    xyz = " ".join(repr(float(v)) for v in rng.uniform(-0.3, 0.3, 3))
    rpy = " ".join(repr(float(v)) for v in rng.uniform(-math.pi, math.pi, 3))
    limit = '<limit lower="-1" upper="1" effort="0" velocity="0"/>' if kind in ("revolute", "prismatic") else ""
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{" ".join(repr(float(a)) for a in axis)}"/>{limit}</joint>')


def _parameters(folder: Path) -> str:
    """Design parameters on numbers of the written URDF (their current values)."""
    import xml.etree.ElementTree as ET

    root = ET.parse(folder / "robot.urdf").getroot()
    j1 = root.find("joint[@name='j1']")
    origin_x = float(j1.find("origin").get("xyz").split()[0])
    link2 = root.find("link[@name='link2']/inertial")
    mass = float(link2.find("mass").get("value"))
    com_y = float(link2.find("origin").get("xyz").split()[1])
    iyy = float(link2.find("inertia").get("iyy"))
    out = []
    for name, value, target in (("origin_x", origin_x, "joint.j1.origin.x"), ("mass", mass, "link.link2.mass"),
                                ("com_y", com_y, "link.link2.com.y"), ("iyy", iyy, "link.link2.inertia.iyy")):
        out.append(f'[parameters.{name}]\nvalue = {value!r}\nprovenance = "estimated"\nsource = "test"\n'
                   f'targets = ["{target}"]\n')
    return "\n".join(out)


def _q(value: object) -> str:
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, list):
        text = "[" + ", ".join(repr(float(v)) for v in value) + "]"
    else:
        text = repr(float(value))
    return f'{{ value = {text}, provenance = "estimated", source = "random test robot" }}'
