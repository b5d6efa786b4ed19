"""Platform descriptions: the built-in file loads, carries provenance, and replace() validates."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from admissible_energy.dynamics.errors import AdmissibleError, PlatformError
from admissible_energy.dynamics.platform import (
    JOINTS,
    PARAMETER_NAMES,
    PROVENANCES,
    Platform,
    load_platform,
    parse_platform,
    to_toml,
)


def test_builtin_platform_loads(platform: Platform) -> None:
    """The built-in description loads with every model parameter, limit and margin."""
    assert platform.name.strip()
    assert set(platform.parameters) == set(PARAMETER_NAMES)
    assert platform.vector().shape == (len(PARAMETER_NAMES),)
    assert np.all(np.isfinite(platform.vector()))
    assert set(platform.joint_limits_rad) == set(JOINTS)
    assert all(lo < hi for lo, hi in platform.joint_limits_rad.values())
    assert platform.outline_m.ndim == 2 and platform.outline_m.shape[1] == 2
    assert platform.speed_m_s > 0.0
    assert platform.lumped_mass_kg() == pytest.approx(platform.total_mass_kg, abs=1e-3)


def test_every_quantity_has_provenance(platform: Platform) -> None:
    """Every number has a provenance among published/estimated/calibrated and a source."""
    assert set(PROVENANCES) == {"published", "estimated", "calibrated"}
    for name in PARAMETER_NAMES:
        assert name in platform.quantities, name
    expected_extra = {"platform.total_mass_kg", "platform.track_width_m", "body.outline_m", "approach.speed_m_s",
                      "approach.wheels_rolling", "margins.stability_m", "margins.collision_m",
                      *(f"joint_limits.{j}_deg" for j in JOINTS)}
    assert expected_extra <= set(platform.quantities)
    for name, quantity in platform.quantities.items():
        assert quantity.provenance in PROVENANCES, name
        assert isinstance(quantity.source, str) and quantity.source.strip(), name


def test_parameters_match_quantities(platform: Platform) -> None:
    """Model parameters are the values of their quantities."""
    for name in PARAMETER_NAMES:
        assert platform.parameters[name] == platform.quantities[name].value


def test_toml_round_trip(platform: Platform) -> None:
    """Writing the description and reading it back gives the same platform."""
    again = parse_platform(to_toml(platform))
    assert np.allclose(again.vector(), platform.vector(), rtol=1e-9, atol=0.0)
    assert {k: q.provenance for k, q in again.quantities.items()} == {k: q.provenance for k, q in platform.quantities.items()}


def test_replace_changes_copy_only(platform: Platform) -> None:
    """replace() returns a validated copy with parameter and quantity updated."""
    name = "rear.upper.length_m"
    new_length = 0.9 * platform.parameters[name]
    copy = platform.replace(**{name: new_length, "rear.upper.com_m": 0.5 * new_length})
    assert copy.parameters[name] == new_length
    assert copy.quantities[name].value == new_length
    assert copy.quantities[name].provenance == platform.quantities[name].provenance
    assert platform.parameters[name] != new_length
    assert copy.replace(speed_m_s=2.0).quantities["approach.speed_m_s"].value == 2.0


def test_replace_mass_with_total(platform: Platform) -> None:
    """Changing a part mass validates only together with the total mass."""
    name = "body.mass_kg"
    extra = 0.5
    with pytest.raises(PlatformError, match="add up to"):
        platform.replace(**{name: platform.parameters[name] + extra})
    copy = platform.replace(**{name: platform.parameters[name] + extra, "total_mass_kg": platform.total_mass_kg + extra})
    assert copy.lumped_mass_kg() == pytest.approx(copy.total_mass_kg)


def _reversed_limits(platform: Platform) -> dict[str, tuple[float, float]]:
    limits = dict(platform.joint_limits_rad)
    lo, hi = limits["RE"]
    limits["RE"] = (hi, lo)
    return limits


#: (changes as a function of the platform, substring of the message).
BAD_REPLACEMENTS: list[tuple[str, Any, str]] = [
    ("zero mass", lambda p: {"rear.wheel.mass_kg": 0.0}, "must be positive"),
    ("negative inertia", lambda p: {"front.lower.inertia_kg_m2": -1e-4}, "must be positive"),
    ("zero length", lambda p: {"front.upper.length_m": 0.0}, "must be positive"),
    ("negative radius", lambda p: {"rear.wheel.radius_m": -0.04}, "must be positive"),
    ("com past link end", lambda p: {"rear.lower.com_m": 2.0 * p.parameters["rear.lower.length_m"]}, "on the link"),
    ("negative com", lambda p: {"front.lower.com_m": -0.01}, "on the link"),
    ("shoulders swapped", lambda p: {"body.rear_shoulder_x_m": 0.5}, "must be behind"),
    ("nan parameter", lambda p: {"body.com_x_m": math.nan}, "finite"),
    ("inf parameter", lambda p: {"body.com_z_m": math.inf}, "finite"),
    ("non-number", lambda p: {"body.com_x_m": "forward"}, "must be a number"),
    ("unknown name", lambda p: {"body.colour": 1.0}, "neither a model parameter"),
    ("total mass off", lambda p: {"total_mass_kg": p.total_mass_kg + 1.0}, "add up to"),
    ("negative speed", lambda p: {"speed_m_s": -1.0}, "speed_m_s"),
    ("zero speed", lambda p: {"speed_m_s": 0.0}, "speed_m_s"),
    ("negative margin", lambda p: {"collision_margin_m": -0.01}, "collision_margin_m"),
    ("zero track", lambda p: {"track_width_m": 0.0}, "track_width_m"),
    ("reversed limits", lambda p: {"joint_limits_rad": _reversed_limits(p)}, "joint limits of RE"),
    ("bad outline", lambda p: {"outline_m": np.zeros((3, 3))}, "outline_m"),
    ("rolling not bool", lambda p: {"wheels_rolling": "yes"}, "wheels_rolling"),
]


@pytest.mark.parametrize(("changes", "message"), [c[1:] for c in BAD_REPLACEMENTS], ids=[c[0] for c in BAD_REPLACEMENTS])
def test_replace_validates(platform: Platform, changes: Any, message: str) -> None:
    """An invalid replacement raises PlatformError (an AdmissibleError) naming the field."""
    with pytest.raises(PlatformError, match=message) as info:
        platform.replace(**changes(platform))
    assert isinstance(info.value, AdmissibleError)
    assert "\n" not in str(info.value)


def test_load_missing_file(tmp_path: Any) -> None:
    """A missing file is a PlatformError naming the path."""
    with pytest.raises(PlatformError, match="cannot be read"):
        load_platform(tmp_path / "missing.toml")


def test_an_outline_that_passed_is_not_checked_again_and_a_bad_one_always_is(platform: Platform) -> None:
    """check_outline keeps the outlines that passed (each sized copy of a sweep checks the
    same body): a kept one returns without its geometry being computed again, a crossing
    outline is refused every time (with its subject), also after a good one was kept."""
    from admissible_energy.dynamics import plausibility

    good = np.array(platform.outline_m, dtype=float)
    plausibility.check_outline("outline", good)
    assert (good.shape, good.tobytes()) in plausibility._SIMPLE_OUTLINES
    platform.replace(**{"rear.upper.length_m": platform.parameters["rear.upper.length_m"] * 1.1})
    bow_tie = np.array([[-0.19, -0.05], [0.19, 0.05], [0.19, -0.05], [-0.19, 0.05]])
    for subject in ("first", "second"):
        with pytest.raises(PlatformError, match=f"{subject} has edges 0 and 2 crossing"):
            plausibility.check_outline(subject, bow_tie, PlatformError)
    assert (bow_tie.shape, bow_tie.tobytes()) not in plausibility._SIMPLE_OUTLINES
    with pytest.raises(PlatformError, match="crossing"):
        platform.replace(outline_m=bow_tie)
