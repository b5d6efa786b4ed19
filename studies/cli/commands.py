"""Every subcommand of ``admissible`` and its options, declared without the code that runs it.

The parser of the command line is built on every call, also for ``--help`` and for a
single ``evaluate``; the studies behind the other subcommands import MuJoCo, Matplotlib,
pandas, the QP solvers and the whole numerical stack. So the options are declared here,
with the standard library only, and each subcommand's function names the module that
runs it (:func:`run_in`): that module is imported when its subcommand runs, not before.
"""

from __future__ import annotations

import argparse
import importlib
import math
from typing import Any, Callable, Mapping

from admissible_energy.dynamics.indicator_names import PLANAR_INDICATORS

from admissible_energy.studies.cli.robot_options import add_robot_options, add_thesis_robot_option, refuse_robot_option

#: Backends of the sweep and validation studies (``studies.infra.backends.BACKENDS``).
BACKENDS = ("serial", "processes", "dask")
#: Indicators that can be optimised (the one registry, :mod:`dynamics.indicator_names`).
OPTIMISED_INDICATORS = PLANAR_INDICATORS
#: ``sweep --objective``: the objectives each choice runs.
OBJECTIVE_CHOICES = {"max": ("max",), "min": ("min",), "both": ("max", "min")}

Command = Callable[[argparse.Namespace], int]


def run_in(module: str, function: str) -> Command:
    """A subcommand's function that imports the study module ``module`` (of
    ``admissible_energy.studies``) when it runs and calls its ``function``."""
    name = f"admissible_energy.studies.{module}"

    def run(args: argparse.Namespace) -> int:
        return getattr(importlib.import_module(name), function)(args)

    run.__qualname__ = run.__name__ = f"{name}.{function}"
    return run


def number(option: str) -> Callable[[str], float]:
    """argparse ``type`` of a finite number, its error naming ``option``."""
    def convert(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} must be a number, got {text[:40]!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{option} must be a finite number, got {text[:40]!r}")
        return value

    return convert


def add_commands(sub: Any, own: Mapping[str, Command]) -> None:
    """Add every subcommand to the subparsers ``sub``, in the order ``--help`` lists them.

    ``own`` holds the functions of the command line's own subcommands (``evaluate``,
    ``urdf``, ``optimise``), defined in the module that builds the parser.
    """
    _add_evaluate(sub, own["evaluate"])
    _add_urdf(sub, own["urdf"])
    _add_optimise(sub, own["optimise"])
    _add_table(sub)
    _add_calibrate(sub)
    _add_sweep(sub)
    _add_design(sub)
    _add_benchmark(sub)
    _add_robot3d(sub)
    _add_simulate(sub)
    _add_schedule_study(sub)
    _add_validate(sub)


class _NoFile(str):
    """The value of an option given without its optional file (``--ensemble`` alone): an
    empty string, told apart from an empty file name given on the command line
    (``--ensemble ""``), which is refused (:func:`blank_option`)."""


#: ``--ensemble`` given without a file: the built-in ensemble (equal to "").
BUILT_IN = _NoFile("")


def blank_option(action: argparse.Action, value: Any) -> str:
    """Why the value of an option is refused as empty, or "" where it is not: a text value
    that is empty, blank or only commas names nothing (``--robot ""``, ``--passive ,``),
    where leaving the option out was meant or a value was lost (an unset shell variable)."""
    if not action.option_strings or not isinstance(value, str) or isinstance(value, _NoFile):
        return ""
    if value.strip(" \t\r\n,"):
        return ""
    leave_out = "" if action.required else " or leave the option out"
    return f"{action.option_strings[-1]} is empty ({value!r} names nothing); give a value{leave_out}"


def whole_number(option: str, low: int, high: int) -> Callable[[str], int]:
    """argparse ``type`` of a whole number from ``low`` to ``high``, its error naming ``option``."""
    def convert(text: str) -> int:
        stripped = text.strip()
        digits = stripped[1:] if stripped[:1] in "+-" else stripped
        if not (digits.isascii() and digits.isdigit() and len(digits) <= len(str(high)) + 1):
            raise argparse.ArgumentTypeError(f"{option} is {text[:40]!r}; it must be a whole number from {low} to {high}")
        value = int(stripped)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{option} is {value}; it must be a whole number from {low} to {high}")
        return value

    return convert


#: Largest seed of the random configurations (numpy seeds are non-negative).
MAX_SEED = 2**32 - 1


def add_ensemble_option(parser: argparse.ArgumentParser) -> None:
    """``--ensemble [FILE]``: run on every member of the ensemble (default: the built-in one)."""
    parser.add_argument("--ensemble", nargs="?", const=BUILT_IN, default=None, metavar="FILE",
                        help="also run on every member of a calibration ensemble (default file: the built-in one) "
                             "and report min/median/max")


def _add_evaluate(sub: Any, func: Command) -> None:
    ev = sub.add_parser("evaluate", help="indicators of one configuration at one slope angle")
    ev.add_argument("--q", required=True, help="joint angles RE,RS,FS,FE in degrees, or NAME=DEG pairs (with --robot)")
    ev.add_argument("--angle", required=True, type=number("--angle"), help="obstacle angle, degrees")
    ev.add_argument("--speed", type=number("--speed"), help="approach speed, m/s (default: the platform's)")
    ev.add_argument("--platform", help="platform TOML file (default: the built-in thesis platform)")
    ev.add_argument("--json", action="store_true", help="print one JSON object")
    add_robot_options(ev)
    add_ensemble_option(ev)
    ev.set_defaults(func=func)


def _add_urdf(sub: Any, func: Command) -> None:
    ur = sub.add_parser("urdf", help="write the platform as a 3-D URDF")
    ur.add_argument("--output", required=True, help="URDF file to write (- for standard output)")
    ur.add_argument("--platform", help="platform TOML file")
    add_thesis_robot_option(ur, "urdf", "writes the planar platform file as a URDF, and robot {robot} is a card whose "
                                        "URDF is its own (beside its card.toml)")
    ur.set_defaults(func=func)


def _add_optimise(sub: Any, func: Command) -> None:
    op = sub.add_parser("optimise", help="maximise or minimise an indicator over the joint angles")
    op.add_argument("--objective", required=True, choices=("max", "min"))
    op.add_argument("--angle", required=True, type=number("--angle"), help="obstacle angle, degrees")
    op.add_argument("--indicator", default="Ta", choices=OPTIMISED_INDICATORS)
    op.add_argument("--starts", type=int, help="number of deterministic starts of a multistart (default: none, "
                                                 "the best points of a joint grid polished, in 3-D (--robot, --yaw, "
                                                 "--side, --passive, --locked or --asymmetric) of a screen of the "
                                                 "joint space, with a 16-start multistart where none verifies)")
    op.add_argument("--platform", help="platform TOML file")
    op.add_argument("--json", action="store_true", help="print one JSON object")
    add_robot_options(op, optimise=True)
    add_ensemble_option(op)
    op.set_defaults(func=func)


def _add_table(sub: Any) -> None:
    check = sub.add_parser("check-published", help="T_a of Table 5.1's published configurations beside the table")
    check.add_argument("--platform", help="platform TOML file (default: the built-in calibrated platform)")
    check.add_argument("--output", help="also write the Markdown table to this file")
    add_thesis_robot_option(check, "check-published")
    check.set_defaults(func=run_in("table_5_1", "_cmd_check"))
    cmd = sub.add_parser("table-5-1", help="regenerate Table 5.1 of the thesis into a results folder")
    cmd.add_argument("--output", default="results", help="folder to write into (default: results)")
    cmd.add_argument("--platform", help="platform TOML file (default: the built-in calibrated platform)")
    cmd.add_argument("--ensemble", nargs="?", const=BUILT_IN, default=None, metavar="FILE",
                     help="also report the spread over a calibration ensemble (default file: the built-in one)")
    add_thesis_robot_option(cmd, "table-5-1")
    cmd.set_defaults(func=run_in("table_5_1", "_cmd_table"))


def _add_calibrate(sub: Any) -> None:
    cmd = sub.add_parser("calibrate", help="calibrate the thesis platform's unpublished parameters on its published data")
    cmd.add_argument("--base", help="platform TOML with the estimates (default: the built-in estimates)")
    cmd.add_argument("--output", default="results", help="folder for calibration.md/.csv (default: results)")
    cmd.add_argument("--write-platform", help="where to write the calibrated TOML (default: OUTPUT/calibrated_platform.toml)")
    cmd.add_argument("--write-ensemble", help="where to write the ensemble CSV (default: beside the platform file)")
    cmd.add_argument("--workers", type=int, help="worker processes for the fits (default: one per core)")
    cmd.add_argument("--ensemble-size", type=int, help="ensemble members (default 50)")
    add_thesis_robot_option(cmd, "calibrate")
    cmd.set_defaults(func=run_in("calibration_study", "_cmd_calibrate"))


def _add_sweep(sub: Any) -> None:
    sw = sub.add_parser("sweep", help="optimise over a grid of obstacle angles and link lengths")
    sw.add_argument("--angles", required=True, help="obstacle angles, degrees: START:STOP:COUNT or one value")
    sw.add_argument("--upper-link", help="upper link lengths, m: START:STOP:COUNT or one value "
                                         "(default: the platform's own)")
    sw.add_argument("--lower-link", help="lower link lengths, m: START:STOP:COUNT or one value "
                                         "(default: the platform's own)")
    sw.add_argument("--objective", default="max", choices=tuple(OBJECTIVE_CHOICES), help="default max")
    sw.add_argument("--indicator", default="Ta", choices=OPTIMISED_INDICATORS)
    sw.add_argument("--starts", type=int, help="deterministic starts of a multistart per optimisation (default: none, "
                                                  "each point the grid search; 16 in 3-D: --robot, --yaws, --side, "
                                                  "--passive or --locked)")
    sw.add_argument("--backend", default="processes", choices=BACKENDS, help="default processes")
    sw.add_argument("--workers", type=int,
                    help="workers of the processes or local dask backend (default: one per core)")
    sw.add_argument("--scheduler", help="Dask scheduler address host:port (dask backend; default: a local cluster)")
    sw.add_argument("--platform", help="platform TOML file (default: the built-in thesis platform)")
    sw.add_argument("--output", required=True, help="directory of sweep.csv and the figures")
    sw.add_argument("--no-plots", action="store_true", help="do not draw the figures")
    sw.add_argument("--repair", action="store_true",
                    help="drop bad rows of a resumed table and optimise their grid points again")
    sw.add_argument("--robot", help="robot card TOML or built-in name: a 3-D sweep over --angles and --yaws")
    sw.add_argument("--yaws", help="slope yaws, degrees: START:STOP:COUNT or one value (3-D; default 0)")
    sw.add_argument("--side", choices=("both", "left", "right"), default="both", help="slope side (3-D)")
    sw.add_argument("--passive", help="joints free at impact, comma-separated (3-D)")
    sw.add_argument("--locked", help="joints locked at impact, comma-separated (3-D)")
    sw.add_argument("--param", action="append", metavar="NAME=START:STOP:COUNT",
                    help="a design parameter of the card's [parameters] over a range, in its unit (3-D; repeat "
                         "for several: the grid is their product)")
    sw.set_defaults(func=run_in("cli.sweep_command", "_cmd_sweep"))


def _add_design(sub: Any) -> None:
    de = sub.add_parser("design", help="best link lengths (with the joint angles) for obstacle angles")
    de.add_argument("--angles", required=True, help="obstacle angles, degrees: START:STOP:COUNT or one value")
    de.add_argument("--robust", default="worst", choices=("worst", "mean"),
                    help="how several angles combine: least favourable angle or mean (default worst)")
    de.add_argument("--objective", default="max", choices=("max", "min"), help="default max")
    de.add_argument("--indicator", default="Ta", choices=OPTIMISED_INDICATORS)
    de.add_argument("--upper-bounds", help="MIN:MAX of the upper link, m (default 0.057:0.109)")
    de.add_argument("--lower-bounds", help="MIN:MAX of the lower link, m (default 0.057:0.150)")
    de.add_argument("--starts", type=int, help="deterministic starts of a multistart per optimisation (default: "
                    "none, the grid search; 16 in 3-D)")
    de.add_argument("--grid", type=int, help="grid points per length axis, several angles (default 5); per design "
                                             "parameter in 3-D (default 3)")
    de.add_argument("--platform", help="platform TOML file (default: the built-in thesis platform)")
    de.add_argument("--output", help="directory for design.md and design.csv")
    de.add_argument("--json", action="store_true", help="print one JSON object")
    de.add_argument("--ensemble", nargs="?", const=BUILT_IN, default=None, metavar="FILE",
                    help="also evaluate the design on every member of a calibration ensemble (default file: the "
                         "built-in one): does the improvement exceed the calibration's spread?")
    de.add_argument("--robot", help="robot card TOML or built-in name: design its [parameters] in 3-D")
    de.add_argument("--param", action="append", metavar="NAME=MIN:MAX",
                    help="a design parameter of the card searched within MIN:MAX, in its unit (3-D; repeat for several)")
    de.add_argument("--yaws", help="slope yaws, degrees: START:STOP:COUNT or one value (3-D; default 0)")
    de.add_argument("--side", choices=("both", "left", "right"), default="both", help="slope side (3-D)")
    de.add_argument("--passive", help="joints free at impact, comma-separated (3-D)")
    de.add_argument("--locked", help="joints locked at impact, comma-separated (3-D)")
    de.set_defaults(func=run_in("design_study", "_cmd_design"))


def _add_benchmark(sub: Any) -> None:
    bp = sub.add_parser("benchmark", help="time the toolkit against a scipy/Pinocchio baseline and the limit")
    bp.add_argument("--output", default="results", help="folder for benchmark.md and benchmark.csv (default results/)")
    bp.add_argument("--quick", action="store_true", help="small sizes, for a smoke test")
    bp.add_argument("--robot", help="robot card TOML or built-in name of the 3-D rows (section 5; default the thesis "
                                    "platform, the only one with a planar model beside it)")
    bp.set_defaults(func=run_in("benchmark", "_cmd_benchmark"))


def _add_robot3d(sub: Any) -> None:
    st = sub.add_parser("robot3d", help="3-D studies: the thesis differential locked and unlocked, a rover")
    st.add_argument("--output", default="results/robot3d", help="folder of the results (default results/robot3d)")
    st.add_argument("--quick", action="store_true", help="fewer terrains and cases, for a smoke test")
    refuse_robot_option(st, "robot3d", "it is the fixed study of the thesis platform's differential beside the "
                                       "rocker-bogie rover")
    st.set_defaults(func=run_in("robot3d_study", "_cmd_robot3d"))
    tc = sub.add_parser("thesis-card", help="write the thesis platform's 3-D URDF and robot card")
    tc.add_argument("--output", required=True, help="folder for robot.urdf and card.toml")
    tc.add_argument("--platform", help="platform TOML file (default: the built-in calibrated platform)")
    add_thesis_robot_option(tc, "thesis-card", "builds the thesis platform's card from its planar platform file, "
                                               "and robot {robot} has a card of its own")
    tc.set_defaults(func=run_in("robot3d_study", "_cmd_thesis_card"))


def _add_schedule_study(sub: Any) -> None:
    sc = sub.add_parser("schedule-study", help="fixed, lookup, online and impact-ahead servo set-point schedules "
                        "during the climb")
    sc.add_argument("--output", default="results/scheduling", help="folder of the results (default results/scheduling)")
    sc.add_argument("--objective", default="all", help="ta, climb or all (default; climb on driven runs only)")
    sc.add_argument("--drive", default="all", help="coast, thesis or all (default)")
    sc.add_argument("--robot", help="thesis_platform (default: the planar study) or a robot card resting on its "
                                    "wheels (rocker_bogie: its locked joints scheduled in the 3-D simulation, coasting; "
                                    "default output results/scheduling_<robot>); upkie is refused (no balance "
                                    "controller: it cannot climb)")
    sc.add_argument("--schedule", default="all", help="with a robot card: fixed, lookup, online or all (default); "
                                                      "impact-ahead is the planar model's")
    sc.set_defaults(func=run_in("schedule_study", "_cmd_schedule_study"))


def _add_simulate(sub: Any) -> None:
    sim = sub.add_parser("simulate", help="simulate one climb in MuJoCo and compare it with the indicators")
    sim.add_argument("--q", required=True,
                     help="joint angles RE,RS,FS,FE in degrees, or NAME=DEG pairs or 'default' (with --robot)")
    sim.add_argument("--angle", type=number("--angle"),
                     help="slope angle, degrees (required; with --terrain: its first slope's, left out for step and arc)")
    sim.add_argument("--terrain", default="slope", choices=("slope", "plateau", "arc", "step", "two-slopes"),
                     help="terrain profile (default slope: the single slope); its sizes with --terrain-param "
                          "(planar platform only)")
    sim.add_argument("--terrain-param", action="append", default=[], metavar="NAME=VALUE",
                     help="a size of the terrain: plateau height_m; arc radius_m, end_angle_deg; step height_m "
                          "(below the wheel radius); two-slopes length_m, second_angle_deg (repeatable)")
    sim.add_argument("--speed", type=number("--speed"),
                     help="approach speed of a coasting climb, m/s (default: the platform's)")
    sim.add_argument("--drive", choices=("coast", "thesis"),
                     help="coast: drive disengaged at the approach speed (default); thesis: the 5.4 protocol "
                          "(planar platform only)")
    sim.add_argument("--protocol", choices=("thesis", "until-stall", "steepest"),
                     help="a driven climb: thesis, the 5.4 protocol as published (2.2 s of drive, then stop); "
                          "until-stall, the drive held until the robot stalls, slips back or reaches the top of the "
                          "slope (protocol.slope_length_m): the highest point reached; steepest, the steepest slope "
                          "up to --angle climbed to the top until stall, by bisection on the angle (planar platform "
                          "only; --speed sets the speed command)")
    sim.add_argument("--joints", default="rigid", choices=("rigid", "servo"), help="default rigid")
    sim.add_argument("--contact", default="stiff", choices=("stiff", "tyre"),
                     help="stiff: the 2 ms contact standing for the impact model's rigid one, the model's own check "
                          "(default); tyre: the compliant tyre of the thesis's conditions, an 11 ms contact with a "
                          "slight rebound (tyre.* of the simulation parameters; planar platform only)")
    sim.add_argument("--slope-friction", type=number("--slope-friction"),
                     help="friction coefficient of the slope (default: the simulation parameters')")
    sim.add_argument("--timestep", type=number("--timestep"), help="integrator timestep, s (default: the parameters')")
    sim.add_argument("--platform", help="platform TOML file (default: the built-in thesis platform)")
    sim.add_argument("--sim-params", help="simulation parameters TOML file (default: the built-in ones)")
    sim.add_argument("--json", action="store_true", help="print one JSON object")
    sim.add_argument("--output", help="folder for climb.csv, climb.json and climb.png")
    sim.add_argument("--animate", help="write an animation of the climb, FILE.gif or FILE.mp4")
    sim.add_argument("--renderer", default="auto", choices=("auto", "mujoco", "matplotlib"),
                     help="animation renderer (default auto: MuJoCo where OpenGL works, else matplotlib)")
    add_robot_options(sim)
    sim.set_defaults(func=run_in("simulate", "_cmd_simulate"))

    mj = sub.add_parser("mjcf", help="write the platform as MJCF for MuJoCo")
    mj.add_argument("--output", required=True, help="MJCF file to write")
    mj.add_argument("--q", help="joint angles RE,RS,FS,FE in degrees (default neutral), or NAME=DEG pairs "
                                "(with --robot: default the card's defaults)")
    mj.add_argument("--angle", type=number("--angle"),
                    help="slope angle, degrees (default 30; with --terrain its first slope's, left out for step and arc)")
    mj.add_argument("--terrain", default="slope", choices=("slope", "plateau", "arc", "step", "two-slopes"),
                    help="terrain profile, as simulate's (planar platform only)")
    mj.add_argument("--terrain-param", action="append", default=[], metavar="NAME=VALUE",
                    help="a size of the terrain, as simulate's (repeatable)")
    mj.add_argument("--joints", default="rigid", choices=("rigid", "servo"), help="default rigid, as simulate's")
    mj.add_argument("--drive", choices=("coast", "thesis"),
                    help="default coast, as simulate's (planar platform; a card coasts); thesis: the gearmotors, the "
                         "slope drive.start_distance_m ahead as simulate --drive thesis puts it")
    mj.add_argument("--contact", default="stiff", choices=("stiff", "tyre"),
                    help="stiff (default) or the compliant tyre, as simulate's --contact (planar platform only)")
    mj.add_argument("--platform", help="platform TOML file")
    mj.add_argument("--sim-params", help="simulation parameters TOML file")
    add_robot_options(mj)
    mj.set_defaults(func=run_in("simulate", "_cmd_mjcf"))


def _add_validate(sub: Any) -> None:
    from admissible_energy.studies.validation import GRID_NAMES, PARTS

    va = sub.add_parser("validate", help="simulate climbs in MuJoCo and test the indicators against them")
    va.add_argument("--grid", choices=GRID_NAMES, help="study size (default full)")
    va.add_argument("--parts", help=f"comma-separated parts (default {','.join(PARTS)})")
    va.add_argument("--robot", help="robot cards or built-in names, comma-separated, or all: the impact check of "
                                    "each in 3-D (default output results/robot3d) instead of the planar study")
    # No defaults here: the full study fills them in, and --like-for-like refuses what it would ignore.
    va.add_argument("--seed", type=whole_number("--seed", 0, MAX_SEED),
                    help=f"seed of the random configurations, 0 to {MAX_SEED} (default 20240601)")
    va.add_argument("--backend", choices=BACKENDS, help="default processes")
    va.add_argument("--workers", type=int, help="workers (default: one per core)")
    va.add_argument("--scheduler", help="Dask scheduler address (dask backend)")
    va.add_argument("--platform", help="platform TOML file (default: the built-in thesis platform)")
    va.add_argument("--sim-params", help="simulation parameters TOML file (default: the built-in ones)")
    va.add_argument("--output", help="folder of the study (default results/validation; with --robot results/robot3d)")
    va.add_argument("--no-report", action="store_true", help="simulate only; no report or figures")
    va.add_argument("--no-plots", action="store_true", help="write the report and tables without the figures")
    va.add_argument("--repair", action="store_true",
                    help="drop bad rows of a resumed table and simulate their climbs again")
    va.add_argument("--like-for-like", action="store_true",
                    help="the thesis's nine cases measured as the thesis measured them, with its stated error "
                         "sources drawn --draws times (like_for_like.md; the cached climbs in like_for_like_raw/)")
    va.add_argument("--draws", type=whole_number("--draws", 2, 10000),
                    help="noise draws of --like-for-like, 2 to 10000 (default 200)")
    va.add_argument("--pictures", action="store_true",
                    help="snapshot strips, driven time series, contact timelines, energy waterfalls and the friction "
                         "sensitivity of the thesis's configurations (pictures_*.png)")
    va.set_defaults(func=run_in("validation", "_cmd_validate"))

    vc = sub.add_parser("validate-climb", help="simulate driven climbs and test the climb indicator against them")
    vc.add_argument("--configurations", type=whole_number("--configurations", 1, 10_000), default=100,
                    help="Halton configurations besides Table 5.1's (default 100)")
    vc.add_argument("--held-out", type=whole_number("--held-out", 0, 10_000), default=50,
                    help="further Halton configurations, after those, as a held-out set (default 50; 0: none)")
    vc.add_argument("--workers", type=whole_number("--workers", 1, 256), default=1,
                    help="simulating processes (default 1)")
    vc.add_argument("--repair", action="store_true",
                    help="drop bad rows of a resumed climbs.csv and simulate their climbs again")
    vc.add_argument("--output", default="results/validation/driven_indicator",
                    help="folder of the climbs (default results/validation/driven_indicator; the report is "
                         "written one folder up)")
    add_thesis_robot_option(vc, "validate-climb", "tests the planar climb indicator U_climb (the thesis platform's "
                                                  "gearmotors and wheel-pair loads), and robot {robot} has no planar "
                                                  "model")
    vc.set_defaults(func=run_in("validation.driven_indicator", "_cmd_validate_climb"))
