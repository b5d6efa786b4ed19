"""The one NLP builder: a configuration NLP's definition from a model of :mod:`dynamics.contact_model`.

:func:`nlp_definition` builds ``(x, P) -> (f, value, [config,] g_1, ..., g_m)`` for the
planar and for the 3-D model alike: it lays out the parameter vector ``P``
(:func:`parameter_layout`: the model's blocks, one margin entry per family of
:data:`constraints.families.FAMILIES` the model keeps a margin of, then the blocks of the
constraint assembly), asks the model for its expressions and its indicator's closed form
on the contact sets (:class:`dynamics.contact_model.ContactSets`: fixed per NLP or masks in
``P``), and names the constraints ``g`` in one order: the model's equalities, the
constraints of the toolkit's families (the model's :class:`Assembly`), those of the families
with their own definitions (each with its margin from ``P``), the LCP sign conditions.
:mod:`optim.nlp` (planar) and :mod:`optim.robot_nlp` (3-D) consume the Function.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, Callable, Mapping, Protocol, TypeVar

import casadi as ca
import numpy as np

from admissible_energy.constraints import families
from admissible_energy.dynamics.contact_model import Block, ContactModel, ContactSets, ImpactExpressions
from admissible_energy.dynamics.jit import register_cache

#: The entry of ``P`` holding the objective sense (+1 maximise, -1 minimise).
SENSE = "sense"


class Decision(Protocol):
    """Decision variables of an NLP: ``(P, layout) -> (x, config, p)``, the symbols ``x``,
    the configuration they set and the design parameters (from ``P``, or ``x`` in design mode)."""

    def __call__(self, P: ca.SX, layout: Mapping[str, slice]) -> tuple[ca.SX, ca.SX, ca.SX]:
        ...


class Assembly(Protocol):
    """The constraints of the toolkit's own families on one model (their expressions in
    :mod:`constraints`), ``>= 0`` when met, by name; ``blocks`` the entries of ``P`` they read
    besides the model's."""

    blocks: tuple[Block, ...]

    def __call__(self, e: Any, P: ca.SX, layout: Mapping[str, slice], kept: Mapping[str, ca.SX]
                 ) -> dict[str, Any]:
        ...


_F = TypeVar("_F", bound=Callable[..., Any])


def per_registry(maxsize: int) -> Callable[[_F], _F]:
    """Cache a build per process (``functools.lru_cache``) for each state of the family
    registry :data:`constraints.families.FAMILIES`: a family added, or moved to another
    margin, after a build is built with, not handed the NLP built before it. The wrapper's
    ``cache_clear`` empties it (so does :func:`dynamics.jit.clear_caches`), its ``cache_info``
    is the ``lru_cache``'s."""

    def decorate(function: _F) -> _F:
        @functools.lru_cache(maxsize=maxsize)
        def cached(registry: tuple, *args: Any, **kwargs: Any) -> Any:
            return function(*args, **kwargs)

        @functools.wraps(function)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            return cached(families.FAMILIES, *args, **kwargs)

        wrapper.cache_clear = cached.cache_clear  # type: ignore[attr-defined]
        wrapper.cache_info = cached.cache_info  # type: ignore[attr-defined]
        register_cache(cached.cache_clear)
        return wrapper  # type: ignore[return-value]

    return decorate


#: Per platform or card class: the registry it was read from and ``(family, attribute, entry)`` of each margin.
_SLOTS: dict[type, tuple[tuple, tuple[tuple[str, str, str], ...]]] = {}


register_cache(_SLOTS.clear)


def _slots(source: type) -> tuple[tuple[str, str, str], ...]:
    """``(family name, margin attribute, entry of P)`` of each margin instances of ``source``
    hold, read again whenever the registry changes (a family added) or
    :func:`dynamics.jit.clear_caches` is called."""
    registry = families.FAMILIES
    cached = _SLOTS.get(source)
    if cached is None or cached[0] is not registry:
        names = {f.name for f in dataclasses.fields(source)}
        slots = tuple((family.name, family.margin, family.margin.replace("_margin", "")) for family in registry
                      if family.margin is not None and (family.margin in names or hasattr(source, family.margin)))
        cached = _SLOTS[source] = (registry, slots)
    return cached[1]


def margin_slots(source: type) -> dict[str, str]:
    """The entry of ``P`` of each family's margin that instances of ``source`` (a platform or
    card class) hold, by family name: the margin attribute less ``_margin``
    (``stability_margin_m`` -> ``stability_m``)."""
    return {family: slot for family, _, slot in _slots(source)}


def parameter_layout(model: ContactModel, contacts: ContactSets, extra: tuple[Block, ...] = ()) -> dict[str, slice]:
    """Slices of the NLP parameter vector ``P``: the model's blocks (its margins' among them)
    then ``extra``; the margin entries appear once however many families share one."""
    slots = tuple(dict.fromkeys(slot for _, _, slot in _slots(model.margin_source)))
    out, start = {}, 0
    for name, size in (*model.parameter_blocks(slots, contacts), *extra):
        out[name] = slice(start, start + size)
        start += size
    return out


def fill_margins(P: np.ndarray, layout: Mapping[str, slice], source: Any) -> None:
    """Write the margins (m) of the platform or card ``source`` into ``P`` (in place)."""
    for _, attribute, slot in _slots(type(source)):
        P[layout[slot]] = getattr(source, attribute)


@dataclasses.dataclass(frozen=True)
class Built:
    """A model's symbols and expressions, shared by the NLPs of its contact sets.

    Attributes
    ----------
    layout
        Slices of ``P`` (:func:`parameter_layout`).
    P, x
        The parameter vector's and the decision variables' symbols.
    expressions
        The model's :class:`dynamics.contact_model.ImpactExpressions` at them.
    """

    layout: dict[str, slice]
    P: ca.SX
    x: ca.SX
    expressions: ImpactExpressions


def build(model: ContactModel, decision: Decision, contacts: ContactSets, extra: tuple[Block, ...] = ()) -> Built:
    """The symbols and the model's expressions; they depend on the slope's candidates of
    ``contacts``, not on a fixed active set, so one build serves every set's NLP."""
    layout = parameter_layout(model, contacts, extra)
    P = ca.SX.sym("P", max(s.stop for s in layout.values()))
    x, config, p = decision(P, layout)
    return Built(layout, P, x, model.expressions(config, p, P, layout, contacts))


def nlp_definition(model: ContactModel, decision: Decision, assembly: Assembly, indicator: str,
                   contacts: ContactSets, built: Built | None = None, name: str = "definition") -> ca.Function:
    """``(x, P) -> (f, value, *outputs, g_1, ..., g_m)`` of one configuration NLP.

    Parameters
    ----------
    model
        The planar or the 3-D model.
    decision
        The decision variables and what they set.
    assembly
        The toolkit's families' constraints on this model.
    indicator
        The indicator the NLP optimises (its closed form from ``model``).
    contacts
        The contact sets: one fixed set, or masks in ``P``.
    built
        The model's symbols and expressions (:func:`build` of these arguments), where the
        NLPs of several sets share them; built here when ``None``.

    Returns
    -------
    casadi.Function
        ``f = -sense * value`` (J), ``value`` the indicator (J), the model's further outputs
        (3-D: ``config``), then every constraint named: equalities, feasibility
        constraints (``>= 0`` when met), sign conditions ``lcp_...``.
    """
    built = build(model, decision, contacts, assembly.blocks) if built is None else built
    layout, P, x, e = built.layout, built.P, built.x, built.expressions
    kept = {family: P[layout[slot]][0] for family, slot in margin_slots(model.margin_source).items()}
    value, signs = model.indicator(e, indicator, P, layout, contacts)
    cons: dict[str, Any] = dict(e.equalities)
    cons.update(assembly(e, P, layout, kept))
    cons.update(families.defined_constraints(e.points, e.angle, True, kept))
    cons.update(signs)
    sense = P[layout[SENSE]][0]
    outputs = [-sense * value, value, *e.outputs.values(), *(ca.SX(v) for v in cons.values())]
    return ca.Function(name, [x, P], outputs, ["x", "p"], ["f", "value", *e.outputs, *cons])
