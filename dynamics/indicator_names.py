"""The names of the indicators a configuration NLP can optimise, in one place.

Importable without CasADi: the command line lists them as choices before it loads a model.

An indicator defined from the impact indicators is one entry of :data:`DERIVED`: its name,
the indicators it needs and its definition twice, numeric (the verification and
``evaluate``) and symbolic (the NLPs, their screening grid and the batch evaluation), each
a function of a mapping from the needed names to their values, J (floats, or CasADi
expressions). It is then a choice of ``optimise``, ``sweep`` and ``design``, planar and 3-D,
an attribute of every :class:`dynamics.indicators.Indicators` and
:class:`dynamics.robot.indicators3d.Indicators3D`, and a line of ``evaluate``. The lists
below are live views of :data:`DERIVED`, so an entry added at run time counts everywhere
in the process; worker processes that are not forked from it know only the entries of
this module. The disk cache of built NLPs is keyed on the indicator's name and the
toolkit's code: an entry added outside this module must not reuse a name with another
definition while the cache holds it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, Callable, Iterator, Mapping


@dataclasses.dataclass(frozen=True)
class DerivedIndicator:
    """An indicator defined from the impact indicators (see the module docstring).

    Attributes
    ----------
    needs
        The indicators it is computed from, among ``T``, ``Ta``, ``Ta_com`` and ``Ta_ul``
        (in 3-D where the card has joints to unlock), which the numeric and the symbolic
        models both give, or other entries of :data:`DERIVED`.
    numeric
        ``{name: value (J)} -> value``, floats.
    symbolic
        The same on CasADi expressions.
    description
        What it measures, with its unit.
    """

    needs: tuple[str, ...]
    numeric: Callable[[Mapping[str, float]], float]
    symbolic: Callable[[Mapping[str, Any]], Any]
    description: str = ""


#: Indicators defined from the impact indicators, by name.
DERIVED: dict[str, DerivedIndicator] = {}


class _Names(Sequence[str]):
    """A tuple of names with the entries of :data:`DERIVED` after ``head`` and before ``tail``,
    read whenever it is used."""

    def __init__(self, head: tuple[str, ...], tail: tuple[str, ...] = ()) -> None:
        self._head, self._tail = head, tail

    def _names(self) -> tuple[str, ...]:
        return self._head + tuple(DERIVED) + self._tail

    def __getitem__(self, index: Any) -> Any:
        return self._names()[index]

    def __len__(self) -> int:
        return len(self._names())

    def __iter__(self) -> Iterator[str]:
        return iter(self._names())

    def __contains__(self, name: object) -> bool:
        return name in self._names()

    def __repr__(self) -> str:
        return repr(self._names())


#: The impact indicators (J): T_a, T_a-COM, T_a-ul (thesis 4.4), and those of :data:`DERIVED`.
IMPACT_INDICATORS: Sequence[str] = _Names(("Ta", "Ta_com", "Ta_ul"))
#: The predicted driven climb energy U_climb (J) of :mod:`dynamics.climb_indicator`.
CLIMB = "climb"
#: Every indicator a planar NLP (optimise, sweep, design) and the batch evaluation take.
PLANAR_INDICATORS: Sequence[str] = _Names(("Ta", "Ta_com", "Ta_ul"), (CLIMB,))


#: The energies every evaluation reports (J), name and label: the pre-impact kinetic energy, T_a,
#: the constrained energy T_c, T_a-COM, T_a-ul and the kinetic energy just after the impact.
ENERGIES: tuple[tuple[str, str], ...] = (("T", "T"), ("Ta", "T_a"), ("Tc", "T_c"), ("Ta_com", "T_a-COM"),
                                         ("Ta_ul", "T_a-ul"), ("T_post", "T_post"))


def reported() -> tuple[tuple[str, str], ...]:
    """Name and label of every energy an evaluation reports: :data:`ENERGIES`, then each entry
    of :data:`DERIVED` (labelled by its name), read when called."""
    return ENERGIES + tuple((name, name) for name in DERIVED)


def energies_of(result: object) -> dict[str, float]:
    """``{name: value (J)}`` of :func:`reported` on an indicators result (planar or 3-D)."""
    return {name: float(getattr(result, name)) for name, _ in reported()}


def needed(wanted: Sequence[str]) -> set[str]:
    """``wanted`` and every indicator its entries of :data:`DERIVED` are computed from."""
    out = set(wanted)
    for name in wanted:
        if name in DERIVED:
            out |= needed(DERIVED[name].needs)
    return out


def with_derived(values: dict[str, Any], wanted: Sequence[str]) -> dict[str, Any]:
    """``values`` with the symbolic value of each entry of :data:`DERIVED` in ``wanted``."""
    for name in wanted:
        if name in DERIVED:
            with_derived(values, DERIVED[name].needs)
            values[name] = DERIVED[name].symbolic({n: values[n] for n in DERIVED[name].needs})
    return values


def derived_value(indicators: object, name: str) -> float:
    """The numeric value (J) of the entry ``name`` of :data:`DERIVED` on an indicators
    result; an ``AttributeError`` for any other name (the ``__getattr__`` of the results)."""
    definition = DERIVED.get(name)
    if definition is None:
        raise AttributeError(f"{type(indicators).__name__!r} object has no attribute {name!r}")
    return float(definition.numeric({n: getattr(indicators, n) for n in definition.needs}))


@dataclasses.dataclass(frozen=True, kw_only=True)
class ImpactEnergies:
    """What every indicators result records of one impact, planar or 3-D
    (:class:`dynamics.indicators.Indicators`, :class:`dynamics.robot.indicators3d.Indicators3D`).

    Attributes
    ----------
    T, Ta, Tc, Ta_com, Ta_ul
        Pre-impact, admissible, constrained, admissible-along-slope-at-COM and
        unlocked-admissible kinetic energies, J.
    T_post
        Kinetic energy of the post-impact velocity, J.
    active_contacts
        Contacts carrying an impulse.
    impulses_Ns
        Normal impulse per contact, N s.
    v1, va
        Pre-impact and admissible generalized velocities, shape (nv,).

    Any entry of :data:`DERIVED` reads as an attribute too (:func:`derived_value`), J.
    """

    T: float
    Ta: float
    Tc: float
    Ta_com: float
    Ta_ul: float
    T_post: float
    active_contacts: tuple[str, ...]
    impulses_Ns: dict[str, float]
    v1: Any
    va: Any

    def __getattr__(self, name: str) -> float:
        """An indicator of :data:`DERIVED`, J, from the fields."""
        return derived_value(self, name)
