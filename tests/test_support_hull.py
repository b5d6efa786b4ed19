"""The support polygon of a card's wheels: the convex hull without scipy.spatial.

:func:`optim.robot_geometry.convex_hull_ccw` replaces Qhull (scipy.spatial.ConvexHull) for
the handful of wheel contacts of a card; it must give Qhull's vertices, counter-clockwise,
drop points on an edge (a rover's middle wheels) and start at the front-left-most wheel.
"""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from admissible_energy.optim.robot_geometry import convex_hull_ccw, geometry
from admissible_energy.studies.cli.robot_commands import load_robot


def test_the_hull_is_qhulls_up_to_where_it_starts() -> None:
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(7)
    for _ in range(300):
        points = rng.normal(size=(int(rng.integers(3, 10)), 2))
        theirs = ConvexHull(points).vertices.tolist()
        mine = convex_hull_ccw(points)
        start = mine.index(theirs[0])
        assert mine[start:] + mine[:start] == theirs


def test_a_point_on_an_edge_is_no_vertex_and_the_front_left_comes_first() -> None:
    # Six wheels of a rover seen from above (x forward, y left): the middle ones on the sides.
    wheels = np.array([[0.3, 0.31], [-0.05, 0.31], [-0.35, 0.31], [0.3, -0.31], [-0.05, -0.31], [-0.35, -0.31]])
    assert convex_hull_ccw(wheels) == [0, 2, 5, 3]
    square = np.array([[-1.0, 1.0], [-1.0, -1.0], [1.0, 1.0], [1.0, -1.0]])
    assert convex_hull_ccw(square) == [2, 0, 1, 3]


@pytest.mark.parametrize("robot, hull", [
    ("thesis_platform", ("front_left", "rear_left", "rear_right", "front_right")),
    ("rocker_bogie", ("front_left", "rear_left", "rear_right", "front_right")),
])
def test_the_shipped_cards_support_polygons(robot: str, hull: tuple[str, ...]) -> None:
    card = load_robot(argparse.Namespace(robot=robot, passive=None, locked=None))
    assert geometry(card).hull == hull and geometry(card).front == ("front_left", "front_right")
