"""The ``simulate`` and ``mjcf`` subcommands: one climb in MuJoCo, and the MJCF it runs.

``admissible simulate --q RE,RS,FS,FE --angle DEG [--speed] [--drive coast|thesis]
[--protocol thesis|until-stall|steepest] [--joints rigid|servo] [--contact stiff|tyre]
[--json] [--output DIR]
[--animate FILE]`` simulates one climb (:func:`dynamics.simulation.climb.simulate_climb`)
and prints what it measured beside the toolkit's prediction for the same state.
``--protocol`` drives the wheels: ``thesis`` is the 5.4 protocol as published (the same
as ``--drive thesis``), ``until-stall`` holds the speed command until the robot stalls,
slips back or reaches the top of the slope, and ``steepest`` finds the steepest slope up
to ``--angle`` that ``until-stall`` climbs to the top, by bisection on the angle
(:func:`dynamics.simulation.ability.steepest_slope`; no ``--output`` or ``--animate``).
``--contact tyre`` puts the compliant tyre of the thesis's conditions (an 11 ms contact)
in place of the stiff contact that stands for the impact model's rigid one. ``--output DIR`` writes ``climb.csv`` (the
time series, :mod:`dynamics.simulation.series`), ``climb.json`` (the summary) and
``climb.png`` (centre-of-mass height, energies and contact normal forces against time,
impact marked); ``--animate`` writes a side-view GIF or MP4 (:mod:`studies.animation`).

``--terrain plateau|arc|step|two-slopes`` with ``--terrain-param NAME=VALUE`` climbs a terrain
profile (:mod:`dynamics.terrain_profile`) instead of the single slope, ``--angle`` its first
slope's angle (left out for a step or an arc, whose sizes set the first contact's).

``admissible mjcf --output FILE [--q] [--angle] [--joints] [--drive] [--contact] [--terrain]`` writes the
MJCF of a platform and scene, with a keyframe at the contact pose, for MuJoCo's viewer or
any MuJoCo program: the model ``simulate`` runs with the same options and defaults (rigid
joints, coasting, the stiff contact), the slope where ``simulate`` puts it.

With ``--robot`` or a 3-D option (``--yaw``, ``--side``, ``--passive``, ``--locked``),
both run a robot card in 3-D instead (:mod:`studies.robot_simulate`).

Every destination (``--output``, ``--animate``) is checked before the simulation: an
empty one, or one that cannot be created or written, is bad input (exit code 2), and its
folder is created as other commands create theirs (``mjcf --output`` too). A climb that
fails is reported in one line with exit code 1, and the folders made for its outputs are
removed again: one that diverges, and one whose impact the timestep does not resolve
(:data:`dynamics.simulation.climb.MIN_COMPRESSION_STEPS`). A climb that ran out of
simulated time (``protocol.max_time_s``) before its highest point is a failed run too,
but, as a sweep keeps the rows of its failed points, what it measured is still printed
and written, marked ``unfinished``, before the one-line error and exit code 1.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from admissible_energy.dynamics.errors import InputError, RunError

from admissible_energy.studies.infra.atomic import new_folders, output_file, output_folder, remove_empty

from .climb_files import energy_figure, finish_figure, write_climb_files, write_mjcf


def terrain_sizes(items: list[str]) -> dict[str, float]:
    """``--terrain-param NAME=VALUE`` items as sizes; one-line :class:`InputError` for a bad item."""
    sizes: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not sep or not name.strip() or not math.isfinite(value):
            raise InputError(f"--terrain-param is {item!r}; give NAME=VALUE with a finite number, e.g. height_m=0.03")
        if name.strip() in sizes:
            raise InputError(f"--terrain-param {name.strip()} is given twice")
        sizes[name.strip()] = value
    return sizes


def _load(args: argparse.Namespace):
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.dynamics.simulation.parameters import load_parameters

    from .cli import check_angle_deg, parse_q_deg

    q = [math.radians(v) for v in parse_q_deg(args.q)]
    terrain = getattr(args, "terrain", "slope")
    if args.angle is None and terrain in ("step", "arc"):
        angle = None  # the terrain's sizes set the angle of the first contact
    elif args.angle is None:
        raise InputError("--angle is required (the slope angle, degrees)")
    else:
        angle = math.radians(check_angle_deg(args.angle))
    params = load_parameters(args.sim_params)
    if getattr(args, "timestep", None) is not None:
        from admissible_energy.dynamics.simulation.parameters import RANGES

        lo, hi = RANGES["integrator.timestep_s"]
        if not lo <= args.timestep <= hi:
            raise InputError(f"--timestep is {args.timestep:g}; it must lie in [{lo:g}, {hi:g}] s")
        params = params.replace(integrator__timestep_s=args.timestep)
    if getattr(args, "contact", "stiff") == "tyre":
        from admissible_energy.dynamics.simulation.parameters import tyre_changes

        params = params.replace(**{name.replace(".", "__"): value for name, value in tyre_changes(params)})
    return load_platform(args.platform), params, q, angle


def _cmd_simulate(args: argparse.Namespace) -> int:
    from admissible_energy.dynamics.simulation.climb import simulate_climb
    from admissible_energy.dynamics.simulation.robot import build_robot

    from .animation import check_animation_path, write_animation
    from .cli import check_speed
    from admissible_energy.studies.cli.robot_commands import uses_3d
    from .robot_simulate import simulate_3d

    protocol = getattr(args, "protocol", None)
    if protocol is not None:
        _check_protocol(args)
    if args.terrain != "slope" or args.terrain_param:
        if uses_3d(args):
            raise InputError("--terrain is for the planar platform; it cannot be given with --robot or a 3-D option")
        if protocol == "steepest":
            raise InputError("--protocol steepest varies the slope angle; it cannot be given with --terrain")
    elif args.angle is None:
        raise InputError("--angle is required (the slope angle, degrees)")
    if args.contact == "tyre" and uses_3d(args):
        raise InputError("--contact tyre is for the planar platform; it cannot be given with --robot or a 3-D option")
    if uses_3d(args):
        return simulate_3d(args)
    args.drive = {None: args.drive or "coast", "thesis": "thesis", "until-stall": "until-stall"}.get(protocol, "")
    if args.drive == "thesis" and args.speed is not None:
        raise InputError(f"--speed {args.speed:g} is refused with --drive thesis: the thesis protocol (5.4) drives "
                         "the wheels itself and meets the slope at the speed it reaches, so a given speed would be "
                         "ignored; leave out --speed, or use --drive coast to set the approach speed")
    platform, params, q, angle = _load(args)
    speed = check_speed(args.speed)
    if protocol == "steepest":
        return _steepest(args, platform, params, q, angle, speed)
    # Every destination is checked (and its folder made) before the simulation and the
    # rendering, so a bad one fails at once; the folders are taken back if the climb fails.
    destinations = [args.output] if args.output is not None else []
    if args.animate is not None:
        destinations.append(Path(args.animate).parent)
    created = [folder for path in destinations for folder in new_folders(path)]
    try:
        if args.output is not None:
            output_folder(args.output)
        if args.animate is not None:
            check_animation_path(args.animate, args.renderer)
        result = simulate_climb(platform, params, q, angle, speed, args.drive, args.joints, args.slope_friction,
                                keep_recording=args.output is not None or args.animate is not None,
                                terrain=args.terrain, terrain_sizes=terrain_sizes(args.terrain_param))
    except BaseException:
        remove_empty(created)
        raise
    summary = result.summary()
    notes = []
    if args.output is not None or args.animate is not None:
        robot = build_robot(platform, params, result.scene())
        if args.output is not None:
            notes += write_outputs(robot, result, Path(args.output))
        if args.animate is not None:
            used = write_animation(robot, result, args.animate, args.renderer)
            notes.append(f"wrote {args.animate} ({used} renderer)")
    if args.json:
        print(json.dumps(summary))
    else:
        print(summary_text(summary))
    for note in notes:
        sys.stderr.write(note + "\n") if args.json else print(note)
    if result.status == "unfinished":
        raise RunError(unfinished_message(result, params))
    return 0


def _check_protocol(args: argparse.Namespace) -> None:
    """Raise :class:`InputError` for a ``--protocol`` that the other options contradict."""
    from admissible_energy.dynamics.errors import InputError

    from admissible_energy.studies.cli.robot_commands import uses_3d

    if args.drive == "coast":
        raise InputError(f"--protocol {args.protocol} drives the wheels; it cannot be given with --drive coast")
    if uses_3d(args):
        raise InputError("--protocol is for the planar platform; it cannot be given with --robot or a 3-D option")
    if args.protocol == "steepest" and (args.output is not None or args.animate is not None):
        raise InputError("--protocol steepest runs many climbs; --output and --animate are for one climb")


def _steepest(args: argparse.Namespace, platform, params, q, angle: float, speed: float | None) -> int:
    """The steepest slope up to ``angle`` climbed to the top, printed as text or JSON."""
    from admissible_energy.dynamics.simulation.ability import LOWEST_DEG, steepest_slope

    highest = max(angle, math.radians(LOWEST_DEG + 1.0))
    result = steepest_slope(platform, params, q, highest, speed, args.joints, args.slope_friction)
    if args.json:
        print(json.dumps(result.summary()))
        return 0
    q_text = ", ".join(f"{v:g}" for v in result.q_deg)
    if result.steepest_deg is None:
        found = f"not even {result.failed_deg:g} deg is climbed to the top"
    elif result.failed_deg is None:
        found = f"every slope up to {result.steepest_deg:g} deg is climbed to the top (the highest tried)"
    else:
        found = (f"steepest slope climbed to the top {result.steepest_deg:.2f} deg (not at {result.failed_deg:.2f} "
                 f"deg; resolution {result.tolerance_deg:g} deg)")
    lines = [f"steepest    q = [{q_text}] deg, drive held until stall: {found}"]
    lines += [f"  {a:7.3f} deg  {o:<13} U_g {u:8.4f} J  T_a {t:.4f} J" for a, o, u, t in result.climbs]
    print("\n".join(lines))
    return 0


def unfinished_message(result, params) -> str:
    """The one-line error of a climb that ran out of simulated time before its end."""
    end = {"coast": "passed its highest point", "thesis": "come to rest after the drive stopped"}.get(
        result.drive, "stalled, slipped back or reached the top of the slope")
    faster = ", or a lower --speed" if result.drive == "coast" else ""
    return (f"the climb had not {end} after {params['protocol.max_time_s']:g} s of simulated time "
            f"(protocol.max_time_s; its centre of mass had risen {result.height_gain_m:.3g} m); its results are "
            f"incomplete: give a longer protocol.max_time_s in a --sim-params file{faster}")


def summary_text(s: dict) -> str:
    """The human-readable summary of a climb."""
    p = s["prediction"]
    q = ", ".join(f"{v:g}" for v in s["q_deg"])
    lines = [
        f"climb       q = [{q}] deg, slope {s['angle_deg']:g} deg, {s['drive']} drive, {s['joints']} joints, "
        f"{s['speed_m_s']:.4g} m/s at impact ({s['status'] if s['status'] != 'ok' else 'ok; ' + s['outcome']})",
        f"impact      t = {s['t_impact_s'] * 1e3:.1f} ms, compression ends {1e3 * (s['t_compression_end_s'] - s['t_impact_s']):.1f} ms later",
        f"energy (J)  simulated: T_before {s['T_before_J']:.4f}  T_after {s['T_after_J']:.4f}  "
        f"after impact (gravity-corrected) {s['E_after_J']:.4f}  after the contact transient {s['E_settled_J']:.4f}",
        f"            toolkit:   T {p['T_J']:.4f}  T_a {p['Ta_J']:.4f}  T_a-COM {p['Ta_com_J']:.4f}  "
        f"T_a-ul {p['Ta_ul_J']:.4f}  T_post (spins locked) {p['T_post_locked_J']:.4f}",
        f"            matching prediction {p['matching']}: {p['matching_J']:.4f}; "
        f"error {100 * (s['E_after_J'] / p['matching_J'] - 1):+.2f} %",
        f"climb       height gain {s['height_gain_m'] * 1e3:.2f} mm, U_g {s['U_g_J']:.4f} J (start to highest point), "
        f"W_c {s['W_c_J']:.4f} J",
        f"wheel work  W_f after compression {s['W_f_J']:.4f} J (U_g - W_f {s['U_g_J'] - s['W_f_J']:.4f} J, eq. 4.14); "
        f"W_f over the whole run {s['W_f_run_J']:.4f} J (U_g - W_f {s['U_g_J'] - s['W_f_run_J']:.4f} J, thesis 5.4)",
        f"contacts    predicted active {', '.join(p['active_contacts'])}; opened at impact: "
        f"{', '.join(s['contacts_separated']) or 'none'}",
        f"landings    {len(s['second_impacts'])}" + "".join(
            f"; {x['wheel']} on {x['surface']} at {x['t_s'] * 1e3:.0f} ms loses {x['energy_lost_J']:.4f} J"
            for x in s["second_impacts"][:4]),
        f"other       parts touching the terrain: {', '.join(s['other_contacts']) or 'none'}; "
        f"energy closure {s['energy_closure_J']:.2e} J; {s['steps']} steps in {s['wall_s']:.3f} s",
    ]
    if "terrain" in s:  # a terrain profile: the "slope" above is the plane of its first contact
        sizes = ", ".join(f"{k}={v:g}" for k, v in s["terrain"]["sizes"].items())
        lines.insert(1, f"terrain     {s['terrain']['kind']} ({sizes}); impact on the plane of the first contact "
                        f"({s['angle_deg']:.4g} deg)")
    return "\n".join(lines)


def write_outputs(robot, result, folder: Path) -> list[str]:
    """``climb.csv``, ``climb.json`` and ``climb.png`` into ``folder``; returns what was written."""
    from admissible_energy.dynamics.simulation.series import time_series

    columns = time_series(robot, result)
    return write_climb_files(folder, columns, result.summary(), lambda tmp: _figure(columns, result, tmp))


def _figure(columns: dict, result, path: Path) -> None:
    t = columns["t_s"]
    fig, axes = energy_figure(columns, columns["T_J"] + columns["U_J"], result.prediction.Ta_J, "", 4, 10,
                              None if result.drive == "coast" else columns["W_drive_J"])
    zoom = (t >= result.t_impact_s - 0.01) & (t <= result.t_impact_s + 0.04)
    for ax, mask in ((axes[2], slice(None)), (axes[3], zoom)):
        for name, values in columns.items():
            if name.startswith("N_") and "_left_" in name and np.max(values[mask], initial=0.0) > 0.0:
                label = name[2:-2].replace("_left", "").replace("_", " on ")
                ax.plot(t[mask], values[mask], label=label)
        ax.set_ylabel("normal force per wheel (N)")
        ax.legend(fontsize=8, loc="best")
    axes[3].set_title("around the impact", fontsize=9)
    axes[3].set_xlabel("time (s)")
    finish_figure(fig, axes, path, result.t_impact_s, result.t_compression_end_s,
                  f"{result.drive} climb, {result.joints} joints, {result.angle_deg:g} deg slope: impact (dashed), "
                  "end of compression (dotted)", 9)


def _cmd_mjcf(args: argparse.Namespace) -> int:
    from admissible_energy.dynamics.simulation.climb import start_offset_m
    from admissible_energy.dynamics.simulation.impact_check import slope_foot_x
    from admissible_energy.dynamics.simulation.mjcf import Scene
    from admissible_energy.dynamics.simulation.robot import mjcf_with_keyframe

    from admissible_energy.studies.cli.robot_commands import uses_3d
    from .robot_simulate import mjcf_3d

    if args.contact == "tyre" and uses_3d(args):
        raise InputError("--contact tyre is for the planar platform; it cannot be given with --robot or a 3-D option")
    profiled = args.terrain != "slope" or bool(args.terrain_param)
    if profiled and uses_3d(args):
        raise InputError("--terrain is for the planar platform; it cannot be given with --robot or a 3-D option")
    if args.angle is None and args.terrain not in ("step", "arc"):
        args.angle = 30.0
    if uses_3d(args):
        return mjcf_3d(args)
    args.q = args.q or "45,45,-45,-45"
    args.drive = args.drive or "coast"
    platform, params, q, angle = _load(args)
    from admissible_energy.dynamics.indicators import evaluate
    from admissible_energy.dynamics.simulation.terrain_scene import contact_angle, placed_profile

    sizes = terrain_sizes(args.terrain_param)
    profile = None
    if profiled:  # the terrain where simulate puts it
        angle = contact_angle(args.terrain, sizes, angle, platform.parameters["front.wheel.radius_m"])
    evaluate(platform, q, angle)  # a configuration without a contact pose is bad input
    output_file(args.output)
    foot = slope_foot_x(platform, q, angle) + start_offset_m(params, args.drive)
    if profiled:
        profile = placed_profile(args.terrain, sizes, angle, foot)
    scene = Scene(tuple(q), angle, foot, args.joints, args.drive, terrain=profile)
    return write_mjcf(args.output, mjcf_with_keyframe(platform, params, scene))
