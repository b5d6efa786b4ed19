"""Why the sweep's minima of T_a are degenerate: a real invariance of the locked-joint impact.

When the slope is the only active contact, the joints are locked and the wheel spins free,
the vehicle meets the slope as one rigid body of mass ``m`` whose wheels keep spinning: the
slope's impulse acts along the slope normal through the front wheel centre, so it exerts no
torque on a wheel about its axle. The effective mass along that normal is
``1 / (1/m + d^2 / I')``, ``d`` the distance (m) of the vehicle COM from the normal line
and ``I'`` the pitch inertia about the COM with the wheels as point masses. ``T_c`` is
largest, and ``T_a`` smallest, where ``d = 0``::

    T_a = 1/2 m v^2 cos^2(theta) + sum_wheels 1/2 I_w (v / r)^2

which holds for every configuration with its COM on the line, whatever ``I'`` and however
the mass is spread over the limbs: ``d(q) = 0`` is one equation in four joint angles, so
the minimisers form a family (a surface where one joint sits on its limit). Both the
symbolic model and Pinocchio give it; a rear ground impulse or a heavier rear leg breaks it.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from admissible_energy.dynamics.indicators import admissible_energy, evaluate, lock_rows
from admissible_energy.dynamics.model import CONTACTS, model_functions
from admissible_energy.dynamics.platform import Platform, default_platform_path, read_platform_text
from admissible_energy.dynamics.reference import reference_for
from admissible_energy.optim.link_lengths import with_link_lengths
from admissible_energy.optim.verification import reevaluate

#: The committed sweep's grid point where re-running moved the minimum by up to 1.1 rad.
LINKS_M = (0.06, 0.1275)
ANGLE_RAD = math.radians(25.0)
#: (RE, RS) of the family's members, deg: the two minima the sweep found there and one between.
REAR_DEG = ((84.41306626063889, 16.3011297351574), (52.857, 37.501), (21.3, 58.7))
SWEEP = Path(__file__).resolve().parents[1] / "results" / "sweep"


def slope_normal_arm_m(platform: Platform, q: np.ndarray, angle_rad: float) -> float:
    """Signed distance (m) of the vehicle COM from the slope normal through the front wheel
    centre, at the contact pose of the joint angles ``q`` (4,), rad."""
    data = model_functions(platform.wheels_rolling).impact_numeric(q, platform.vector(), angle_rad,
                                                                   platform.speed_m_s)
    com, wheels = data[4], data[5]
    normal = np.array([-math.sin(angle_rad), math.cos(angle_rad)])
    r = com - wheels[:, 1]
    return float(r[0] * normal[1] - r[1] * normal[0])


def lowest_admissible_energy_j(platform: Platform, angle_rad: float) -> float:
    """``1/2 m v^2 cos^2(theta)`` plus the spin energy of the rolling wheels, J: T_a of a
    locked vehicle whose only active contact is a slope normal through its COM."""
    p, v = platform.parameters, platform.speed_m_s
    spins = sum(p[f"{limb}.wheel.inertia_kg_m2"] * (v / p[f"{limb}.wheel.radius_m"]) ** 2 for limb in ("rear", "front"))
    # Left and right wheels lumped: two of each, so the 1/2 of each spin energy cancels.
    return 0.5 * platform.lumped_mass_kg() * v**2 * math.cos(angle_rad) ** 2 + spins


def on_family(platform: Platform, re_deg: float, rs_deg: float, angle_rad: float) -> np.ndarray:
    """Joint angles (4,), rad: FS on its lower limit, the rear joints given, FE solved so the
    COM lies on the slope normal through the front wheel centre (``d = 0``)."""
    lower, upper = platform.joint_bounds_rad()
    q = np.array([math.radians(re_deg), math.radians(rs_deg), lower[2], 0.0])

    def arm(fe: float) -> float:
        q[3] = fe
        return slope_normal_arm_m(platform, q, angle_rad)

    q[3] = brentq(arm, lower[3], 0.5 * (lower[3] + upper[3]), xtol=1e-15)
    return q


@pytest.fixture(scope="module")
def sized(platform: Platform) -> Platform:
    """The platform with the grid point's link lengths, wheel spins free at impact (the
    built-in convention, stated here because the invariance needs it)."""
    return with_link_lengths(platform, *LINKS_M).replace(spins_locked=False)


@pytest.fixture(scope="module")
def family(sized: Platform) -> list[np.ndarray]:
    """Three members of the family of minimisers, joint angles in rad."""
    return [on_family(sized, re, rs, ANGLE_RAD) for re, rs in REAR_DEG]


def test_the_family_spans_the_rear_leg(family: list[np.ndarray]) -> None:
    """The members differ by over 1 rad in RE and 0.7 rad in RS (what re-running the sweep saw)."""
    spread = np.ptp(np.array(family), axis=0)
    assert spread[0] > 1.0 and spread[1] > 0.7


def test_ta_is_the_same_along_the_family_and_equals_the_bound(sized: Platform, family: list[np.ndarray]) -> None:
    """T_a equal to 1e-9 J at every member, and equal to 1/2 m v^2 cos^2 + spins with the
    vehicle's whole mass (a rear leg missing from M would give a lower value); only the slope
    carries an impulse."""
    bound = lowest_admissible_energy_j(sized, ANGLE_RAD)
    for q in family:
        result = evaluate(sized, q, ANGLE_RAD)
        assert result.active_contacts == ("front_slope",)
        assert result.Ta == pytest.approx(bound, abs=1e-9)
        assert result.Tc == pytest.approx(0.5 * sized.lumped_mass_kg() * (sized.speed_m_s * math.sin(ANGLE_RAD)) ** 2,
                                          abs=1e-9)


def test_pinocchio_gives_the_same_family(sized: Platform, family: list[np.ndarray]) -> None:
    """The independent re-evaluation (Pinocchio's mass matrix and rows) gives the same T_a,
    and its mass matrix, equal to the symbolic one, changes along the family: the rear leg's
    masses are in M, and drop out of T_a only through d = 0."""
    reference = reference_for(sized)
    fn = model_functions(sized.wheels_rolling)
    matrices = []
    for q in family:
        assert reevaluate(sized, q, ANGLE_RAD, sized.speed_m_s, "numpy").indicators.Ta == pytest.approx(
            evaluate(sized, q, ANGLE_RAD).Ta, abs=1e-9)
        _, M_pin, _, _ = reference.impact_data(q, ANGLE_RAD)
        M = fn.impact_numeric(q, sized.vector(), ANGLE_RAD, sized.speed_m_s)[0]
        assert np.max(np.abs(M - M_pin)) < 1e-12
        matrices.append(M_pin)
    assert np.max(np.abs(matrices[0] - matrices[-1])) > 1e-2


def test_off_the_family_ta_rises(sized: Platform, family: list[np.ndarray]) -> None:
    """Halfway along the straight line between two members the COM leaves the normal line and
    T_a rises above the bound: T_a is not insensitive to the joints, only to moves along d = 0."""
    q = 0.5 * (family[0] + family[-1])
    assert abs(slope_normal_arm_m(sized, q, ANGLE_RAD)) > 1e-3
    assert evaluate(sized, q, ANGLE_RAD).Ta > lowest_admissible_energy_j(sized, ANGLE_RAD) + 1e-5


def test_a_rear_ground_impulse_breaks_the_invariance(sized: Platform, family: list[np.ndarray]) -> None:
    """With the rear ground contact made active as well, T_a depends on the rear leg (its
    wheel's place): along the same family it spreads by over 10 mJ."""
    fn = model_functions(sized.wheels_rolling)
    rows = [CONTACTS.index("front_slope"), CONTACTS.index("rear_ground")]
    values = []
    for q in family:
        M, A, v1 = fn.impact_numeric(q, sized.vector(), ANGLE_RAD, sized.speed_m_s)[:3]
        values.append(admissible_energy(M, np.vstack([A[rows], lock_rows(True, False)]), v1)[0])
    assert np.ptp(values) > 1e-2


def test_a_heavier_rear_leg_breaks_the_invariance(sized: Platform, family: list[np.ndarray]) -> None:
    """Moving 0.1 kg from the body into the rear lower links (50 g each, total mass and so the
    bound unchanged) moves the COM off the normal line at the family's members, by different
    amounts: their T_a differ and exceed the bound."""
    moved_kg = 0.05
    heavier = sized.replace(**{"rear.lower.mass_kg": sized.parameters["rear.lower.mass_kg"] + moved_kg,
                               "body.mass_kg": sized.parameters["body.mass_kg"] - 2 * moved_kg})
    bound = lowest_admissible_energy_j(heavier, ANGLE_RAD)
    assert bound == pytest.approx(lowest_admissible_energy_j(sized, ANGLE_RAD), abs=1e-12)
    values = [evaluate(heavier, q, ANGLE_RAD).Ta for q in family]
    assert np.ptp(values) > 1e-5
    assert min(values) > bound + 1e-4


def test_with_locked_spins_the_family_is_only_nearly_flat(sized: Platform, family: list[np.ndarray]) -> None:
    """With the wheel spins locked (the other convention) the spins' angular momentum couples
    with the pitch, whose inertia I' changes along the family: T_a is no longer the same at
    every member, though it varies by under 10 uJ (the spins' momentum is small)."""
    locked = sized.replace(spins_locked=True)
    values = [evaluate(locked, q, ANGLE_RAD).Ta for q in family]
    assert 1e-8 < np.ptp(values) < 1e-5


def test_the_committed_minima_at_the_bound_are_those_on_the_normal_line(platform: Platform) -> None:
    """Every committed minimum whose T_a is the bound (to 1e-9 J) has its COM on the slope
    normal (to 1e-8 m), and every other lies at least 0.1 mm off it (the degenerate ones are
    the first kind)."""
    table, record = SWEEP / "sweep.csv", SWEEP / "sweep.json"
    if not table.exists() or not record.exists():
        pytest.skip("the committed sweep is not part of this installation")
    built_in = hashlib.sha256(read_platform_text(default_platform_path()).encode("utf-8")).hexdigest()
    if json.loads(record.read_text(encoding="utf-8"))["platform"]["sha256"] != built_in:
        pytest.skip("the committed sweep is of another calibration of the platform")
    with open(table, newline="") as handle:
        rows = [r for r in csv.DictReader(handle) if r["objective"] == "min"]
    at_bound = 0
    for r in rows:
        sized = with_link_lengths(platform, float(r["upper_link_m"]), float(r["lower_link_m"]))
        angle = math.radians(float(r["angle_deg"]))
        q = np.array([float(r[j]) for j in ("RE", "RS", "FS", "FE")])
        arm = abs(slope_normal_arm_m(sized, q, angle))
        if float(r["value_J"]) - lowest_admissible_energy_j(sized, angle) < 1e-9:
            at_bound += 1
            assert arm < 1e-8, r
        else:
            assert arm > 1e-4, r
    assert at_bound == 71
