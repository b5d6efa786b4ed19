"""The robustness table of the driven conclusions judges each variant with the baseline's thresholds."""

from __future__ import annotations

import pandas as pd

from admissible_energy.studies.validation.grid import Variant
from admissible_energy.studies.validation.robustness import CONCLUSIONS, robustness_table, verdicts


def _driven(variant: str, run_offset: float, ranks: bool) -> list[dict]:
    """U_g - W_f_run = -run_offset, rising with T_a when ``ranks``."""
    rows = []
    for angle in (25.0, 30.0):
        for i in range(4):
            ta = 3.0 + 0.1 * i
            rows.append({"part": "drive_sensitivity", "variant": variant, "ok": True, "case": f"c{i}",
                         "angle_deg": angle, "Ta_J": ta, "E_after_J": ta * 1.001, "T_post_locked_J": ta * 0.98,
                         "U_g_J": 30.0 - i, "W_f_J": 30.0 - i - ta + 0.5,
                         "W_f_run_J": 30.0 - i + run_offset + (-0.1 * i if ranks else 0.1 * i)})
    return rows


def _ability(variant: str, steepest: dict[str, float]) -> list[dict]:
    rows = []
    for case, top in steepest.items():
        for angle in (35.0, 38.0, 41.0, 44.0):
            rows.append({"part": "ability_sensitivity", "variant": variant, "ok": True, "case": case,
                         "angle_deg": angle, "outcome": "top" if angle <= top else "slipped back",
                         "Ta_J": {"thesis_max": 4.0, "thesis_default": 3.6, "thesis_min": 3.3}[case], "U_g_J": 1.0})
    return rows


def test_verdicts_follow_the_numbers() -> None:
    driven = pd.DataFrame(_driven("baseline", 2.0, ranks=True))
    found = verdicts(driven, pd.DataFrame(_ability("baseline", {"thesis_max": 38.0, "thesis_default": 38.0,
                                                                  "thesis_min": 38.0})), 0.8)
    assert set(found) == set(CONCLUSIONS)
    assert found["free_spins"][0] is True  # +0.1 % against T_a, +2 % against T_post
    assert found["balance"][0] is True  # U_g - W_f = T_a - 0.5
    assert found["run_negative"][0] is True  # U_g - W_f_run from -2.0 to -1.7 J
    assert found["ranks_run"][0] is True and found["not_u_g"][0] is True  # U_g falls as T_a rises
    falling = verdicts(pd.DataFrame(_driven("baseline", 2.0, ranks=False)), pd.DataFrame(), 0.8)
    assert falling["ranks_run"][0] is False and falling["friction_limit"][0] is None
    assert found["friction_limit"][0] is True and found["max_ta_steepest"][0] is True


def test_a_variant_that_flips_a_verdict_is_named() -> None:
    rows = (_driven("baseline", 2.0, ranks=True) + _driven("worse", -5.0, ranks=True)
            + _ability("baseline", {"thesis_max": 38.0, "thesis_default": 38.0, "thesis_min": 38.0})
            + _ability("worse", {"thesis_max": 35.0, "thesis_default": 41.0, "thesis_min": 38.0}))
    table = robustness_table(pd.DataFrame(rows), (Variant("baseline", "b"), Variant("worse", "w")), 0.8)
    worse = table.set_index("name").loc["worse"]
    assert "run_negative" in worse["overturned"] and "max_ta_steepest" in worse["overturned"]
    assert "balance" not in worse["overturned"]
    assert table.set_index("name").loc["baseline", "overturned"] == ""
