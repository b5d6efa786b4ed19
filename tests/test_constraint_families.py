"""The registry of constraint families: every constraint of a model in exactly one family,
and the margins the NLPs and the verification read there."""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.constraints.families import FAMILIES, family_of, margins
from admissible_energy.dynamics.platform import load_platform
from admissible_energy.optim.feasibility import reference_constraints
from admissible_energy.optim.solve import nlp_parameters
from admissible_energy.optim.nlp import nlp_parameter_layout


def test_every_planar_constraint_is_in_exactly_one_family():
    platform = load_platform()
    names = reference_constraints(platform, np.radians([45, 45, -45, -45]), math.radians(25))
    for name in names:
        assert sum(f.holds(name) for f in FAMILIES) == 1, name
    assert family_of("stability_slope_front").margin == "stability_margin_m"
    assert family_of("clear_ground_corner_0").margin == "collision_margin_m"
    assert family_of("RE_upper").unit == "rad"


def test_a_sign_condition_is_no_feasibility_constraint():
    with pytest.raises(KeyError, match="lcp_impulse_front_ground"):
        family_of("lcp_impulse_front_ground")


def test_the_planar_nlp_reads_its_margins_from_the_registry():
    platform = load_platform()
    kept = margins(platform)
    assert set(kept) == {"stability", "terrain clearance"}  # a platform keeps no self-collision margin
    P = nlp_parameters(platform, math.radians(25), 1.0, 1.0)
    layout = nlp_parameter_layout(len(platform.outline_m))
    assert P[layout["stability_m"]][0] == kept["stability"] == platform.stability_margin_m
    assert P[layout["collision_m"]][0] == kept["terrain clearance"] == platform.collision_margin_m


def test_every_3d_constraint_is_in_exactly_one_family_and_keeps_the_cards_margin():
    """The thesis card in 3-D: each constraint of the verification in one family; moving the
    card's stability margin moves every stability constraint by exactly that much."""
    import dataclasses

    from admissible_energy.dynamics.robot.card import load_card
    from admissible_energy.dynamics.robot.indicators3d import evaluate3d
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim.feasibility import reference_constraints3d
    from admissible_energy.optim.robot_geometry import geometry

    card = load_card()
    ind = evaluate3d(card, Terrain(math.radians(25)), {j: math.radians(v) for j, v in
                                                        zip(card.given, [45, 45, -45, -45] * 2)})
    values = reference_constraints3d(card, geometry(card), ind)
    for name in values:
        assert sum(f.holds(name) for f in FAMILIES) == 1, name
    assert set(margins(card)) == {"stability", "terrain clearance", "self collision"}
    wider = dataclasses.replace(card, stability_margin_m=card.stability_margin_m + 0.01)
    moved = reference_constraints3d(wider, geometry(card), ind)
    for name, value in values.items():
        shift = 0.01 if family_of(name).name == "stability" else 0.0
        assert moved[name] == pytest.approx(value - shift, abs=1e-12), name
