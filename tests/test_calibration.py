"""Calibration: reproducible, within its bounds, and fitting Table 5.1."""

from __future__ import annotations

import pytest

from dynamics.platform import load_platform
from optim.calibration import PARAMETERS, calibrate
from studies.calibration_study import ESTIMATED_PLATFORM, RUN_LABEL


@pytest.fixture(scope="module")
def result():
    return calibrate(load_platform(ESTIMATED_PLATFORM), run=RUN_LABEL)


def test_builtin_platform_is_the_calibration_output(result) -> None:
    builtin = load_platform()
    for name, qty in result.platform.quantities.items():
        assert builtin.quantities[name].provenance == qty.provenance, name
        if isinstance(qty.value, float):
            assert builtin.quantities[name].value == pytest.approx(qty.value, rel=1e-6, abs=1e-9), name
        else:
            assert builtin.quantities[name].value == qty.value, name


def test_fits_table_within_one_percent(result) -> None:
    assert max(abs(e) for e in result.residuals_pct) < 1.0


def test_values_within_bounds_and_marked(result) -> None:
    quantities = result.platform.quantities
    for prm in PARAMETERS:
        assert prm.lower - 1e-9 <= result.values[prm.name] <= prm.upper + 1e-9
        for field in prm.fields:
            assert quantities[field].provenance == "calibrated"
            assert RUN_LABEL in quantities[field].source
    assert result.platform.lumped_mass_kg() == pytest.approx(6.797, abs=1e-9)


def test_six_values_determine_at_most_six_directions(result) -> None:
    values = [d.singular_value for d in result.directions]
    assert len(values) == len(PARAMETERS)
    assert sum(v > 1e-8 * values[0] for v in values) <= 6


def test_estimates_alone_do_not_fit(result) -> None:
    """The calibration does work: the estimated platform misses the table by more."""
    from optim.calibration import table_targets
    from dynamics.indicators import evaluate

    estimated = load_platform(ESTIMATED_PLATFORM)
    errors = [abs(evaluate(estimated, t.q_rad, t.angle_rad).Ta / t.Ta_J - 1) for t in table_targets()]
    assert max(errors) > 0.02 > max(abs(e) / 100 for e in result.residuals_pct)
