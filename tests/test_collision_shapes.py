"""Collision shapes: read from the URDF, and their distances against an independent geometry library.

- A shape's clearance above a plane (its support function, :mod:`constraints.shapes3d`)
  is the distance coal (hpp-fcl, the library behind Pinocchio's collision checking) finds
  between the shape and the half-space, boxes, cylinders, spheres and capsules at random
  poses, penetrating or not.
- Between spheres, capsules and their like the distance is coal's; wherever a box takes
  part it is a lower bound that never exceeds coal's (so a configuration meeting it is
  one whose shapes are that far apart), and it is not positive for shapes that overlap.
- The CasADi expressions the NLP is built from are the numeric ones.
- ``<collision>`` elements: the four kinds with their origins; meshes replaced by their
  bounding box (STL binary and ASCII, OBJ, ``package://`` names) with a note, or left out
  with a note; capsules, which Pinocchio's parser does not know, do not reach it.
"""

from __future__ import annotations

import json
import math
import shutil
import struct
from pathlib import Path

import casadi as ca
import coal
import numpy as np
import pytest

from admissible_energy.constraints.shapes3d import place, plane_pieces, shape_distance
from admissible_energy.dynamics.robot.card import builtin_card_path
from admissible_energy.dynamics.robot.collision_shapes import rpy_rotation_np
from admissible_energy.dynamics.robot.urdf_reader import read_urdf

SEED = 20250817
KINDS = ("box", "cylinder", "sphere", "capsule")


def _coal_shape(kind: str, size: tuple[float, ...]) -> coal.ShapeBase:
    return {"box": lambda: coal.Box(*size), "sphere": lambda: coal.Sphere(size[0]),
            "capsule": lambda: coal.Capsule(size[0], size[1]), "cylinder": lambda: coal.Cylinder(size[0], size[1])}[kind]()


def _random_shape(rng: np.random.Generator, kind: str | None = None) -> tuple:
    kind = kind or str(rng.choice(KINDS))
    size = {"box": tuple(rng.uniform(0.01, 0.3, 3)), "sphere": (rng.uniform(0.01, 0.1),)}.get(
        kind, (rng.uniform(0.01, 0.1), rng.uniform(0.01, 0.3)))
    return kind, size, rpy_rotation_np(*rng.uniform(-math.pi, math.pi, 3)), rng.uniform(-0.2, 0.2, 3)


#: coal's GJK tolerance. Tighter is not better: at 1e-12 a one-ulp change of a rotation moves
#: some box or cylinder distances by 4e-9 m, and at 1e-13 GJK no longer converges in double
#: precision on some pairs, returning a distance far too small (or -1.8e308) that a one-ulp
#: change of the input turns right again; the reference then hung on the last bits of the
#: process's arithmetic, so on what had run before it. At 1e-10 the distances move by at most
#: 1e-11 m under such a change, and ours exceeds none of them by more than 1e-11 m.
GJK_TOLERANCE = 1e-10


def _coal_distance(a: tuple, b_shape: coal.ShapeBase, b_pose: coal.Transform3s) -> float:
    kind, size, R, c = a
    request = coal.DistanceRequest()
    request.gjk_tolerance = GJK_TOLERANCE
    return coal.distance(_coal_shape(kind, size), coal.Transform3s(R, c), b_shape, b_pose, request,
                         coal.DistanceResult())


@pytest.mark.parametrize("kind", KINDS)
def test_plane_clearance_is_the_shapes_own_distance(kind: str) -> None:
    rng = np.random.default_rng(SEED)
    for _ in range(300):
        shape = _random_shape(rng, kind)
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        offset = rng.uniform(-0.2, 0.2)
        ours = min(plane_pieces(place(*shape), normal)) - offset
        theirs = _coal_distance(shape, coal.Halfspace(normal, offset), coal.Transform3s())
        # coal's box-halfspace answer moved by up to 8e-12 m depending on what ran before it
        # in the process (the closed form here does not): 1e-11 m, coal's own accuracy.
        assert ours == pytest.approx(theirs, abs=1e-11)


def test_a_cylinder_square_on_to_the_plane_rests_on_its_end() -> None:
    ours = min(plane_pieces(place("cylinder", (0.05, 0.2), np.eye(3), np.array([0.0, 0.0, 0.3])), [0.0, 0.0, 1.0]))
    assert ours == pytest.approx(0.2, abs=1e-15)


def test_distances_between_shapes() -> None:
    swept, boxes, overlapping = 0, 0, 0
    for a, b in _pairs(3000):
        ours = float(shape_distance(place(*a), place(*b)))
        theirs = _coal_distance(a, _coal_shape(b[0], b[1]), coal.Transform3s(b[2], b[3]))
        if theirs <= 0.0:
            overlapping += 1
            assert ours <= 1e-12, (a[0], b[0])
        elif {a[0], b[0]} <= {"sphere", "capsule"}:
            swept += 1
            assert ours == pytest.approx(theirs, abs=1e-12)
        else:
            boxes += 1
            # coal's GJK on curved shapes converges to about 1e-11 m even at a tight tolerance.
            assert ours <= theirs + 1e-10, (a[0], b[0])
    assert min(swept, boxes, overlapping) > 100


def _pairs(count: int) -> list[tuple[tuple, tuple]]:
    rng = np.random.default_rng(SEED + 1)
    return [(_random_shape(rng), _random_shape(rng)) for _ in range(count)]


def test_the_reference_distances_do_not_hang_on_the_last_bit() -> None:
    """coal's distance at :data:`GJK_TOLERANCE` moves by no more than its accuracy when the
    input rotation changes by one ulp: the comparison above cannot depend on rounding (at
    1e-13, pair 900, a box and a cylinder 0.0929 m apart, read 0.0347 m in some processes)."""
    jitter = np.random.default_rng(SEED + 3)
    checked = 0
    for a, b in _pairs(3000):
        if "box" not in (a[0], b[0]) and "cylinder" not in (a[0], b[0]):
            continue
        checked += 1
        reference = _coal_distance(a, _coal_shape(b[0], b[1]), coal.Transform3s(b[2], b[3]))
        for _ in range(3):
            turned = a[2] * (1.0 + jitter.choice([-1.0, 0.0, 1.0], size=(3, 3)) * np.finfo(float).eps)
            moved = _coal_distance((a[0], a[1], turned, a[3]), _coal_shape(b[0], b[1]), coal.Transform3s(b[2], b[3]))
            assert moved == pytest.approx(reference, abs=1e-10), (a[0], b[0])
    assert checked > 1000


def test_a_box_face_on_is_exact() -> None:
    box = place("box", (0.2, 0.2, 0.2), np.eye(3), np.zeros(3))
    sphere = place("sphere", (0.05,), np.eye(3), np.array([0.3, 0.02, -0.01]))
    assert float(shape_distance(box, sphere)) == pytest.approx(0.3 - 0.1 - 0.05, abs=1e-15)


def test_the_nlp_expressions_are_the_numeric_ones() -> None:
    rng = np.random.default_rng(SEED + 2)
    x = ca.SX.sym("x", 6)
    for _ in range(40):
        (ka, sa, Ra, _), (kb, sb, Rb, _) = _random_shape(rng), _random_shape(rng)
        centre_a, centre_b = x[0:3], x[3:6]
        symbolic = ca.Function("f", [x], [ca.vertcat(shape_distance(place(ka, sa, ca.DM(Ra), centre_a),
                                                                    place(kb, sb, ca.DM(Rb), centre_b)),
                                                     *plane_pieces(place(ka, sa, ca.DM(Ra), centre_a), [0.0, 0.6, 0.8]))])
        value = rng.uniform(-0.2, 0.2, 6)
        numeric = [float(shape_distance(place(ka, sa, Ra, value[0:3]), place(kb, sb, Rb, value[3:6]))),
                   *plane_pieces(place(ka, sa, Ra, value[0:3]), [0.0, 0.6, 0.8])]
        assert np.asarray(symbolic(value)).ravel() == pytest.approx(numeric, abs=1e-12)


URDF = """<robot name="shapes">
  <link name="base">
    <inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><origin xyz="0.1 0 0.2" rpy="0 1.5707963267948966 0"/><geometry><box size="0.3 0.2 0.1"/></geometry></collision>
    <collision><geometry><capsule radius="0.02" length="0.1"/></geometry></collision>
    {extra}
  </link>
  <link name="arm">
    <inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><sphere radius="0.03"/></geometry></collision>
  </link>
  <joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="0" velocity="0"/></joint>
</robot>"""


def test_collision_elements_are_read() -> None:
    urdf = read_urdf(URDF.format(extra='<collision><geometry><cylinder radius="0.01" length="0.5"/></geometry></collision>'))
    shapes = {s.name: s for s in urdf.shapes}
    assert list(shapes) == ["base_0", "base_1", "base_2", "arm"]
    assert (shapes["base_0"].kind, shapes["base_0"].size, shapes["base_0"].xyz) == ("box", (0.3, 0.2, 0.1), (0.1, 0.0, 0.2))
    assert shapes["base_0"].rpy == pytest.approx((0.0, math.pi / 2, 0.0))
    assert (shapes["base_1"].kind, shapes["base_1"].radius_m, shapes["base_1"].half_length_m) == ("capsule", 0.02, 0.05)
    assert (shapes["base_2"].kind, shapes["base_2"].size) == ("cylinder", (0.01, 0.5))
    assert (shapes["arm"].kind, shapes["arm"].link, shapes["arm"].size) == ("sphere", "arm", (0.03,))
    assert urdf.notes == ()


def _binary_stl(path: Path, vertices: np.ndarray) -> None:
    triangles = vertices.reshape(-1, 3, 3)
    data = b"\0" * 80 + struct.pack("<I", len(triangles))
    for tri in triangles:
        data += struct.pack("<3f", 0, 0, 1) + struct.pack("<9f", *tri.ravel()) + b"\0\0"
    path.write_bytes(data)


def _ascii_stl(path: Path, vertices: np.ndarray) -> None:
    lines = ["solid s"] + [f"vertex {x} {y} {z}" for x, y, z in vertices] + ["endsolid s"]
    path.write_text("\n".join(lines), encoding="utf-8")


def _obj(path: Path, vertices: np.ndarray) -> None:
    path.write_text("\n".join(f"v {x} {y} {z}" for x, y, z in vertices) + "\nf 1 2 3\n", encoding="utf-8")


@pytest.mark.parametrize("writer, name", [(_binary_stl, "part.stl"), (_ascii_stl, "part.stl"), (_obj, "part.obj")])
def test_a_mesh_is_replaced_by_its_bounding_box(writer, name: str, tmp_path: Path) -> None:
    vertices = np.array([[0.0, -0.1, 0.2], [0.4, 0.1, 0.3], [0.2, 0.0, 0.25]])
    (tmp_path / "meshes").mkdir()
    writer(tmp_path / "meshes" / name, vertices)
    mesh = (f'<collision><origin xyz="0 0 1"/><geometry><mesh filename="package://shapes/meshes/{name}" '
            'scale="0.5 1 2"/></geometry></collision>')
    path = tmp_path / "robot.urdf"
    path.write_text(URDF.format(extra=mesh), encoding="utf-8")
    urdf = read_urdf(path.read_text(encoding="utf-8"), str(path))
    box = next(s for s in urdf.shapes if s.name == "base_2")
    assert box.kind == "box"
    assert box.size == pytest.approx((0.2, 0.2, 0.2), abs=1e-6)
    assert box.xyz == pytest.approx((0.1, 0.0, 1.5), abs=1e-6)
    assert len(urdf.notes) == 1 and "replaced by its bounding box (0.2 x 0.2 x 0.2 m)" in urdf.notes[0]


def test_a_mirrored_mesh_is_bounded_by_its_mirror_image(tmp_path: Path) -> None:
    _obj(tmp_path / "part.obj", np.array([[0.0, -0.1, 0.2], [0.4, 0.1, 0.3], [0.2, 0.0, 0.25]]))
    path = tmp_path / "robot.urdf"
    path.write_text(URDF.format(extra='<collision><geometry><mesh filename="part.obj" scale="-1 1 1"/></geometry>'
                                      '</collision>'), encoding="utf-8")
    box = next(s for s in read_urdf(path.read_text(encoding="utf-8"), str(path)).shapes if s.name == "base_2")
    assert box.size == pytest.approx((0.4, 0.2, 0.1), abs=1e-12)
    assert box.xyz == pytest.approx((-0.2, 0.0, 0.25), abs=1e-12)


@pytest.mark.parametrize("filename, reason", [("missing.stl", "not found beside the URDF"),
                                              ("part.dae", "format .dae is not read")])
def test_a_mesh_that_cannot_be_read_is_left_out_with_a_note(filename: str, reason: str, tmp_path: Path) -> None:
    (tmp_path / "part.dae").write_text("<COLLADA/>", encoding="utf-8")
    path = tmp_path / "robot.urdf"
    path.write_text(URDF.format(extra=f'<collision><geometry><mesh filename="{filename}"/></geometry></collision>'),
                    encoding="utf-8")
    urdf = read_urdf(path.read_text(encoding="utf-8"), str(path))
    assert [s.name for s in urdf.shapes] == ["base_0", "base_1", "arm"]
    assert len(urdf.notes) == 1 and reason in urdf.notes[0] and "left out" in urdf.notes[0]


def _rover_with(tmp_path: Path, collision: str) -> Path:
    folder = tmp_path / "rover"
    shutil.copytree(builtin_card_path("rocker_bogie").parent, folder, ignore=shutil.ignore_patterns("__pycache__"))
    urdf = folder / "robot.urdf"
    urdf.write_text(urdf.read_text(encoding="utf-8").replace('<link name="chassis">', f'<link name="chassis">{collision}',
                                                             1), encoding="utf-8")
    return folder / "card.toml"


def test_a_capsule_robot_runs_without_parser_chatter(tmp_path: Path, run_subprocess) -> None:
    """Pinocchio's URDF parser does not know capsules (it prints an error and drops the
    element); the model it builds never sees the collision elements."""
    card = _rover_with(tmp_path, '<collision><geometry><capsule radius="0.05" length="0.3"/></geometry></collision>')
    run = run_subprocess(["evaluate", "--robot", str(card), "--q", "knee=0", "--angle", "30", "--json"])
    assert run.code == 0 and run.err == "", run.err
    assert json.loads(run.out)["warnings"] == []


def test_a_mesh_note_is_a_warning(tmp_path: Path, run_cli) -> None:
    card = _rover_with(tmp_path, '<collision><geometry><mesh filename="chassis.stl"/></geometry></collision>')
    run = run_cli(["evaluate", "--robot", str(card), "--q", "knee=0", "--angle", "30", "--json"])
    assert run.code == 0
    assert run.err.startswith("admissible: warning: URDF link 'chassis' collision 0: mesh 'chassis.stl' cannot be read")
    assert run.err.count("\n") == 1
    assert json.loads(run.out)["warnings"] == [run.err.removeprefix("admissible: warning: ").strip()]
