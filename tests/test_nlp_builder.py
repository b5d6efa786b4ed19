"""The one model interface (:mod:`dynamics.contact_model`) and the one NLP builder
(:mod:`optim.nlp_builder`): the planar and the 3-D model give the same kinds of
expressions, the 3-D model is built once from its card, and a constraint family with a
margin of its own gets an entry of both NLPs' parameter vectors, filled from the platform
or the card and read by its definition (symbolic in the NLP, numeric in the verification).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Mapping

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from admissible_energy.constraints import families
from admissible_energy.constraints.families import ConstraintFamily, defined_constraints
from admissible_energy.dynamics.contact_model import ContactModel, ContactSets, PlanarModel, robot_model
from admissible_energy.dynamics.jit import clear_caches
from admissible_energy.dynamics.model import model_functions
from admissible_energy.dynamics.platform import ImpactConvention, Platform, load_platform
from admissible_energy.dynamics.reference import reference_for
from admissible_energy.dynamics.robot.card import RobotCard, load_card
from admissible_energy.optim import nlp_builder
from admissible_energy.optim.feasibility import reference_constraints
from admissible_energy.optim.robot_geometry import geometry
from admissible_energy.optim.nlp import build_nlp, nlp_parameter_layout
from admissible_energy.optim.nlp_definitions import problem_definition
from admissible_energy.optim.robot_nlp import build_nlp3d, parameter_layout, problem_definition as definition3d
from admissible_energy.optim.robot_nlp import variables
from admissible_energy.optim.solve import nlp_parameters

Q_RAD = np.radians([45.0, 45.0, -45.0, -45.0])
ANGLE_RAD = math.radians(30.0)
#: The new family's margin, m, and the attribute holding it.
MARGIN_M, ATTRIBUTE = 0.05, "floor_margin_m"


def _floor(points: Mapping[str, Any], angle: Any, margin: Any) -> dict[str, Any]:
    """``com_floor = z_COM - margin`` (m): the COM at least the margin above the ground."""
    return {"com_floor": points["vehicle_com"][-1] - margin}


@pytest.fixture
def floor_family(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    """A family keeping its own margin (``floor_margin_m``, on platforms and cards alike),
    its NLPs in a disk cache of this test's own."""
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(Platform, ATTRIBUTE, MARGIN_M, raising=False)
    monkeypatch.setattr(RobotCard, ATTRIBUTE, MARGIN_M, raising=False)
    family = ConstraintFamily("com floor", ("com_floor",), (), ATTRIBUTE, "m", "the COM above a floor",
                              symbolic=_floor, numeric=_floor)
    monkeypatch.setattr(families, "FAMILIES", (*families.FAMILIES, family))
    clear_caches()
    yield family
    monkeypatch.undo()
    clear_caches()


def test_both_models_implement_the_interface() -> None:
    card = load_card("rocker_bogie")
    for model in (PlanarModel(4), robot_model(card, geometry(card).points)):
        assert isinstance(model, ContactModel), type(model).__name__
    assert not isinstance(object(), ContactModel)


def test_planar_expressions_are_the_models_impact_data() -> None:
    """M, the contact rows, v1 and the COM of the interface equal the numeric model's."""
    platform = load_platform()
    model = PlanarModel(len(platform.outline_m))
    contacts = ContactSets(("front",), (True, True))
    layout = nlp_builder.parameter_layout(model, contacts)
    P = ca.SX.sym("P", layout["outline"].stop)
    q = ca.SX.sym("q", 4)
    e = model.expressions(q, P[layout["p"]], P, layout, contacts)
    f = ca.Function("e", [q, P], [e.M, e.A, e.v1, e.com, e.mass])
    numeric = nlp_parameters(platform, ANGLE_RAD, platform.speed_m_s, 1.0)
    M, A, v1, com, mass = (np.array(v) for v in f(Q_RAD, numeric))
    M_ref, A_ref, v1_ref, _, com_ref, _ = (np.array(v) for v in model_functions().impact_data(
        Q_RAD, platform.vector(), ANGLE_RAD, platform.speed_m_s))
    assert np.allclose(M, M_ref, atol=1e-12) and np.allclose(A, A_ref, atol=1e-12)
    assert np.allclose(v1, v1_ref, atol=1e-12) and np.allclose(com.ravel(), com_ref.ravel(), atol=1e-12)
    assert mass.item() == pytest.approx(pin.computeTotalMass(reference_for(platform).model), abs=1e-9)
    assert e.rows == ("front_slope", "front_ground", "rear_ground") and not e.equalities


def test_the_3d_model_is_built_once_from_the_card() -> None:
    from admissible_energy.dynamics.robot.functions3d import robot_functions
    from admissible_energy.dynamics.robot.tree import layout

    card = load_card("rocker_bogie")
    points = geometry(card).points
    model = robot_model(card, points)
    assert robot_model(card, points) is model
    assert model.layout == layout(card) and model.functions is robot_functions(card)
    assert model.reference is model.reference  # the Pinocchio reference, loaded once
    assert build_nlp3d(card).model is model  # passed down with the NLP built on it


def test_each_model_takes_its_kind_of_contact_sets() -> None:
    planar = PlanarModel(4)
    with pytest.raises(ValueError, match="one fixed active set"):
        planar.indicator(None, "Ta", None, {}, ContactSets(("front",)))  # type: ignore[arg-type]
    card = load_card("rocker_bogie")
    with pytest.raises(ValueError, match="masks"):
        model = robot_model(card, geometry(card).points)
        model.indicator(None, "Ta", None, {}, ContactSets(("x",), (True,)))  # type: ignore[arg-type]


def _constraint(definition: ca.Function, x: np.ndarray, P: np.ndarray, name: str) -> float:
    out = definition(x, P)
    return float(out[definition.name_out().index(name)])


def test_a_new_familys_margin_reaches_the_planar_nlp(floor_family) -> None:
    platform = load_platform()
    n = len(platform.outline_m)
    layout = nlp_parameter_layout(n)
    assert "floor_m" in layout and "stability_m" in layout and "collision_m" in layout
    P = nlp_parameters(platform, ANGLE_RAD, platform.speed_m_s, 1.0)
    assert P[layout["floor_m"]][0] == MARGIN_M
    definition = problem_definition("Ta", (True, True), n, False, ImpactConvention())
    value = _constraint(definition, Q_RAD, P, "com_floor")
    z_com = reference_for(platform).world_points(Q_RAD)["vehicle_com"][1]
    assert value == pytest.approx(z_com - MARGIN_M, abs=1e-9)
    P[layout["floor_m"]] = 0.08  # the NLP reads the margin from P, nowhere else
    assert _constraint(definition, Q_RAD, P, "com_floor") == pytest.approx(value - 0.03, abs=1e-12)
    # The verification reads the same margin, from the platform.
    assert reference_constraints(platform, Q_RAD, ANGLE_RAD)["com_floor"] == pytest.approx(z_com - MARGIN_M,
                                                                                          abs=1e-9)


def test_a_new_familys_margin_reaches_the_3d_nlp(floor_family) -> None:
    card = load_card("rocker_bogie")
    geo = geometry(card)
    layout = parameter_layout(card, geo, len(geo.front))
    assert list(layout)[4:8] == ["stability_m", "collision_m", "self_collision_m", "floor_m"]
    P = np.zeros(layout["pieces"].stop)
    nlp_builder.fill_margins(P, layout, card)
    assert P[layout["floor_m"]][0] == MARGIN_M and P[layout["stability_m"]][0] == card.stability_margin_m
    P[layout["p"]] = card.parameter_vector()
    for mask in ("first", "ground", "covered", "support", "points", "pieces"):
        P[layout[mask]] = 1.0
    definition = definition3d(card, "Ta", variables(card, False), geo.front)
    x = np.zeros(definition.size1_in(0))
    value = _constraint(definition, x, P, "com_floor")
    P[layout["floor_m"]] = 0.08
    assert _constraint(definition, x, P, "com_floor") == pytest.approx(value - 0.03, abs=1e-12)


def test_the_cached_nlps_key_changes_with_the_margins(monkeypatch: pytest.MonkeyPatch, floor_family) -> None:
    """A margin's entry changes the parameter vector: the built NLPs' keys say so."""
    with_floor = (build_nlp("Ta", (True, True), 4).key, build_nlp3d(load_card("rocker_bogie")).key)
    monkeypatch.setattr(families, "FAMILIES", families.FAMILIES[:-1])
    clear_caches()
    without = (build_nlp("Ta", (True, True), 4).key, build_nlp3d(load_card("rocker_bogie")).key)
    assert with_floor[0] != without[0] and with_floor[1] != without[1]


def test_a_family_whose_margin_the_model_lacks_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    family = ConstraintFamily("com floor", ("com_floor",), (), "absent_margin_m", "m", "the COM above a floor",
                              symbolic=_floor, numeric=_floor)
    monkeypatch.setattr(families, "FAMILIES", (*families.FAMILIES, family))
    assert "com floor" not in nlp_builder.margin_slots(Platform)
    with pytest.raises(KeyError, match="absent_margin_m"):
        defined_constraints({"vehicle_com": (0.0, 0.2)}, 0.0, True, {})


def _screened_floor(platform: Platform) -> float:
    """The last terrain row of the screening grid's Function (the family's, defined last) at
    :data:`Q_RAD`, m."""
    from admissible_energy.optim import screening

    P = nlp_parameters(platform, ANGLE_RAD, platform.speed_m_s, 1.0)
    _, g, _, _ = screening.screen_function(len(platform.outline_m), 1, "Ta", platform.convention)(Q_RAD[:, None], P)
    return float(np.ravel(g)[-1])


def test_the_screening_grid_follows_a_familys_margin(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """A family moved from the collision margin's entry of P to the stability margin's: the
    layout of P stays the same, but the screening grid (cached on disk) must read the new one."""
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path / "cache"))
    platform = load_platform()
    assert platform.stability_margin_m != platform.collision_margin_m
    z_com = reference_for(platform).world_points(Q_RAD)["vehicle_com"][1]
    base = families.FAMILIES
    for attribute in ("collision_margin_m", "stability_margin_m"):
        family = ConstraintFamily("com floor", ("com_floor",), (), attribute, "m", "the COM above a floor",
                                  symbolic=_floor, numeric=_floor)
        monkeypatch.setattr(families, "FAMILIES", (*base, family))
        clear_caches()  # as a new process: the disk cache alone
        assert _screened_floor(platform) == pytest.approx(z_com - getattr(platform, attribute), abs=1e-9)
    # Within one process too, the registry changed without clearing the caches.
    monkeypatch.setattr(families, "FAMILIES", (*base, dataclasses.replace(family, margin="collision_margin_m")))
    assert _screened_floor(platform) == pytest.approx(z_com - platform.collision_margin_m, abs=1e-9)
    monkeypatch.undo()
    clear_caches()


def _shifts(definition: ca.Function, x: np.ndarray, P: np.ndarray, entry: slice, d: float) -> dict[str, float]:
    """How much each named constraint of ``definition`` drops when ``P[entry]`` rises by ``d``."""
    names = definition.name_out()
    before = [np.ravel(np.array(v)) for v in definition(x, P)]
    raised = P.copy()
    raised[entry] += d
    after = [np.ravel(np.array(v)) for v in definition(x, raised)]
    return {n: float(b[0] - a[0]) for n, b, a in zip(names, before, after) if len(b) == 1 and n not in ("f", "value")}


def _card_case(name: str) -> tuple:
    """A card's 3-D NLP definition, a point, P with every mask on, its layout and margin slots."""
    card = load_card(name)
    geo = geometry(card)
    layout = parameter_layout(card, geo, len(geo.front))
    P = np.zeros(layout["pieces"].stop)
    P[0:3] = [ANGLE_RAD, 0.0, card.speed_m_s]
    nlp_builder.fill_margins(P, layout, card)
    P[layout["p"]] = card.parameter_vector()
    for mask in ("first", "ground", "covered", "support", "points", "pieces"):
        P[layout[mask]] = 1.0
    definition = definition3d(card, "Ta", variables(card, False), geo.front)
    return definition, np.zeros(definition.size1_in(0)), P, layout, nlp_builder.margin_slots(RobotCard), True


def test_each_margins_entry_of_p_lowers_exactly_its_familys_constraints() -> None:
    """Raising one margin's entry of P by d lowers constraints of the family keeping it by d
    and moves no other (planar NLP, the rover's and Upkie's 3-D NLPs): the margins sit in
    their families' slots, with the sign of a margin kept (constraint = distance - margin)."""
    d = 0.0071
    platform = load_platform()
    n = len(platform.outline_m)
    planar = (problem_definition("Ta", (True, True), n, False, ImpactConvention()), Q_RAD,
              nlp_parameters(platform, ANGLE_RAD, platform.speed_m_s, 1.0), nlp_parameter_layout(n),
              nlp_builder.margin_slots(Platform), False)
    moved_families = set()
    # The 3-D support polygon's edges between wheels not adjacent on the hull are switched
    # off where every wheel rests (a constant slack): those of the family may not move.
    for f, x, p, lay, slots, switched in (planar, _card_case("rocker_bogie"), _card_case("upkie")):
        assert {"stability", "terrain clearance"} <= set(slots)
        for family, slot in slots.items():
            shifts = _shifts(f, x, p, lay[slot], d)
            moved = [name for name, shift in shifts.items() if shift == pytest.approx(d, abs=1e-9)]
            assert all(_family(name) == family for name in moved), (slot, moved)
            assert moved or not any(_family(name) == family for name in shifts), (slot, f.name())
            moved_families.update(_family(name) for name in moved)
            for name, shift in shifts.items():
                if name not in moved:
                    assert shift == pytest.approx(0.0, abs=1e-9), (slot, name)
                    assert switched or _family(name) != family, (slot, name)
    assert moved_families == {"stability", "terrain clearance", "self collision"}


def _family(constraint: str) -> str | None:
    try:
        return families.family_of(constraint).name
    except KeyError:
        return None  # an equality or an LCP sign condition: no margin


def test_a_family_registered_after_a_build_reaches_the_next_build(monkeypatch: pytest.MonkeyPatch,
                                                                  tmp_path: Path) -> None:
    """No cache of the process hands back an NLP built before the registry changed (planar
    NLPs, their sign conditions, the planar problem's set of NLPs, the 3-D NLP), without
    :func:`dynamics.jit.clear_caches`."""
    from admissible_energy.optim import solve
    from admissible_energy.optim.nlp import sign_function

    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path / "cache"))
    clear_caches()
    card = load_card("rocker_bogie")
    convention = ImpactConvention()
    before = (build_nlp("Ta", (True, True), 4), sign_function(4), solve._nlps("Ta", 4, convention, False),
              build_nlp3d(card))
    assert "com_floor" not in before[0].constraint_names  # its definition made now, before the change
    family = ConstraintFamily("com floor", ("com_floor",), (), "collision_margin_m", "m", "the COM above a floor",
                              symbolic=_floor, numeric=_floor)
    monkeypatch.setattr(families, "FAMILIES", (*families.FAMILIES, family))
    after = (build_nlp("Ta", (True, True), 4), sign_function(4), solve._nlps("Ta", 4, convention, False),
             build_nlp3d(card))
    assert all(a is not b for a, b in zip(before, after))
    assert "com_floor" in after[0].constraint_names
    # The family moved to another margin (the same names, the same layout of P): built again.
    moved_family = dataclasses.replace(family, margin="stability_margin_m")
    monkeypatch.setattr(families, "FAMILIES", (*families.FAMILIES[:-1], moved_family))
    moved = (build_nlp("Ta", (True, True), 4), build_nlp3d(card))
    assert moved[0] is not after[0] and moved[1] is not after[3]
    monkeypatch.undo()
    clear_caches()


def _floor_twice(points: Mapping[str, Any], angle: Any, margin: Any) -> dict[str, Any]:
    """Another definition under the same family name: ``2 z_COM - margin`` (m)."""
    return {"com_floor": 2.0 * points["vehicle_com"][-1] - margin}


def test_a_family_redefined_under_its_name_is_built_again(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """The same family name with another definition (a new process, the same disk cache):
    the NLP and the screening grid are built from the new definition, not loaded stale."""
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path / "cache"))
    platform = load_platform()
    z_com = reference_for(platform).world_points(Q_RAD)["vehicle_com"][1]
    base = families.FAMILIES
    P = nlp_parameters(platform, ANGLE_RAD, platform.speed_m_s, 1.0)
    for definition, scale in ((_floor, 1.0), (_floor_twice, 2.0)):
        family = ConstraintFamily("com floor", ("com_floor",), (), "collision_margin_m", "m", "the COM above a floor",
                                  symbolic=definition, numeric=definition)
        monkeypatch.setattr(families, "FAMILIES", (*base, family))
        clear_caches()  # as a new process: the disk cache alone
        expected = scale * z_com - platform.collision_margin_m
        nlp = build_nlp("Ta", (True, True), len(platform.outline_m))
        assert _constraint(nlp.definition, Q_RAD, P, "com_floor") == pytest.approx(expected, abs=1e-9)
        assert _screened_floor(platform) == pytest.approx(expected, abs=1e-9)
    assert families.definitions_key()[0][0] == "com floor"
    monkeypatch.undo()
    clear_caches()


def test_an_nlp_made_before_the_registry_changed_is_not_built_under_its_old_key(monkeypatch: pytest.MonkeyPatch,
                                                                                 tmp_path: Path) -> None:
    """A planar NLP's definition is made on first use: after a family is added it is refused,
    and nothing enters the disk cache under the old key (a later process would load it)."""
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path / "cache"))
    clear_caches()
    old, base = build_nlp("Ta", (False, True), 4), families.FAMILIES
    family = ConstraintFamily("com floor", ("com_floor",), (), "collision_margin_m", "m", "the COM above a floor",
                              symbolic=_floor, numeric=_floor)
    monkeypatch.setattr(families, "FAMILIES", (*base, family))
    with pytest.raises(RuntimeError, match="constraint families changed"):
        old.definition  # noqa: B018
    monkeypatch.setattr(families, "FAMILIES", base)
    clear_caches()  # as a new process on the same disk cache
    assert "com_floor" not in build_nlp("Ta", (False, True), 4).constraint_names
    monkeypatch.undo()
    clear_caches()
