"""Simulation parameters: what a physics engine needs beyond the impact model's robot.

The contact model, the integrator timestep, the collision shapes, the drive (gearmotor
torque-speed line and speed controller), the suspension servos and the climb protocol
are not part of a :class:`dynamics.platform.Platform`; they live in a companion TOML file
beside it (built in: ``dynamics/descriptions/thesis_platform/thesis_simulation.toml``), with the same rules
as a platform file: every number is ``{ value, provenance, source }``, provenance one of
``published``, ``estimated``, ``calibrated``, and nothing unknown is accepted.

Each name carries its SI unit; :data:`RANGES` gives the interval a physical value must
lie in (a wrong unit or a typo is caught there, not in a simulation that blows up).

Two schemas share these rules. ``platform`` (:data:`RANGES`) is the planar platform's,
with the thesis's shoulder and elbow servos, gearmotor drive and collision outline.
``card`` (:data:`CARD_RANGES`) is a robot card's (:mod:`dynamics.simulation.card_mjcf`):
contact, integrator and protocol as above and one servo class for every locked joint;
the card's URDF gives the collision shapes and the card the wheels. A card simulated
with a ``platform`` file takes its contact, integrator and protocol numbers and its
servos by joint name (:func:`servo_of`).
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

from ..errors import InputError
from ..files import read_small_text, user_path
from ..parameters import PROVENANCES
from ..platform import Quantity
from ..platform_reader import is_number

#: Files larger than this are refused before they are read, bytes.
MAX_FILE_BYTES = 100_000

#: Every parameter by dotted name, with the closed interval its value must lie in.
RANGES: dict[str, tuple[float, float]] = {
    "contact.time_constant_s": (1e-5, 0.1),
    "contact.damping_ratio": (0.05, 10.0),
    "contact.impedance": (0.5, 0.9999),
    "contact.friction": (0.0, 5.0),
    "integrator.timestep_s": (1e-6, 0.01),
    "wheel.width_m": (1e-3, 1.0),
    "geometry.body_width_m": (1e-3, 5.0),
    "drive.stall_torque_N_m": (1e-3, 1e3),
    "drive.free_speed_rad_s": (0.1, 1e4),
    "drive.supply_fraction": (0.01, 1.0),
    "drive.speed_command_rad_s": (0.0, 1e4),
    "drive.run_time_s": (0.0, 100.0),
    "drive.start_distance_m": (0.0, 100.0),
    "drive.speed_gain_N_m_s": (0.0, 1e3),
    "drive.integral_time_s": (1e-4, 100.0),
    "drive.rotor_inertia_kg_m2": (0.0, 1.0),
    "servo.shoulder_torque_N_m": (1e-3, 1e4),
    "servo.elbow_torque_N_m": (1e-3, 1e4),
    "servo.shoulder_stiffness_N_m_rad": (1e-3, 1e6),
    "servo.elbow_stiffness_N_m_rad": (1e-3, 1e6),
    "servo.no_load_speed_rad_s": (1e-3, 1e4),
    "servo.shoulder_rotor_inertia_kg_m2": (0.0, 10.0),
    "servo.elbow_rotor_inertia_kg_m2": (0.0, 10.0),
    "servo.gear_friction_fraction": (0.0, 1.0),
    "servo.deadband_rad": (0.0, 0.2),
    "tyre.time_constant_s": (1e-4, 0.1),
    "tyre.damping_ratio": (0.05, 10.0),
    "protocol.coast_gap_m": (1e-5, 0.1),
    "protocol.settle_time_s": (0.0, 10.0),
    "protocol.max_time_s": (0.01, 100.0),
    "protocol.slope_length_m": (0.01, 100.0),
}
NAMES: tuple[str, ...] = tuple(RANGES)
#: The parameters of a robot card's simulation, with their ranges (see the module docstring).
CARD_RANGES: dict[str, tuple[float, float]] = {
    **{name: RANGES[name] for name in ("contact.time_constant_s", "contact.damping_ratio", "contact.impedance",
                                       "contact.friction", "integrator.timestep_s")},
    "servo.torque_N_m": (1e-3, 1e4),
    "servo.stiffness_N_m_rad": (1e-3, 1e6),
    "servo.no_load_speed_rad_s": (1e-3, 1e4),
    "servo.rotor_inertia_kg_m2": (0.0, 10.0),
    "servo.gear_friction_fraction": (0.0, 1.0),
    **{name: RANGES[name] for name in ("protocol.coast_gap_m", "protocol.settle_time_s", "protocol.max_time_s")},
}
#: Parameters that belong to the robot's description, not to its simulation: refused here,
#: by name, with the platform field that holds each (one number, read in one place).
PLATFORM_FIELDS: dict[str, str] = {"geometry.link_radius_m": "platform.link_radius_m"}
#: Ranges of each schema, by schema name.
SCHEMAS: dict[str, dict[str, tuple[float, float]]] = {"platform": RANGES, "card": CARD_RANGES}


@dataclasses.dataclass(frozen=True)
class SimulationParameters:
    """A validated set of simulation parameters.

    Attributes
    ----------
    values
        Every parameter by dotted name (see :data:`RANGES`), SI units.
    quantities
        The same with provenance and source.
    schema
        ``platform`` or ``card`` (see the module docstring).
    """

    values: dict[str, float]
    quantities: dict[str, Quantity]
    schema: str = "platform"

    @property
    def ranges(self) -> dict[str, tuple[float, float]]:
        """Every parameter of this schema with its range."""
        return SCHEMAS[self.schema]

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def replace(self, **changes: float) -> "SimulationParameters":
        """A copy with parameters replaced; keys are dotted names with ``.`` written ``__``.

        ``params.replace(contact__friction=0.5)`` changes ``contact.friction``; the source
        of a changed number says that it was varied from the file's value.
        """
        values, quantities = dict(self.values), dict(self.quantities)
        for key, value in changes.items():
            name = key.replace("__", ".")
            if name not in self.ranges:
                raise InputError(f"simulation parameter {name!r} is not known; allowed: {', '.join(self.ranges)}")
            value = _checked(name, value, self.ranges)
            old = quantities[name]
            values[name] = value
            quantities[name] = Quantity(value, old.provenance, f"varied from {old.value!r}: {old.source}")
        return SimulationParameters(values, quantities, self.schema)

    def key(self) -> tuple[tuple[str, float], ...]:
        """Hashable identity of the values (for caches)."""
        return tuple((n, self.values[n]) for n in self.ranges)


def default_parameters_path() -> Path:
    """Path of the built-in simulation parameters of the thesis platform."""
    return Path(str(resources.files("admissible_energy.dynamics.descriptions.thesis_platform").joinpath("thesis_simulation.toml")))


def card_parameters_path(card: str | os.PathLike[str] | None = None) -> Path:
    """Where a robot card's simulation parameters are read from (see the module docstring).

    ``card`` is the card's file or a built-in robot's name (``None``: the thesis
    platform), as :func:`dynamics.robot.card.load_card` takes it. ``simulation.toml``
    beside the card if there is one; the thesis platform's built-in parameters for the
    built-in thesis platform card (its one description, shared with the planar
    simulation); otherwise the estimates for any robot,
    ``dynamics/descriptions/simulation_estimates.toml``.
    """
    from ..robot.card import card_path

    card_file = card_path(card)
    beside = card_file.parent / "simulation.toml"
    if beside.is_file():
        return beside
    robots = Path(str(resources.files("admissible_energy.dynamics.descriptions")))
    if card_file.resolve() == (robots / "thesis_platform" / "card.toml").resolve():
        return default_parameters_path()
    return robots / "simulation_estimates.toml"


def load_card_parameters(card: str | os.PathLike[str] | None = None,
                         path: str | os.PathLike[str] | None = None) -> SimulationParameters:
    """A robot card's simulation parameters: ``path`` if given (a card's or a platform's
    file), else those of :func:`card_parameters_path` for ``card`` (a card file or a
    built-in robot's name).

    Raises
    ------
    InputError
        One line naming the file or field, the value and what is allowed.
    """
    return load_parameters(card_parameters_path(card) if path is None else path, schema="any")


def load_parameters(path: str | os.PathLike[str] | None = None, schema: str = "platform") -> SimulationParameters:
    """Read and validate a simulation parameters file (``None``: the built-in one).

    ``schema`` is ``platform``, ``card`` or ``any`` (a card's file, or a platform's, told
    apart by its servo section: see the module docstring).

    Raises
    ------
    InputError
        One line naming the file or field, the value and what is allowed.
    """
    path = user_path(path, "simulation parameters path") if path is not None else default_parameters_path()
    return parse_parameters(_read_text(path), origin=str(path), schema=schema)


def parse_parameters(text: str, origin: str = "<string>", schema: str = "platform") -> SimulationParameters:
    """Parse and validate simulation parameters from TOML text (see :func:`load_parameters`)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"simulation parameters {origin!r} are not valid TOML: {exc}") from None
    if schema == "any":
        servo = doc.get("servo")
        schema = "card" if isinstance(servo, dict) and "stiffness_N_m_rad" in servo else "platform"
    ranges = SCHEMAS[schema]
    values, quantities = {}, {}
    for name in ranges:
        qty = _quantity(doc, name, ranges)
        values[name], quantities[name] = qty.value, qty
    _reject_unknown(doc, ranges)
    return SimulationParameters(values, quantities, schema)


def to_toml(params: SimulationParameters) -> str:
    """The parameters as TOML text, provenance included (reads back equal)."""
    lines: list[str] = []
    section = None
    for name in params.ranges:
        head, key = name.split(".")
        if head != section:
            lines += ([""] if lines else []) + [f"[{head}]"]
            section = head
        qty = params.quantities[name]
        lines.append(f"{key} = {{ value = {qty.value!r}, provenance = {_string(qty.provenance)}, "
                     f"source = {_string(qty.source)} }}")
    return "\n".join(lines) + "\n"


def _string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _quantity(doc: dict[str, Any], name: str, ranges: dict[str, tuple[float, float]]) -> Quantity:
    head, key = name.split(".")
    table = doc.get(head)
    node = table.get(key) if isinstance(table, dict) else None
    if node is None:
        raise InputError(f"simulation parameter {name!r} is missing")
    if not isinstance(node, dict):
        raise InputError(f"simulation parameter {name!r} must be a table {{ value, provenance, source }}")
    extra = set(node) - {"value", "provenance", "source"}
    if extra:
        raise InputError(f"simulation parameter {name!r} has unknown key {sorted(extra)[0]!r}; "
                         "allowed: value, provenance, source")
    for part in ("value", "provenance", "source"):
        if part not in node:
            raise InputError(f"simulation parameter {name}.{part} is missing")
    if node["provenance"] not in PROVENANCES:
        raise InputError(f"simulation parameter {name}.provenance is {node['provenance']!r}; "
                         f"allowed: {', '.join(PROVENANCES)}")
    if not isinstance(node["source"], str) or not node["source"].strip():
        raise InputError(f"simulation parameter {name}.source must be a non-empty string")
    return Quantity(_checked(name, node["value"], ranges), node["provenance"], node["source"])


def _checked(name: str, value: Any, ranges: dict[str, tuple[float, float]]) -> float:
    if not is_number(value):
        raise InputError(f"simulation parameter {name} must be a finite number, got {value!r}")
    lo, hi = ranges[name]
    value = float(value)
    if not lo <= value <= hi:
        raise InputError(f"simulation parameter {name} is {value:g}; it must lie in [{lo:g}, {hi:g}]")
    return value


def _reject_unknown(doc: dict[str, Any], ranges: dict[str, tuple[float, float]]) -> None:
    sections = {n.split(".")[0] for n in ranges}
    for head, table in doc.items():
        if head not in sections or not isinstance(table, dict):
            raise InputError(f"simulation parameters have unknown section {head!r}; allowed: {', '.join(sorted(sections))}")
        for key in table:
            name = f"{head}.{key}"
            if name in PLATFORM_FIELDS:
                raise InputError(f"simulation parameter {name} is not a simulation parameter; the platform's "
                                 f"{PLATFORM_FIELDS[name]} gives it (the optimiser keeps the same links clear)")
            if name not in ranges:
                raise InputError(f"simulation parameter {name} is not known")


def _read_text(path: Path) -> str:
    """The text of a parameters file; only a regular, small, UTF-8 file is read."""
    return read_small_text(path, "simulation parameters", MAX_FILE_BYTES)


def tyre_changes(params: SimulationParameters) -> tuple[tuple[str, float], ...]:
    """The changes that put the compliant tyre (``tyre.*``) in place of the stiff contact.

    The stiff contact (``contact.*``) stands for the impact model's rigid one: the regime
    in which the simulation checks the model. The tyre is the thesis's condition: a
    contact lasting the ~11 ms of the high-speed video, with a slight rebound.
    """
    return (("contact.time_constant_s", params["tyre.time_constant_s"]),
            ("contact.damping_ratio", params["tyre.damping_ratio"]))


def servo_damping_N_m_s(params: SimulationParameters, joint: str) -> float:
    """Back-EMF damping of a suspension servo, stall torque over no-load speed, N m s.

    ``joint`` is ``"shoulder"`` or ``"elbow"``.
    """
    return params[f"servo.{joint}_torque_N_m"] / params["servo.no_load_speed_rad_s"]


def drive_envelope(params: SimulationParameters) -> tuple[float, float]:
    """Torque at zero speed and back-EMF slope of the drive at its supply fraction.

    Returns
    -------
    tuple of float
        ``(tau_max, slope)``: the gearmotor delivers ``tau in [-tau_max - slope w,
        tau_max - slope w]`` at wheel speed ``w`` (N m and N m s), the straight
        torque-speed line through stall and free speed, scaled to the supply fraction.
    """
    tau_stall = params["drive.stall_torque_N_m"]
    return params["drive.supply_fraction"] * tau_stall, tau_stall / params["drive.free_speed_rad_s"]


@dataclasses.dataclass(frozen=True)
class Servo:
    """A position servo on a locked joint: stiffness (N m/rad), stall torque (N m), back-EMF
    damping (N m s), reflected rotor inertia (kg m^2) and dry gear friction (N m)."""

    stiffness: float
    torque: float
    damping: float
    armature: float
    friction: float


def servo_of(params: SimulationParameters, joint: str) -> Servo:
    """The servo holding ``joint`` under ``params``.

    A card's parameters (schema ``card``) give one servo class for every locked joint. The
    thesis platform's (schema ``platform``) give its shoulder and elbow servos: a joint
    named ``..._elbow`` takes the elbow's, every other locked joint (the shoulders, and the
    differential, which the thesis keeps locked) the shoulder's.
    """
    if params.schema == "card":
        kind = ""
    else:
        kind = "elbow_" if joint.endswith("elbow") else "shoulder_"
    torque = params[f"servo.{kind}torque_N_m"]
    return Servo(params[f"servo.{kind}stiffness_N_m_rad"], torque, torque / params["servo.no_load_speed_rad_s"],
                 params[f"servo.{kind}rotor_inertia_kg_m2"], params["servo.gear_friction_fraction"] * torque)
