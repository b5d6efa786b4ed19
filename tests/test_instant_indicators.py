"""Indicators at any instant: the first contact reproduced, contacts from normals, bad input."""

import math

import numpy as np
import pytest

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.instant_indicators import WheelContact, instant_indicators
from admissible_energy.dynamics.model import model_functions
from admissible_energy.dynamics.platform import load_platform
from admissible_energy.dynamics.terrain_profile import build, normal_of

CASES = [([45.0, 45.0, -45.0, -45.0], 30.0), ([85.0, 72.0, -16.0, 7.7], 20.0), ([0.0, 30.0, -60.0, -80.0], 55.0)]


@pytest.fixture(scope="module")
def platform():
    return load_platform()


def first_contact(platform, q_deg, angle_deg, ground_sign=1.0):
    q, a = np.radians(q_deg), math.radians(angle_deg)
    _, _, v1, g, _, _ = model_functions(platform.wheels_rolling).impact_numeric(q, platform.vector(), a,
                                                                                  platform.speed_m_s)
    # the slope normal as the terrain profile gives it, for the wheel's next contact ahead
    contact = build("slope", {"angle_rad": a}).next_contact(-10.0, platform.parameters["front.wheel.radius_m"])
    up = tuple(ground_sign * normal_of(0.0))
    contacts = [WheelContact("front_slope", "front", tuple(contact.normal), new=True),
                WheelContact("front_ground", "front", up), WheelContact("rear_ground", "rear", up)]
    return np.array(g), np.array(v1), contacts


@pytest.mark.parametrize("q_deg, angle_deg", CASES)
@pytest.mark.parametrize("spins_locked", [False, True])
def test_first_contact_equals_evaluate(platform, q_deg, angle_deg, spins_locked):
    pl = platform.replace(spins_locked=spins_locked)
    g, v, contacts = first_contact(pl, q_deg, angle_deg)
    ref = evaluate(pl, np.radians(q_deg), math.radians(angle_deg))
    got = instant_indicators(pl, g, v, contacts)
    for name in ("T", "Ta", "Tc", "Ta_ul", "T_post"):
        assert abs(getattr(got, name) - getattr(ref, name)) <= 1e-10, name
    assert got.active_contacts == ref.active_contacts
    for name, value in ref.impulses_Ns.items():
        assert got.impulses_Ns[name] == pytest.approx(value, abs=1e-10)


def test_a_ground_normal_of_the_wrong_sign_is_seen(platform):
    """A planted sign error (ground normals into the terrain) changes the active set and T_a."""
    q_deg, angle_deg = CASES[0]
    ref = evaluate(platform, np.radians(q_deg), math.radians(angle_deg))
    g, v, contacts = first_contact(platform, q_deg, angle_deg, ground_sign=-1.0)
    wrong = instant_indicators(platform, g, v, contacts)
    assert abs(wrong.Ta - ref.Ta) > 1e-3 and wrong.active_contacts != ref.active_contacts


def test_a_later_state_differs_from_the_first_contact(platform):
    """The state matters: the same contacts with the body pitched up the slope give another T_a."""
    q_deg, angle_deg = CASES[0]
    g, v, contacts = first_contact(platform, q_deg, angle_deg)
    at_contact = instant_indicators(platform, g, v, contacts)
    g2 = g.copy()
    g2[2] += math.radians(10.0)
    later = instant_indicators(platform, g2, v, contacts)
    assert abs(later.Ta - at_contact.Ta) > 1e-3 and later.T == pytest.approx(at_contact.T, rel=1e-6)


@pytest.mark.parametrize("change, words", [
    ({"wheel": "middle"}, "wheel is 'middle'"),
    ({"normal": (0.0, 2.0)}, "unit 2-vector"),
    ({"normal": (float("nan"), 1.0)}, "unit 2-vector"),
])
def test_bad_contacts_are_refused(platform, change, words):
    g, v, contacts = first_contact(platform, *CASES[0])
    bad = WheelContact(**{"name": "x", "wheel": "front", "normal": (0.0, 1.0), "new": True, **change})
    with pytest.raises(InputError, match=words):
        instant_indicators(platform, g, v, [bad, *contacts[1:]])


def test_bad_state_and_method_are_refused(platform):
    g, v, contacts = first_contact(platform, *CASES[0])
    with pytest.raises(InputError, match="g must be 9"):
        instant_indicators(platform, g[:5], v, contacts)
    with pytest.raises(InputError, match="impact method"):
        instant_indicators(platform, g, v, contacts, method="guess")
    with pytest.raises(InputError, match="contacts is empty"):
        instant_indicators(platform, g, v, [])
