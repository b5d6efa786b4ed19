"""The command line's indicator subcommands of the planar platform: ``evaluate`` (every
indicator of one configuration), ``optimise`` (a verified optimum over the joint angles)
and ``urdf`` (the platform's URDF); with ``--robot`` the first two hand over to the 3-D
path (:mod:`studies.cli.robot_commands`), with ``--ensemble`` to :mod:`studies.cli.ensemble_commands`."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import TYPE_CHECKING

from admissible_energy.dynamics.errors import InputError, RunError
from admissible_energy.dynamics.indicator_names import energies_of, reported

from admissible_energy.studies.cli import check_angle_deg, check_speed, parse_q_deg, write_error

if TYPE_CHECKING:
    from admissible_energy.optim.solve import OptimisationResult


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from admissible_energy.dynamics.climb_indicator import default_protocol
    from admissible_energy.dynamics.indicators import evaluate
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.optim.feasibility import check_feasibility

    from .robot_commands import evaluate_3d, uses_3d

    if uses_3d(args):
        return evaluate_3d(args)

    q_deg = parse_q_deg(args.q)
    angle = check_angle_deg(args.angle)
    speed = check_speed(args.speed)
    if getattr(args, "ensemble", None) is not None:
        return _evaluate_ensemble(args, q_deg, angle, speed)
    platform = load_platform(args.platform)
    q_rad = [math.radians(v) for v in q_deg]
    result = evaluate(platform, q_rad, math.radians(angle), speed)
    feasibility = check_feasibility(platform, q_rad, math.radians(angle))
    payload = {
        "q_deg": dict(zip(("RE", "RS", "FS", "FE"), q_deg)),
        "angle_deg": angle,
        "speed_m_s": result.speed_m_s,
        **energies_of(result),
        "climb": result.climb,
        "wheel_spins": "locked" if platform.spins_locked else "free",
        "active_contacts": list(result.active_contacts),
        "impulses_Ns": result.impulses_Ns,
        "feasible": feasibility.feasible,
        "violated_constraints": feasibility.violations,
    }
    if args.json:
        print(json_line(payload))
        return 0
    check_finite(payload)
    if not feasibility.feasible:
        worst = ", ".join(f"{name} by {amount:.3g}" for name, amount in list(feasibility.violations.items())[:3])
        write_error(f"configuration is not feasible ({len(feasibility.violations)} constraints violated: {worst}); "
                    "indicators computed anyway", 0, prefix="admissible: warning: ")
    print(f"platform   {platform.name}")
    print(f"q (deg)    RE={q_deg[0]:g} RS={q_deg[1]:g} FS={q_deg[2]:g} FE={q_deg[3]:g}")
    print(f"slope      {angle:g} deg    speed {result.speed_m_s:g} m/s    wheel spins {payload['wheel_spins']} at impact")
    print("indicator      value (J)")
    for key, label in reported():
        print(f"{label:<12} {payload[key]:>10.4f}")
    print(f"{'U_climb':<12} {payload['climb']:>10.4f}  (predicted driven climb, friction "
          f"{default_protocol(1.0).friction:g}, the thesis's protocol)")
    print("contact        impulse per wheel (N s)")
    for name, value in result.impulses_Ns.items():
        mark = "active" if name in result.active_contacts else ""
        print(f"{name:<12} {value:>10.4f}  {mark}")
    return 0


def check_finite(payload: object, where: str = "") -> None:
    """Raise :class:`RunError` naming the first non-finite number in a result payload."""
    if isinstance(payload, float) and not math.isfinite(payload):
        raise RunError(f"the result's {where or 'value'} is {payload}, not a finite number; nothing is printed")
    if isinstance(payload, dict):
        for key, value in payload.items():
            check_finite(value, f"{where}.{key}" if where else str(key))
    elif isinstance(payload, (list, tuple)):
        for i, value in enumerate(payload):
            check_finite(value, f"{where}[{i}]")


def json_line(payload: object) -> str:
    """``payload`` as one line of strict JSON (a non-finite number is a :class:`RunError`)."""
    check_finite(payload)
    return json.dumps(payload, allow_nan=False)


def _cmd_urdf(args: argparse.Namespace) -> int:
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.dynamics.urdf import urdf_text

    from admissible_energy.studies.infra.atomic import output_file, write_text

    if args.output == "-":
        sys.stdout.write(urdf_text(load_platform(args.platform)))
        return 0
    output_file(args.output)
    platform = load_platform(args.platform)
    write_text(args.output, urdf_text(platform), "--output")
    print(f"wrote {args.output}")
    return 0


def _cmd_optimise(args: argparse.Namespace) -> int:
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.optim.solve import optimise

    from admissible_energy.optim.problems import DEFAULT_STARTS, MAX_STARTS

    from .robot_commands import optimise_3d, uses_3d

    if uses_3d(args):
        return optimise_3d(args)  # without --starts: the screen of the joint space polished
    searched = args.starts is None  # planar: the grid search, not a multistart
    if args.starts is None:
        args.starts = DEFAULT_STARTS

    angle = check_angle_deg(args.angle)
    if not 1 <= args.starts <= MAX_STARTS:
        raise InputError(f"--starts is {args.starts}; it must be a whole number from 1 to {MAX_STARTS}")
    if getattr(args, "ensemble", None) is not None:
        return _optimise_ensemble(args, angle)
    platform = load_platform(args.platform)
    result = optimise(platform, args.objective, math.radians(angle), args.indicator,
                      n_starts=None if searched else args.starts)
    payload = optimisation_payload(result)
    if args.json:
        print(json_line(payload))
        return 0
    check_finite(payload)
    q = payload["q_deg"]
    print(f"{args.objective}imise {args.indicator} at {angle:g} deg on {platform.name}")
    print(f"q (deg)      RE={q['RE']:.3f} RS={q['RS']:.3f} FS={q['FS']:.3f} FE={q['FE']:.3f}")
    print(f"{args.indicator:<12} {result.value_J:.6f} J   (T_a {result.indicators.Ta:.6f} J)")
    print(f"contacts     {', '.join(result.indicators.active_contacts)}")
    print(f"status       {result.status} ({result.solver}), max violation {result.max_violation:.2e}")
    print(f"binding      {', '.join(result.binding_constraints) or 'none'}")
    if result.searched:
        print(f"solve time   {result.solve_time_s:.3f} s: {result.starts} best points of a joint grid polished, "
              f"{result.candidates} converged solves")
        return 0
    screened = result.starts - args.starts
    print(f"solve time   {result.solve_time_s:.3f} s over {result.starts} starts ({args.starts} deterministic"
          f"{f', {screened} screened from a joint grid' if screened else ''}), {result.candidates} converged solves")
    return 0


def _evaluate_ensemble(args: argparse.Namespace, q_deg: list[float], angle: float, speed: float | None) -> int:
    from admissible_energy.studies.cli.ensemble_commands import evaluate_payload, evaluate_text

    payload = evaluate_payload(args, q_deg, angle, speed)
    print(json_line(payload) if args.json else evaluate_text(payload))
    return 0


def _optimise_ensemble(args: argparse.Namespace, angle: float) -> int:
    from admissible_energy.studies.cli.ensemble_commands import optimise_payload, optimise_text

    payload = optimise_payload(args, angle)
    print(json_line(payload) if args.json else optimise_text(payload))
    return 0


def optimisation_payload(result: "OptimisationResult") -> dict:
    """JSON-ready summary of an optimisation result (angles in degrees, energies in J)."""
    return {
        "objective": result.objective,
        "indicator": result.indicator,
        "angle_deg": math.degrees(result.angle_rad),
        "q_deg": {j: math.degrees(v) for j, v in zip(("RE", "RS", "FS", "FE"), result.q_rad)},
        "value_J": result.value_J,
        "Ta": result.indicators.Ta,
        "active_contacts": list(result.indicators.active_contacts),
        "status": result.status,
        "solver": result.solver,
        "max_violation": result.max_violation,
        "binding_constraints": list(result.binding_constraints),
        "solve_time_s": result.solve_time_s,
        "starts": result.starts,
    }
