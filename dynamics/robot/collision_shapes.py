"""Collision shapes of a URDF's links: the bodies checked against the terrain and each other.

A link's ``<collision>`` elements give its shapes, each in the link frame (the element's
``<origin>``)::

    <box size="X Y Z"/>                     edges, m, centred on the origin
    <cylinder radius="R" length="L"/>       axis along the shape's z, centred
    <sphere radius="R"/>
    <capsule radius="R" length="L"/>        a cylinder of length L with hemispherical caps

A ``<mesh filename="..." scale="..."/>`` is replaced by the box bounding its vertices
(ASCII or binary STL, Wavefront OBJ; ``package://`` names are looked up beside the URDF
and in the folders above it), and a note says so; a mesh that cannot be read is left out,
with a note. The card's collision points (:mod:`dynamics.robot.card`) stay for what the
URDF does not describe. The shapes do not follow the design parameters: they sit where
the URDF puts them in their link's frame. No shape reaches more than 10 m from its link's
origin (:func:`dynamics.plausibility.check_reach`, the bound on a robot's lengths and
offsets), and no factor of a mesh's scale is zero (a negative one mirrors it).
"""

from __future__ import annotations

import dataclasses
import math
import struct
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import RobotCardError
from ..plausibility import check_reach

KINDS = ("box", "cylinder", "sphere", "capsule")
#: Mesh files larger than this are not read (their link keeps no shape, with a note), bytes.
MAX_MESH_BYTES = 50_000_000
#: Folders above the URDF searched for a ``package://`` mesh.
PACKAGE_DEPTH = 4


@dataclasses.dataclass(frozen=True)
class CollisionShape:
    """One convex collision shape of a link.

    Attributes
    ----------
    name
        ``<link>``, or ``<link>_<k>`` (k from 0 in file order) when the link has several.
    link
        The link whose frame carries the shape.
    kind
        ``box``, ``cylinder``, ``sphere`` or ``capsule``.
    size
        Box edges (x, y, z); cylinder and capsule (radius, length); sphere (radius,); m.
    xyz, rpy
        The shape's frame in the link frame: translation (m) and roll-pitch-yaw (rad).
    """

    name: str
    link: str
    kind: str
    size: tuple[float, ...]
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]

    @property
    def radius_m(self) -> float:
        """Radius of a sphere, cylinder or capsule (0 for a box), m."""
        return 0.0 if self.kind == "box" else self.size[0]

    @property
    def half_length_m(self) -> float:
        """Half the axis length of a cylinder or capsule (0 for a sphere or box), m."""
        return self.size[1] / 2 if self.kind in ("cylinder", "capsule") else 0.0


def rpy_rotation_np(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)`` (3, 3), the URDF convention."""
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _numbers(element: ET.Element, attribute: str, n: int, what: str, default: str | None = None) -> tuple[float, ...]:
    text = element.get(attribute, default)
    if text is None:
        raise RobotCardError(f"{what} has no {attribute!r} attribute")
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        values = ()
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise RobotCardError(f"{what} {attribute} is {text!r}; it must be {n} finite number{'s' if n > 1 else ''}")
    return values


def _positive(values: tuple[float, ...], attribute: str, what: str) -> tuple[float, ...]:
    if not all(v > 0.0 for v in values):
        raise RobotCardError(f"{what} {attribute} is {' '.join(f'{v:g}' for v in values)}; it must be positive (m)")
    return values


def read_collisions(link: ET.Element, name: str, folder: Path | None) -> tuple[list[CollisionShape], list[str]]:
    """The shapes of a ``<link>`` element and the notes on meshes replaced or left out.

    ``folder`` is the URDF's folder (meshes are looked up from there); ``None`` when the
    URDF came as text, so that no mesh can be read.

    Raises
    ------
    RobotCardError
        One line naming the link and the attribute: a shape without geometry, of an
        unknown kind, with a size that is not positive and finite (or a mesh scale with a
        zero factor), or
        reaching more than 10 m from the link's origin.
    """
    found: list[tuple[str, tuple[float, ...], tuple[float, ...], tuple[float, ...]]] = []
    notes = []
    checked = 0
    for k, element in enumerate(link.findall("collision")):
        what = f"URDF link {name!r} collision {k}"
        xyz, rpy = (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        origin = element.find("origin")
        if origin is not None:
            xyz = _numbers(origin, "xyz", 3, f"{what} origin", "0 0 0")
            rpy = _numbers(origin, "rpy", 3, f"{what} origin", "0 0 0")
        geometry = element.find("geometry")
        shapes = list(geometry) if geometry is not None else []
        if len(shapes) != 1:
            raise RobotCardError(f"{what} has {len(shapes)} shapes in its <geometry>; it needs exactly one of "
                                 f"{', '.join(KINDS)}, mesh")
        shape = shapes[0]
        if shape.tag == "box":
            found.append(("box", _positive(_numbers(shape, "size", 3, f"{what} box"), "size", f"{what} box"), xyz, rpy))
        elif shape.tag == "sphere":
            found.append(("sphere", _positive(_numbers(shape, "radius", 1, f"{what} sphere"), "radius",
                                              f"{what} sphere"), xyz, rpy))
        elif shape.tag in ("cylinder", "capsule"):
            radius = _positive(_numbers(shape, "radius", 1, f"{what} {shape.tag}"), "radius", f"{what} {shape.tag}")
            length = _numbers(shape, "length", 1, f"{what} {shape.tag}")
            if shape.tag == "cylinder":
                _positive(length, "length", f"{what} cylinder")
            elif length[0] < 0.0:
                raise RobotCardError(f"{what} capsule length is {length[0]:g}; it must be at least 0 m")
            found.append((shape.tag, radius + length, xyz, rpy))
        elif shape.tag == "mesh":
            box, note = _mesh_box(shape, what, folder, xyz, rpy)
            notes.append(note)
            if box is not None:
                found.append(box)
        else:
            raise RobotCardError(f"{what} is a <{shape.tag}>; supported: {', '.join(KINDS)}, mesh")
        if len(found) > checked:
            kind, size, centre, _ = found[-1]
            shown = f"{what} ({'the box bounding its mesh' if shape.tag == 'mesh' else kind})"
            reach = math.hypot(*centre) + _circumradius(kind, size)
            # A mesh whose scaled vertices overflow has no finite box: it reaches beyond any bound.
            check_reach(shown, math.inf if math.isnan(reach) else reach, RobotCardError)
            checked = len(found)
    several = len(found) > 1
    out = [CollisionShape(f"{name}_{k}" if several else name, name, kind, size, xyz, rpy)
           for k, (kind, size, xyz, rpy) in enumerate(found)]
    return out, notes


def _circumradius(kind: str, size: tuple[float, ...]) -> float:
    """Radius (m) of the smallest sphere about a shape's centre that holds it."""
    if kind == "box":
        return 0.5 * math.hypot(*size)
    if kind == "sphere":
        return size[0]
    if kind == "capsule":
        return size[0] + size[1] / 2
    return math.hypot(size[0], size[1] / 2)


def _mesh_box(shape: ET.Element, what: str, folder: Path | None, xyz: tuple[float, ...], rpy: tuple[float, ...]
              ) -> tuple[tuple | None, str]:
    """The box bounding a mesh (in the link frame) and the note that says so, or ``None`` and why not."""
    filename = shape.get("filename", "")
    scale = np.array(_numbers(shape, "scale", 3, f"{what} mesh", "1 1 1"))
    if not np.all(scale != 0.0):
        # A negative factor mirrors the mesh (published URDFs mirror left and right parts so);
        # a zero one flattens it to nothing.
        raise RobotCardError(f"{what} mesh scale is {' '.join(f'{v:g}' for v in scale)}; each factor must be nonzero "
                             "(negative mirrors the mesh)")
    path = _mesh_path(filename, folder)
    try:
        if path is None:
            raise ValueError("the file is not found beside the URDF" if folder is not None
                             else "the URDF was given as text, not as a file")
        vertices = mesh_vertices(path)
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        return None, (f"{what}: mesh {filename!r} cannot be read ({reason}); left out: give the link a box, cylinder, "
                      "sphere or capsule, or the card collision points")
    # A vertex that overflows once scaled is refused by the box's reach (read_collisions).
    with np.errstate(over="ignore", invalid="ignore"):
        vertices = vertices * scale
        lo, hi = vertices.min(axis=0), vertices.max(axis=0)
        edges = np.maximum(hi - lo, 1e-6)
        centre = np.asarray(xyz) + rpy_rotation_np(*rpy) @ ((lo + hi) / 2)
    box = ("box", tuple(float(e) for e in edges), tuple(float(c) for c in centre), tuple(rpy))
    size = " x ".join(f"{e:.4g}" for e in edges)
    return box, f"{what}: mesh {filename!r} replaced by its bounding box ({size} m)"


def _mesh_path(filename: str, folder: Path | None) -> Path | None:
    if folder is None or not filename:
        return None
    if filename.startswith("file://"):
        candidates = [Path(filename[len("file://"):])]
    elif filename.startswith("package://"):
        package, _, rest = filename[len("package://"):].partition("/")
        above = [folder, *list(folder.parents)[:PACKAGE_DEPTH]]
        candidates = [base / part for base in above for part in (rest, f"{package}/{rest}")]
    else:
        candidates = [folder / filename]
    return next((c for c in candidates if c.is_file()), None)


def mesh_vertices(path: Path) -> np.ndarray:
    """Vertices (k, 3) of an STL (ASCII or binary) or OBJ file, in its own units.

    Raises
    ------
    ValueError, OSError
        For a file too large, of another format, or without vertices.
    """
    if path.stat().st_size > MAX_MESH_BYTES:
        raise ValueError(f"more than {MAX_MESH_BYTES} bytes")
    data = path.read_bytes()
    suffix = path.suffix.lower()
    if suffix == ".stl":
        count = struct.unpack_from("<I", data, 80)[0] if len(data) >= 84 else -1
        if len(data) == 84 + 50 * count:
            triangles = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                                      count=count, offset=84)
            vertices = triangles["v"].reshape(-1, 3).astype(float)
        else:
            vertices = _text_vertices(data, "vertex")
    elif suffix == ".obj":
        vertices = _text_vertices(data, "v")
    else:
        raise ValueError(f"format {suffix or 'without suffix'} is not read (STL and OBJ are)")
    if vertices.size == 0 or not np.all(np.isfinite(vertices)):
        raise ValueError("no finite vertices")
    return vertices


def _text_vertices(data: bytes, keyword: str) -> np.ndarray:
    rows = []
    for line in data.decode("utf-8", errors="replace").splitlines():
        parts = line.split()
        if len(parts) >= 4 and parts[0] == keyword:
            try:
                rows.append([float(v) for v in parts[1:4]])
            except ValueError:
                raise ValueError(f"a {keyword!r} line is not three numbers: {line.strip()[:60]!r}") from None
    return np.array(rows, dtype=float).reshape(-1, 3)


def without_geometry(text: str) -> str:
    """The URDF text without ``<collision>`` and ``<visual>`` elements, for Pinocchio's
    model (which uses neither, and whose parser does not know every shape the toolkit reads)."""
    root = ET.fromstring(text)
    if not any(link.find(tag) is not None for link in root.findall("link") for tag in ("collision", "visual")):
        return text
    for link in root.findall("link"):
        for element in [*link.findall("collision"), *link.findall("visual")]:
            link.remove(element)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode")
