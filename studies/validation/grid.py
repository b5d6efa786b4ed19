"""The validation study's grid: which climbs it simulates.

Six parts:

- ``contact`` (5.2): the neutral configuration at slopes one degree apart around the
  rear wheel's transition angle, coasting, with rigid and servo joints: where the rear
  wheel starts to lift, against the impact model.
- ``impact`` (thesis 5.2-5.3 in silico): random configurations within the joint limits
  (uniform, seeded, valid contact pose) x slope angles from 10 to 60 degrees, coasting
  with rigid joints: the energy just after impact against the indicators, the contacts
  that open against the predicted active set, the height gain against T_a.
- ``manoeuvre`` (5.4): the three configurations of Table 5.1 at 25, 30 and 40 degrees,
  and further random configurations at five angles, in both protocols (coasting and the
  thesis's drive), rigid joints: U_g and U_g - W_f against T_a, T_a-COM and T_a-ul.
- ``ability``: the thesis's three configurations and further random ones driven until
  they stall, slip back or reach the top of the slope (``until-stall``) at slopes one
  degree apart: the steepest slope each climbs, against its T_a.
- ``optimised``: the configurations :func:`optim.solve.optimise` gives for maximum and
  minimum T_a (at 40 degrees, used at every angle as in the thesis, and at each angle
  itself), in both protocols, against the neutral configuration of ``manoeuvre``.
- ``sensitivity``: a subset of the impact cases under :data:`VARIANTS` (contact time
  constant and impedance, timestep, friction, joint model, wheel inertia, a small
  restitution, the compliant tyre, the thesis's conditions), and the thesis cases under
  :data:`DRIVE_VARIANTS` (rotor inertia, servo joints and their stiffness, slope
  friction, contact duration, speed controller gains, the thesis's conditions) in the
  thesis's protocol and driven until stall, each against its own baseline.

Every approach speed is the thesis experiments' (the drive's 4 rev/s on the wheel
radius), so that coasting and driven climbs meet the slope alike.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError, InputError
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.simulation.parameters import SimulationParameters, tyre_changes

from . import PARTS
from .tasks import ClimbTask

THESIS_CASES = {"thesis_default": (45.0, 45.0, -45.0, -45.0), "thesis_max": (85.0, 70.0, -16.0, 7.7),
                "thesis_min": (20.5, 72.0, -72.0, -62.0)}


@dataclasses.dataclass(frozen=True)
class Variant:
    """A change of the simulation for the sensitivity study.

    Attributes
    ----------
    name, description
        Identifier and what it changes (for the report).
    params_changes, platform_changes
        ``(dotted name, value)`` changes of the simulation parameters and the platform.
    slope_friction
        Friction coefficient of the slope, or ``None`` for the parameters'.
    joints
        Joint model.
    tyre
        Whether the compliant tyre (``tyre.*``) replaces the stiff contact
        (:func:`dynamics.simulation.parameters.tyre_changes`).
    scales
        ``(dotted name, factor)``: simulation parameters multiplied by a factor.
    """

    name: str
    description: str
    params_changes: tuple[tuple[str, float], ...] = ()
    platform_changes: tuple[tuple[str, float], ...] = ()
    slope_friction: float | None = None
    joints: str = "rigid"
    tyre: bool = False
    scales: tuple[tuple[str, float], ...] = ()

    def changes(self, params: SimulationParameters) -> tuple[tuple[str, float], ...]:
        """Every change of the simulation parameters this variant makes to ``params``."""
        return (self.params_changes + (tyre_changes(params) if self.tyre else ())
                + tuple((name, factor * params[name]) for name, factor in self.scales))


VARIANTS: tuple[Variant, ...] = (
    Variant("baseline", "the simulation parameters as estimated"),
    Variant("contact_1ms", "contact time constant 1 ms (timestep 0.25 ms to resolve it)",
            (("contact.time_constant_s", 0.001), ("integrator.timestep_s", 0.00025))),
    Variant("contact_4ms", "contact time constant 4 ms", (("contact.time_constant_s", 0.004),)),
    Variant("impedance_0.95", "contact impedance 0.95 (MuJoCo's default upper value)", (("contact.impedance", 0.95),)),
    Variant("timestep_half", "timestep halved to 0.25 ms", (("integrator.timestep_s", 0.00025),)),
    Variant("friction_0.5", "friction coefficient 0.5", (("contact.friction", 0.5),)),
    Variant("friction_1.2", "friction coefficient 1.2", (("contact.friction", 1.2),)),
    Variant("frictionless_slope", "no friction on the slope (the impact model's assumption)", slope_friction=0.0),
    Variant("servo_joints", "position servos instead of rigid joints", joints="servo"),
    # A coasting wheel spins free of its gearmotor, so its spin inertia is the wheel's own, at
    # most m r^2 (a thin ring: 26.19 g at 45 mm radius, 5.3035e-5 kg m^2; 2.2x the calibrated).
    Variant("wheel_inertia_ring", "wheel spin inertia 5.3e-5 kg m^2 (a thin ring, the most a wheel can have)",
            platform_changes=(("rear.wheel.inertia_kg_m2", 5.3e-5), ("front.wheel.inertia_kg_m2", 5.3e-5))),
    Variant("restitution_0.1", "contact damping ratio 0.6: a restitution of about 0.1",
            (("contact.damping_ratio", 0.6),)),
    Variant("tyre_contact", "the compliant tyre: an 11 ms contact with a slight rebound (tyre.*), rigid joints",
            tyre=True),
    Variant("thesis_conditions", "the thesis's conditions: the compliant tyre and HerkuleX-class servo joints",
            joints="servo", tyre=True),
)
DRIVE_VARIANTS: tuple[Variant, ...] = (
    Variant("baseline", "the simulation parameters as estimated"),
    Variant("rotor_half", "drive rotor inertia halved", (("drive.rotor_inertia_kg_m2", 0.000185),)),
    Variant("rotor_double", "drive rotor inertia doubled", (("drive.rotor_inertia_kg_m2", 0.00074),)),
    Variant("servo_joints", "position servos instead of rigid joints", joints="servo"),
    Variant("thesis_conditions", "the thesis's conditions: the compliant tyre and HerkuleX-class servo joints",
            joints="servo", tyre=True),
    Variant("slope_friction_0.6", "slope friction 0.6 (the low end for rubber on wood)", slope_friction=0.6),
    Variant("slope_friction_1.2", "slope friction 1.2 (a grippy tyre)", slope_friction=1.2),
    Variant("servo_stiffness_x0.5", "servo joints, stiffness halved", joints="servo",
            scales=(("servo.shoulder_stiffness_N_m_rad", 0.5), ("servo.elbow_stiffness_N_m_rad", 0.5))),
    Variant("servo_stiffness_x2", "servo joints, stiffness doubled", joints="servo",
            scales=(("servo.shoulder_stiffness_N_m_rad", 2.0), ("servo.elbow_stiffness_N_m_rad", 2.0))),
    Variant("contact_5ms", "a contact compressing in about 5 ms (time constant 7.7 ms, damping ratio 0.6)",
            (("contact.time_constant_s", 0.0077), ("contact.damping_ratio", 0.6))),
    Variant("contact_15ms", "a contact compressing in about 15 ms (time constant 23 ms, damping ratio 0.6)",
            (("contact.time_constant_s", 0.023), ("contact.damping_ratio", 0.6))),
    Variant("speed_gain_x0.5", "speed controller gain halved", scales=(("drive.speed_gain_N_m_s", 0.5),)),
    Variant("speed_gain_x2", "speed controller gain doubled", scales=(("drive.speed_gain_N_m_s", 2.0),)),
    Variant("integral_time_x0.5", "speed controller integral time halved", scales=(("drive.integral_time_s", 0.5),)),
    Variant("integral_time_x2", "speed controller integral time doubled", scales=(("drive.integral_time_s", 2.0),)),
)


@dataclasses.dataclass(frozen=True)
class GridSize:
    """How many climbs each part simulates."""

    contact_angles: tuple[float, ...]
    impact_configs: int
    impact_angles: tuple[float, ...]
    manoeuvre_configs: int
    manoeuvre_angles: tuple[float, ...]
    thesis_angles: tuple[float, ...]
    optimised_angles: tuple[float, ...]
    sensitivity_configs: int
    sensitivity_angles: tuple[float, ...]
    drive_sensitivity_configs: int
    variants: tuple[str, ...]
    drive_variants: tuple[str, ...]
    ability_configs: int = 0
    ability_angles: tuple[float, ...] = ()
    ability_sensitivity_angles: tuple[float, ...] = ()


_ALL = tuple(v.name for v in VARIANTS)
_ALL_DRIVE = tuple(v.name for v in DRIVE_VARIANTS)
#: The sizes by name (:data:`studies.validation.GRID_NAMES`, which the command line offers).
GRIDS: dict[str, GridSize] = {
    "full": GridSize(tuple(float(a) for a in range(20, 36)), 300, (10.0, 20.0, 30.0, 40.0, 50.0, 60.0), 100, (20.0, 25.0, 30.0, 35.0, 40.0),
                     (25.0, 30.0, 40.0), (25.0, 30.0, 40.0), 30, (20.0, 30.0, 40.0, 50.0), 5, _ALL, _ALL_DRIVE,
                     ability_configs=10, ability_angles=tuple(float(a) for a in range(30, 45)),
                     ability_sensitivity_angles=tuple(float(a) for a in range(26, 54, 3))),
    "small": GridSize(tuple(float(a) for a in range(22, 33, 2)), 50, (10.0, 20.0, 30.0, 40.0, 50.0, 60.0), 20, (20.0, 25.0, 30.0, 35.0, 40.0),
                      (25.0, 30.0, 40.0), (25.0, 30.0, 40.0), 10, (20.0, 30.0, 40.0, 50.0), 2, _ALL, _ALL_DRIVE,
                      ability_configs=2, ability_angles=(34.0, 37.0, 40.0, 43.0),
                      ability_sensitivity_angles=(36.0, 42.0)),
    "tiny": GridSize((25.0, 30.0), 2, (20.0, 45.0), 0, (30.0,), (30.0,), (), 1, (30.0,), 0,
                     ("baseline", "frictionless_slope"), (), ability_configs=0, ability_angles=(36.0, 42.0)),
}


@dataclasses.dataclass(frozen=True)
class ValidationSpec:
    """The study to run: a grid size, the seed of its random configurations and its parts."""

    grid: str = "full"
    seed: int = 20240601
    parts: tuple[str, ...] = PARTS

    def size(self) -> GridSize:
        if self.grid not in GRIDS:
            raise InputError(f"--grid is {self.grid!r}; allowed: {', '.join(GRIDS)}")
        return GRIDS[self.grid]


def check_parts(parts: tuple[str, ...]) -> tuple[str, ...]:
    """Parts of the study, each one of :data:`PARTS`."""
    for part in parts:
        if part not in PARTS:
            raise InputError(f"--parts has {part!r}; allowed: {', '.join(PARTS)}")
    if not parts:
        raise InputError(f"--parts is empty; give some of {', '.join(PARTS)}")
    return parts


def random_configurations(platform: Platform, n: int, seed: int) -> dict[str, tuple[float, ...]]:
    """``n`` configurations uniform within the joint limits with a valid contact pose, degrees, by name."""
    rng = np.random.default_rng(seed)
    lo, hi = platform.joint_bounds_rad()
    found: dict[str, tuple[float, ...]] = {}
    for _ in range(100 * n + 100):
        if len(found) == n:
            break
        q = rng.uniform(lo, hi)
        try:
            evaluate(platform, q, math.radians(30.0))
        except AdmissibleError:
            continue
        found[f"cfg{len(found):03d}"] = tuple(round(math.degrees(v), 6) for v in q)
    return found


def approach_speed(platform: Platform, params: SimulationParameters) -> float:
    """The experiments' approach speed: the drive's wheel speed command on the front wheel radius, m/s."""
    return params["drive.speed_command_rad_s"] * platform.parameters["front.wheel.radius_m"]


def build_tasks(spec: ValidationSpec, platform: Platform, params: SimulationParameters, platform_toml: str,
                params_toml: str, optimised: dict[str, tuple[tuple[float, ...], tuple[float, ...]]]) -> list[ClimbTask]:
    """Every climb of the study.

    ``optimised`` maps a case name to its configuration (degrees) and the angles it is
    simulated at (see :func:`studies.validation.runner.optimised_configurations`).
    """
    size = spec.size()
    speed = approach_speed(platform, params)
    configs = random_configurations(platform, max(size.impact_configs, size.manoeuvre_configs,
                                                  size.sensitivity_configs, size.ability_configs), spec.seed)
    names = list(configs)

    def task(part, case, q, angle, drive, variant=VARIANTS[0]):
        changes = variant.changes(params)
        return ClimbTask(part, variant.name, case, tuple(q), angle, drive, variant.joints, speed,
                         variant.slope_friction, platform_toml, params_toml, variant.platform_changes, changes)

    tasks: list[ClimbTask] = []
    if "contact" in spec.parts:
        servo = next(v for v in VARIANTS if v.name == "servo_joints")
        tasks += [task("contact", "thesis_default", THESIS_CASES["thesis_default"], a, "coast", v)
                  for v in (VARIANTS[0], servo) for a in size.contact_angles]
    if "impact" in spec.parts:
        tasks += [task("impact", c, configs[c], a, "coast") for c in names[: size.impact_configs]
                  for a in size.impact_angles]
    if "manoeuvre" in spec.parts:
        cases = [(c, q, size.thesis_angles) for c, q in THESIS_CASES.items()]
        cases += [(c, configs[c], size.manoeuvre_angles) for c in names[: size.manoeuvre_configs]]
        tasks += [task("manoeuvre", c, q, a, d) for c, q, angles in cases for a in angles for d in ("coast", "thesis")]
    if "ability" in spec.parts:
        cases = list(THESIS_CASES.items()) + [(c, configs[c]) for c in names[: size.ability_configs]]
        tasks += [task("ability", c, q, a, "until-stall") for c, q in cases for a in size.ability_angles]
    if "optimised" in spec.parts:
        tasks += [task("optimised", c, q, a, d) for c, (q, angles) in optimised.items() for a in angles
                  for d in ("coast", "thesis")]
    if "sensitivity" in spec.parts:
        chosen = [v for v in VARIANTS if v.name in size.variants]
        tasks += [task("sensitivity", c, configs[c], a, "coast", v) for v in chosen
                  for c in names[: size.sensitivity_configs] for a in size.sensitivity_angles]
        drive_cases = [(c, q) for c, q in THESIS_CASES.items()] + [(c, configs[c])
                                                                   for c in names[: size.drive_sensitivity_configs]]
        chosen = [v for v in DRIVE_VARIANTS if v.name in size.drive_variants]
        tasks += [task("drive_sensitivity", c, q, a, "thesis", v) for v in chosen for c, q in drive_cases
                  for a in size.thesis_angles]
        # The ability part's conclusions under the same variants, on the thesis's configurations.
        tasks += [task("ability_sensitivity", c, q, a, "until-stall", v) for v in chosen
                  for c, q in THESIS_CASES.items() for a in size.ability_sensitivity_angles]
    return tasks
