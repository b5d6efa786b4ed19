"""The registry of constraint families: each family once, with its margin and unit.

A feasibility constraint is named ``<family prefix><what>`` (``stability_slope_front_rear``,
``clear_ground_corner_0``, ``RE_lower`` ...) and is ``>= 0`` when met. Its family says which
margin it keeps (the attribute of a planar :class:`dynamics.platform.Platform` or of a
:class:`dynamics.robot.card.RobotCard` holding it, m) and in which unit it is measured.
The NLP parameter vectors (planar and 3-D) take their margins from :func:`margins`, and so
do the numeric re-evaluations that verify an optimum: one reading of each margin for the
symbolic and for the numeric side of each family.

The five families of the toolkit have their expressions in :mod:`constraints` and are
assembled where the models are (:class:`optim.nlp_definitions.PlanarConstraints`,
:class:`optim.robot_constraints.RobotConstraints`, the verification in
:mod:`optim.feasibility`); their margins come from here, each with its entry of the NLP
parameter vectors (:func:`optim.nlp_builder.margin_slots`). A family added to
:data:`FAMILIES` with its own definitions (``symbolic`` and ``numeric``, see
:data:`Definition`) needs nothing else: its constraints enter the planar and the 3-D NLPs
(the symbolic one, on the model's CasADi points) and the verification and ``evaluate``
(the numeric one, on Pinocchio's points), so ``optimise``, ``sweep`` and ``design`` keep
it, and an optimum reports it binding. A symbolic definition the numeric one disagrees
with fails the verification. The caches of built NLPs are keyed on these families' names
and definitions (:func:`definitions_key`: their code, constants and captured values) and
the toolkit's code; a definition reading a module global at call time is keyed on its code
only, so such a global must not change while the disk cache holds an NLP built with it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import types
from typing import Any, Callable, Mapping

#: A family's own definition: ``(points, angle) -> {constraint name: value}``, each value
#: ``>= 0`` when met (m or rad), written with arithmetic that works on CasADi SX and on
#: numbers alike. ``points`` maps names to positions, m, whose last component is the height
#: above the ground: planar ``(x, z)`` in the platform's flat-ground frame (the names of
#: :func:`dynamics.model.world_points`), 3-D ``(x, y, z)`` in the world frame (the card's
#: joint and collision points); both hold ``vehicle_com``, the centre of mass. ``angle`` is
#: the slope's angle, rad. A family with a margin takes it as a third argument, m: read from
#: the NLP parameter vector on the symbolic side (its own entry, :func:`optim.nlp_builder.margin_slots`)
#: and from the platform or card on the numeric side.
Definition = Callable[..., dict[str, Any]]


@dataclasses.dataclass(frozen=True)
class ConstraintFamily:
    """One family of feasibility constraints.

    Attributes
    ----------
    name
        The family's name, e.g. ``"stability"``.
    prefixes, suffixes
        A constraint belongs to the family when its name starts with one of ``prefixes``
        or ends with one of ``suffixes``.
    margin
        The model's attribute holding the distance the family keeps (m), ``None`` for a
        family without a margin (joint limits, camber).
    unit
        Unit of the family's values: ``"m"`` or ``"rad"``.
    meaning
        What the family keeps, one line.
    symbolic, numeric
        The family's own definition (:data:`Definition`), on the NLPs' CasADi points and on
        the verification's Pinocchio points; ``None`` for the toolkit's families, which
        :mod:`constraints` defines.
    """

    name: str
    prefixes: tuple[str, ...]
    suffixes: tuple[str, ...]
    margin: str | None
    unit: str
    meaning: str
    symbolic: Definition | None = None
    numeric: Definition | None = None

    def holds(self, constraint: str) -> bool:
        """Whether the constraint named ``constraint`` belongs to this family."""
        return constraint.startswith(self.prefixes) or constraint.endswith(self.suffixes)


#: Every family, in the order their margins enter the NLP parameter vectors.
FAMILIES: tuple[ConstraintFamily, ...] = (
    ConstraintFamily("stability", ("stability_",), (), "stability_margin_m", "m",
                     "the COM's support point inside the support polygon, on the flat and on the slope"),
    ConstraintFamily("terrain clearance", ("clear_ground_", "clear_slope_", "wheel_clear_", "wheel_gap_",
                                           "wheel_separation"), (), "collision_margin_m", "m",
                     "points and collision shapes off the ground and the slope, wheels apart"),
    ConstraintFamily("self collision", ("self_clear_",), (), "self_collision_margin_m", "m",
                     "collision shapes of links that no joint joins kept apart"),
    ConstraintFamily("camber", ("camber_",), (), None, "rad", "each wheel's tilt within its camber limit"),
    ConstraintFamily("joint limits", (), ("_lower", "_upper"), None, "rad",
                     "joint angles (and a base pitch a card limits) within their limits"),
)


def family_of(constraint: str) -> ConstraintFamily:
    """The family of the constraint named ``constraint``.

    Raises
    ------
    KeyError
        For a name no family holds (an LCP sign condition, ``lcp_...``, is no feasibility
        constraint).
    """
    for family in FAMILIES:
        if family.holds(constraint):
            return family
    raise KeyError(f"no constraint family holds {constraint!r}")


def margins(model: Any) -> dict[str, float]:
    """The margin of every family ``model`` keeps one of, by family name, m.

    ``model`` is a planar platform or a robot card: a family whose margin attribute the
    model does not have (a platform's self collision) is left out.
    """
    return {family.name: float(getattr(model, family.margin)) for family in FAMILIES
            if family.margin is not None and hasattr(model, family.margin)}


def defined() -> tuple[str, ...]:
    """Names of the families carrying their own definitions."""
    return tuple(family.name for family in FAMILIES if family.symbolic is not None)


def definitions_key() -> tuple[tuple[str, str], ...]:
    """``(name, digest)`` of each family carrying its own definitions (a part of the NLP
    caches' keys): the digest is of its symbolic definition's code, constants, defaults and
    captured values, so a family redefined under its name is built again, not loaded from
    the disk cache (a value read from a global at call time is not seen)."""
    return tuple((family.name, _digest(family.symbolic)) for family in FAMILIES if family.symbolic is not None)


def _digest(function: Callable[..., Any]) -> str:
    """A digest of what decides ``function``'s result besides its globals."""
    code = getattr(function, "__code__", None)
    if code is None:  # a callable object, not a function: its type and its state
        return hashlib.sha256(repr((type(function).__qualname__, vars(function) if hasattr(function, "__dict__")
                                    else function)).encode("utf-8")).hexdigest()
    cells = tuple(repr(c.cell_contents) for c in function.__closure__ or ())
    return hashlib.sha256(repr((_code(code), repr(function.__defaults__), cells)).encode("utf-8")).hexdigest()


def _code(code: types.CodeType) -> tuple:
    """A code object's bytecode, names and constants, nested functions' code included."""
    consts = tuple(_code(c) if isinstance(c, types.CodeType) else repr(c) for c in code.co_consts)
    return code.co_code, code.co_names, consts


def defined_constraints(points: Mapping[str, Any], angle: Any, symbolic: bool,
                        kept: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The constraints of every family with its own definitions, by name (>= 0 when met).

    Parameters
    ----------
    points, angle
        As for :data:`Definition`.
    symbolic
        The symbolic definitions (the NLPs) or the numeric ones (the verification).
    kept
        The margins by family name (m; symbols of the NLP parameter vector or numbers, as
        from :func:`margins`): a family with a margin receives its own.

    Raises
    ------
    KeyError
        For a family with a margin that ``kept`` does not hold (the model lacks its attribute).
    """
    out: dict[str, Any] = {}
    kept = {} if kept is None else kept
    for family in FAMILIES:
        definition = family.symbolic if symbolic else family.numeric
        if definition is None:
            continue
        if family.margin is None:
            out.update(definition(points, angle))
        elif family.name in kept:
            out.update(definition(points, angle, kept[family.name]))
        else:
            raise KeyError(f"constraint family {family.name!r} keeps the margin {family.margin!r}, "
                           "which this model does not have")
    return out
