"""The default search of ``optimise``: the screening grid's best points, polished.

- Cross-method: at several slopes, for both objectives, the grid search reaches the
  multistart's optimum (8 deterministic starts and the 4 best grid points) and no point of
  a 9^4 grid that meets the constraints beats it.
- Explicit starts and ``n_starts`` still run the multistart, not the search.
- The sizing choice: one polish misses the optimum on problems where the default (two
  polishes, stopping once two agree) finds it, and the search stops early where two agree.
- The vectorised choice of distinct grid points is the greedy rule it replaces.
- Each polish is handed its own point's sign conditions (the screen's row, the sign
  Function's values there).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.dynamics.platform import JOINTS, Platform
from admissible_energy.optim import screening
from admissible_energy.optim.search import DEFAULT_SEARCH, POLISHES, SearchSettings
from admissible_energy.optim.solve import nlp_parameters, optimise

TOLERANCE_J = 1e-6
CROSS_ANGLES_DEG = (15.0, 40.0, 65.0)


@pytest.mark.parametrize("objective", ["max", "min"])
@pytest.mark.parametrize("angle_deg", CROSS_ANGLES_DEG)
def test_the_search_reaches_the_multistart_optimum(platform: Platform, objective: str, angle_deg: float) -> None:
    theta = math.radians(angle_deg)
    searched = optimise(platform, objective, theta)
    multistart = optimise(platform, objective, theta, n_starts=8)
    assert searched.searched and not multistart.searched
    sense = 1.0 if objective == "max" else -1.0
    assert sense * (searched.value_J - multistart.value_J) >= -TOLERANCE_J
    assert 1 <= searched.starts <= POLISHES
    # The dense grid's best feasible point (the screening's own model and constraints) is no better.
    q = screening.grid(platform, 9)
    P = nlp_parameters(platform, theta, platform.speed_m_s, sense)
    values, g, _, _ = screening.screen_function(len(platform.outline_m), len(q), "Ta", platform.convention)(q.T, P)
    values = np.ravel(values)
    feasible = np.all(np.reshape(g, (-1, len(q)), order="F") >= 0.0, axis=0) & np.isfinite(values)
    assert feasible.any()
    assert sense * searched.value_J >= np.max(sense * values[feasible]) - TOLERANCE_J


def test_explicit_starts_and_a_number_of_starts_run_the_multistart(platform: Platform) -> None:
    theta = math.radians(35.0)
    start = np.radians([45.0, 45.0, -45.0, -45.0])
    given = optimise(platform, "max", theta, starts=start[None, :])
    assert not given.searched and given.starts == 1
    counted = optimise(platform, "max", theta, n_starts=3)
    assert not counted.searched and counted.starts == 3 + screening.SCREENED_STARTS
    unscreened = optimise(platform, "max", theta, screen=False)
    assert not unscreened.searched and unscreened.starts == 8


def test_one_polish_is_not_enough_where_the_default_is(platform: Platform) -> None:
    """Max T_a at 40 deg: the grid's best point lies in the basin of a local maximum
    (0.0012 J lower); the second-best point's polish finds the global one."""
    theta = math.radians(40.0)
    default = optimise(platform, "max", theta)
    one = optimise(platform, "max", theta, search=SearchSettings(polishes=1, agreeing=2))
    assert default.searched and default.starts >= 2
    # One polish is verified, so no multistart fallback runs: a worse local optimum.
    assert one.searched and one.starts == 1
    assert default.value_J - one.value_J > 1e-4


def test_the_search_stops_once_two_polishes_agree(platform: Platform) -> None:
    theta = math.radians(15.0)
    early = optimise(platform, "min", theta)
    full = optimise(platform, "min", theta, search=SearchSettings(polishes=POLISHES, agreeing=POLISHES + 1))
    assert early.starts == DEFAULT_SEARCH.agreeing < full.starts == POLISHES
    assert early.value_J == pytest.approx(full.value_J, abs=TOLERANCE_J)


@pytest.mark.parametrize("sense", [1.0, -1.0])
def test_each_polish_starts_from_its_own_points_sign_conditions(platform: Platform, monkeypatch, sense: float) -> None:
    """The search hands each polished point the screen's sign row of that point: the sign
    Function's values there, so the active set started from is the one it would choose."""
    from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS
    from admissible_energy.optim import search
    from admissible_energy.optim.nlp import sign_function
    from admissible_energy.optim.polish import consistent_sets

    P = nlp_parameters(platform, math.radians(35.0), platform.speed_m_s, sense)
    started: list[tuple[np.ndarray, np.ndarray]] = []

    def recorded(nlps, x0, P, bounds, index, reasons, solvers, signs, seen, reserve, newton, start_signs):
        started.append((x0, start_signs))
        return []  # nothing converges: every polish runs

    monkeypatch.setattr(search, "solve_from", recorded)
    signs = sign_function(len(platform.outline_m), False, platform.convention)
    nlps = dict.fromkeys(ACTIVE_SETS)
    polished = search.grid_search(platform, nlps, P, sense, "Ta", None, ("sqpmethod",), signs, [], False,
                                  SearchSettings(polishes=3))[1]
    assert polished == len(started) == 3
    for x0, start_signs in started:
        np.testing.assert_allclose(start_signs, signs(x0, P)[0], rtol=0, atol=1e-12)
        assert consistent_sets(nlps, x0, P, signs, start_signs) == consistent_sets(nlps, x0, P, signs)
    assert len({tuple(np.round(s, 9)) for _, s in started}) == 3, "each point its own row"


@pytest.mark.parametrize("angle_deg", [10.0, 45.0, 70.0])
def test_distinct_points_are_those_of_the_greedy_rule(platform: Platform, angle_deg: float) -> None:
    """Best first, each more than one grid step from every point taken before."""
    for per_axis, sense in ((5, 1.0), (9, -1.0)):
        P = nlp_parameters(platform, math.radians(angle_deg), platform.speed_m_s, sense)
        got = screening.screened_starts(platform, P, sense, count=6, per_axis=per_axis)
        q = screening.grid(platform, per_axis)
        values, g, _, _ = screening.screen_function(len(platform.outline_m), len(q), "Ta", platform.convention)(q.T, P)
        values = np.ravel(values)
        feasible = np.all(np.reshape(g, (-1, len(q)), order="F") >= 0.0, axis=0) & np.isfinite(values)
        step = np.array([(hi - lo) / (per_axis - 1) for lo, hi in (platform.joint_limits_rad[j] for j in JOINTS)])
        chosen: list[np.ndarray] = []
        for i in np.argsort(-sense * np.where(feasible, values, np.nan)):
            if feasible[i] and all(np.max(np.abs(q[i] - c) / step) > 1.0 + 1e-9 for c in chosen):
                chosen.append(q[i])
            if len(chosen) == 6:
                break
        if len(chosen) < 6:
            continue  # the finer grid takes over there; compared at per_axis 9
        assert np.array_equal(got, np.array(chosen))


@pytest.mark.parametrize("field, value", [("per_axis", 1), ("polishes", 0), ("agreeing", 1.5), ("per_axis", True)])
def test_a_bad_search_size_is_named(field: str, value: object) -> None:
    from admissible_energy.dynamics.errors import InputError

    with pytest.raises(InputError, match=f"search {field} is"):
        SearchSettings(**{field: value})


def test_a_search_that_is_not_settings_is_named(platform: Platform) -> None:
    from admissible_energy.dynamics.errors import InputError

    with pytest.raises(InputError, match="search is dict"):
        optimise(platform, "max", math.radians(30.0), search={"per_axis": 5})
