"""admissible: admissible kinetic energy at obstacle contact, for designing wheeled robots.

The public Python API. Everything a study needs is importable from here; the
subpackages (``dynamics``, ``constraints``, ``optim``, ``studies``) are internal and may
move between releases.

Robots
    :func:`load_platform` and :class:`Platform` (the planar thesis platform, from its
    TOML description) and :func:`load_ensemble` (its calibrated ensemble); :func:`load_card` and :class:`RobotCard` (any robot: a card and
    its URDF); :class:`Terrain` (slope angle, yaw and side for the 3-D model).
Indicators
    :func:`evaluate` (planar) and :func:`evaluate3d` give T_a, T_c and the active
    contacts of one configuration at first contact with a slope, as :class:`Indicators`
    and :class:`Indicators3D`, feasible or not; :func:`check_feasibility` and
    :func:`check_feasibility3d` say whether it is, and which constraints it violates by
    how much (:class:`Feasibility`).
Optimisation
    :func:`optimise` and :func:`optimise3d` (joint angles maximising or minimising an
    indicator, verified independently: one :class:`OptimisationResult`, of which
    :class:`OptimisationResult3D` is another name); :func:`nearest_optimum` (:class:`NearestOptimum`) and
    :func:`closest_value_on_set` (:class:`SetMatch`) where the optima form a set;
    :func:`optimise_design` (link lengths and joints over several slopes:
    :class:`DesignResult`).
Sweeps
    :func:`run_sweep` over a :class:`SweepSpec` (resumable, serial, processes or Dask),
    summarised by :class:`SweepSummary`.
Simulation
    :func:`simulate_climb` (a MuJoCo climb of the thesis platform with
    :class:`SimulationParameters` from :func:`load_simulation_parameters`; a
    :class:`ClimbResult`); :func:`simulate_card_climb` (a coasting climb of any robot
    card on a 3-D terrain, parameters from :func:`load_card_simulation_parameters`; a
    :class:`CardClimbResult`).
Feasibility
    :func:`check_feasibility` and :func:`check_feasibility3d` (the constraints an optimum
    must meet, checked for one configuration: :class:`Feasibility`).
Parts of the results
    :class:`ContactPose` (3-D pose at first contact), :class:`Prediction` and
    :class:`SecondImpact` (of a simulated climb), :class:`Quantity` (a number with its
    provenance), :class:`Wheel`, :class:`JointSpec` and :class:`DesignParameter` (of a card).
Errors
    :class:`AdmissibleError`, the base of every error raised on purpose; bad input is an
    :class:`InputError` (a malformed platform file a :class:`PlatformError`, a robot card a
    :class:`RobotCardError`), a configuration without a contact pose a :class:`PoseError`,
    an impact problem without a solution an :class:`ImpactError`, a failed solve a
    :class:`SolveError`, a failed run a :class:`RunError` (a simulation a
    :class:`SimulationError`).

Names are imported on first use, so that ``import admissible_energy`` (and the
command line, which imports it first) does not pay for the libraries of the parts it
does not use.

Examples
--------
>>> import math
>>> import admissible_energy as adm
>>> platform = adm.load_platform()
>>> best = adm.optimise(platform, "max", math.radians(40))   # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .dynamics.ensemble import load_ensemble
    from .dynamics.errors import (AdmissibleError, ImpactError, InputError, PlatformError, PoseError,
                                  RobotCardError, RunError, SimulationError, SolveError)
    from .dynamics.indicator_names import DERIVED, DerivedIndicator
    from .dynamics.indicators import Indicators, evaluate
    from .dynamics.platform import Platform, Quantity, load_platform
    from .dynamics.robot.card import DesignParameter, JointSpec, RobotCard, load_card
    from .dynamics.robot.card_wheels import Wheel
    from .dynamics.robot.indicators3d import Indicators3D, evaluate3d
    from .dynamics.robot.pose import ContactPose
    from .dynamics.robot.terrain import Terrain
    from .dynamics.simulation.card_climb import simulate_card_climb
    from .dynamics.simulation.card_result import CardClimbResult
    from .dynamics.simulation.climb import simulate_climb
    from .dynamics.simulation.parameters import load_card_parameters as load_card_simulation_parameters
    from .dynamics.simulation.parameters import SimulationParameters
    from .dynamics.simulation.result import ClimbResult, Prediction, SecondImpact
    from .optim.design import DesignResult
    from .optim.link_design import optimise_design
    from .optim.feasibility import Feasibility, check_feasibility
    from .optim.feasibility import check_feasibility3d
    from .optim.nearest import NearestOptimum, nearest_optimum
    from .optim.set_match import SetMatch, closest_value_on_set
    from .optim.solve import OptimisationResult, optimise
    from .optim.robot_problem import OptimisationResult3D, optimise3d
    from .studies.sweep import SweepSpec, SweepSummary, run_sweep
    from .dynamics.simulation.parameters import load_parameters as load_simulation_parameters

#: Public name -> (module, attribute in it).
_EXPORTS: dict[str, tuple[str, str]] = {
    "load_ensemble": ("dynamics.ensemble", "load_ensemble"),
    "AdmissibleError": ("dynamics.errors", "AdmissibleError"),
    "ImpactError": ("dynamics.errors", "ImpactError"),
    "InputError": ("dynamics.errors", "InputError"),
    "PlatformError": ("dynamics.errors", "PlatformError"),
    "PoseError": ("dynamics.errors", "PoseError"),
    "RobotCardError": ("dynamics.errors", "RobotCardError"),
    "RunError": ("dynamics.errors", "RunError"),
    "SimulationError": ("dynamics.errors", "SimulationError"),
    "SolveError": ("dynamics.errors", "SolveError"),
    "DERIVED": ("dynamics.indicator_names", "DERIVED"),
    "DerivedIndicator": ("dynamics.indicator_names", "DerivedIndicator"),
    "Indicators": ("dynamics.indicators", "Indicators"),
    "evaluate": ("dynamics.indicators", "evaluate"),
    "Platform": ("dynamics.platform", "Platform"),
    "Quantity": ("dynamics.platform", "Quantity"),
    "load_platform": ("dynamics.platform", "load_platform"),
    "DesignParameter": ("dynamics.robot.card", "DesignParameter"),
    "JointSpec": ("dynamics.robot.card", "JointSpec"),
    "RobotCard": ("dynamics.robot.card", "RobotCard"),
    "load_card": ("dynamics.robot.card", "load_card"),
    "Wheel": ("dynamics.robot.card_wheels", "Wheel"),
    "Indicators3D": ("dynamics.robot.indicators3d", "Indicators3D"),
    "evaluate3d": ("dynamics.robot.indicators3d", "evaluate3d"),
    "ContactPose": ("dynamics.robot.pose", "ContactPose"),
    "Terrain": ("dynamics.robot.terrain", "Terrain"),
    "simulate_climb": ("dynamics.simulation.climb", "simulate_climb"),
    "simulate_card_climb": ("dynamics.simulation.card_climb", "simulate_card_climb"),
    "CardClimbResult": ("dynamics.simulation.card_result", "CardClimbResult"),
    "load_card_simulation_parameters": ("dynamics.simulation.parameters", "load_card_parameters"),
    "SimulationParameters": ("dynamics.simulation.parameters", "SimulationParameters"),
    "ClimbResult": ("dynamics.simulation.result", "ClimbResult"),
    "Prediction": ("dynamics.simulation.result", "Prediction"),
    "SecondImpact": ("dynamics.simulation.result", "SecondImpact"),
    "DesignResult": ("optim.design", "DesignResult"),
    "optimise_design": ("optim.link_design", "optimise_design"),
    "Feasibility": ("optim.feasibility", "Feasibility"),
    "check_feasibility": ("optim.feasibility", "check_feasibility"),
    "check_feasibility3d": ("optim.feasibility", "check_feasibility3d"),
    "NearestOptimum": ("optim.nearest", "NearestOptimum"),
    "nearest_optimum": ("optim.nearest", "nearest_optimum"),
    "SetMatch": ("optim.set_match", "SetMatch"),
    "closest_value_on_set": ("optim.set_match", "closest_value_on_set"),
    "OptimisationResult": ("optim.solve", "OptimisationResult"),
    "optimise": ("optim.solve", "optimise"),
    "OptimisationResult3D": ("optim.robot_problem", "OptimisationResult3D"),
    "optimise3d": ("optim.robot_problem", "optimise3d"),
    "SweepSpec": ("studies.sweep", "SweepSpec"),
    "SweepSummary": ("studies.sweep", "SweepSummary"),
    "run_sweep": ("studies.sweep", "run_sweep"),
    "load_simulation_parameters": ("dynamics.simulation.parameters", "load_parameters"),
}

__all__ = [
    "__version__",
    "AdmissibleError",
    "CardClimbResult",
    "check_feasibility",
    "check_feasibility3d",
    "ClimbResult",
    "closest_value_on_set",
    "ContactPose",
    "DERIVED",
    "DerivedIndicator",
    "DesignParameter",
    "DesignResult",
    "evaluate",
    "evaluate3d",
    "Feasibility",
    "ImpactError",
    "Indicators",
    "Indicators3D",
    "InputError",
    "JointSpec",
    "load_card",
    "load_card_simulation_parameters",
    "load_ensemble",
    "load_platform",
    "load_simulation_parameters",
    "nearest_optimum",
    "NearestOptimum",
    "OptimisationResult",
    "OptimisationResult3D",
    "optimise",
    "optimise3d",
    "optimise_design",
    "Platform",
    "PlatformError",
    "PoseError",
    "Prediction",
    "Quantity",
    "RobotCard",
    "RobotCardError",
    "run_sweep",
    "RunError",
    "SecondImpact",
    "SetMatch",
    "simulate_card_climb",
    "simulate_climb",
    "SimulationError",
    "SimulationParameters",
    "SolveError",
    "SweepSpec",
    "SweepSummary",
    "Terrain",
    "Wheel",
]


if not TYPE_CHECKING:  # type checkers see the imports above, not a catch-all
    def __getattr__(name: str) -> Any:
        if name == "__version__":
            from ._version import __version__

            return __version__
        try:
            module, attribute = _EXPORTS[name]
        except KeyError:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
        value = getattr(importlib.import_module(f"{__name__}.{module}"), attribute)
        globals()[name] = value
        return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
