"""``simulate --robot`` and ``mjcf --robot``: a robot card's climb in MuJoCo, and the MJCF it runs.

With ``--robot CARD.toml`` (or a built-in name), or any 3-D option (``--yaw``, ``--side``,
``--passive``, ``--locked``, joints by name that differ left and right), ``admissible
simulate`` simulates one coasting climb of the card's robot
(:func:`dynamics.simulation.card_climb.simulate_card_climb`) and prints what it measured
beside the 3-D model's indicators for the same robot and terrain; ``admissible mjcf``
writes the card's MJCF (:mod:`dynamics.simulation.card_mjcf`) with a keyframe at the
contact pose. The planar simulation stays what a symmetric case of the thesis platform
runs (:mod:`studies.simulate`).

The simulation parameters are the card's (:func:`dynamics.simulation.parameters.card_parameters_path`)
or ``--sim-params`` (a card's file, or a platform's, whose contact, integrator and
protocol numbers it takes). The thesis's speed-controlled drive (``--drive thesis``) and
the side-view animation (``--animate``) belong to the planar platform; with a card they
are bad input, one line naming the option. ``--output DIR`` writes ``climb.csv`` (time
series), ``climb.json`` (the summary) and ``climb.png``; destinations are checked before
the climb, and the folders made for them are removed again if it fails.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from admissible_energy.dynamics.errors import InputError, RunError

from admissible_energy.studies.infra.atomic import new_folders, output_file, output_folder, remove_empty

from .climb_files import energy_figure, finish_figure, write_climb_files, write_mjcf

#: A card result's status when the run stopped after the impact window (:mod:`dynamics.simulation.card_climb`).
IMPACT_ONLY = "impact-only"

if TYPE_CHECKING:
    from admissible_energy.dynamics.simulation.card_result import CardClimbResult
    from admissible_energy.dynamics.simulation.card_robot import CardSimRobot
    from admissible_energy.dynamics.simulation.parameters import SimulationParameters


def _refuse_planar_options(args: argparse.Namespace) -> None:
    if args.drive not in (None, "coast"):
        raise InputError(f"--drive {args.drive} is the thesis platform's speed-controlled protocol (thesis 5.4) of the "
                         "planar simulation; a robot card's climb coasts: leave --drive out or give coast")
    if getattr(args, "animate", None) is not None:
        raise InputError("--animate draws the planar platform's climb; with a robot card write --output DIR "
                         "(climb.csv, climb.json, climb.png) or view the MJCF of admissible mjcf --robot")


def card_parameters(args: argparse.Namespace) -> "SimulationParameters":
    """The simulation parameters of ``--robot`` (or ``--sim-params``), with ``--timestep``."""
    from admissible_energy.dynamics.simulation.parameters import load_card_parameters

    params = load_card_parameters(args.robot or None, args.sim_params)
    timestep = getattr(args, "timestep", None)
    if timestep is not None:
        lo, hi = params.ranges["integrator.timestep_s"]
        if not lo <= timestep <= hi:
            raise InputError(f"--timestep is {timestep:g}; it must lie in [{lo:g}, {hi:g}] s")
        params = params.replace(integrator__timestep_s=timestep)
    return params


def _setup(args: argparse.Namespace) -> tuple[Any, ...]:
    """Card, terrain, joints, speed, simulation parameters and the card's warnings of a command line."""
    from .cli import check_speed
    from admissible_energy.studies.cli.robot_commands import card_warnings, load_robot, parse_q, terrain_of

    _refuse_planar_options(args)
    friction = getattr(args, "slope_friction", None)
    if friction is not None and not 0.0 <= friction <= 5.0:
        raise InputError(f"slope friction is {friction!r}; it must lie in [0, 5] (--slope-friction)")
    card = load_robot(args)
    terrain = terrain_of(args)
    joints = parse_q(args.q or "default", card)
    speed = check_speed(getattr(args, "speed", None))
    params = card_parameters(args)
    return card, terrain, joints, speed, params, card_warnings(card)


def simulate_3d(args: argparse.Namespace) -> int:
    """``admissible simulate`` of a robot card."""
    from admissible_energy.dynamics.simulation.card_climb import simulate_card_climb

    card, terrain, joints, speed, params, warnings = _setup(args)
    created = new_folders(args.output) if args.output is not None else []
    try:
        if args.output is not None:
            output_folder(args.output)
        result = simulate_card_climb(card, params, terrain, joints, speed, args.joints,
                                     slope_friction=args.slope_friction, keep_recording=args.output is not None)
    except BaseException:
        remove_empty(created)
        raise
    summary = result.summary() | {"balanced": card.balanced, "warnings": warnings}
    notes = []
    if args.output is not None:
        from admissible_energy.dynamics.simulation.card_climb import coasting_card
        from admissible_energy.dynamics.simulation.card_robot import build_card_robot

        robot = build_card_robot(coasting_card(card), params, result.scene)
        notes = write_outputs(robot, result, Path(args.output))
    print(json.dumps(summary) if args.json else summary_text(summary))
    for note in notes:
        sys.stderr.write(note + "\n") if args.json else print(note)
    if result.status == "unfinished":
        raise RunError(f"the climb had not passed its highest point after {params['protocol.max_time_s']:g} s of "
                       f"simulated time (protocol.max_time_s; its centre of mass had risen "
                       f"{result.height_gain_m:.3g} m); its results are incomplete: give a longer protocol.max_time_s "
                       "in a --sim-params file, or a lower --speed")
    return 0


def summary_text(s: dict[str, Any]) -> str:
    """The human-readable summary of a card's climb."""
    p = s["prediction"]
    # Rounded to a millionth of a degree, so that a settled joint at rest reads 0.
    joints = " ".join(f"{n}={round(v, 6) + 0.0:.4g}" for n, v in s["joints_deg"].items())
    side = "" if s["side"] == "both" else f", {s['side']} side only"
    passive = ", ".join(n for n, r in s["roles"].items() if r == "passive") or "none"
    lines = [
        f"robot       {s['robot']} (3-D), {s['joint_model']} joints, passive: {passive} ({s['status']})",
        f"terrain     slope {s['angle_deg']:g} deg, yaw {s['yaw_deg']:g} deg{side}; first contact "
        f"{', '.join(p['touching'])}, {p['speed_m_s']:.4g} m/s at impact",
        f"joints      {joints}",
        f"impact      t = {s['t_impact_s'] * 1e3:.1f} ms, compression ends "
        f"{1e3 * (s['t_compression_end_s'] - s['t_impact_s']):.1f} ms later",
        f"energy (J)  simulated: T_before {s['T_before_J']:.4f}  T_after {s['T_after_J']:.4f}  "
        f"after impact (gravity-corrected) {s['E_after_J']:.4f}  after the contact transient {s['E_settled_J']:.4f}",
        f"            3-D model (spins free): T {p['T_J']:.4f}  T_a {p['Ta_J']:.4f}  T_a-COM {p['Ta_com_J']:.4f}  "
        f"T_a-ul {p['Ta_ul_J']:.4f}; error of the simulated energy against T_a {100 * s['error']:+.2f} %",
        f"climb       height gain {s['height_gain_m'] * 1e3:.2f} mm, U_g {s['U_g_J']:.4f} J"
        + (" (at the end of the impact window, not a climb's top)" if s["status"] == IMPACT_ONLY else ""),
        f"contacts    predicted active {', '.join(p['active_contacts'])}; on the slope at the end of "
        f"compression: {', '.join(s['slope_wheels']) or 'none'}",
        f"other       parts touching the terrain: {', '.join(s['other_contacts']) or 'none'}; "
        f"energy closure {s['energy_closure_J']:.2e} J; {s['steps']} steps in {s['wall_s']:.3f} s",
    ]
    if s["status"] == IMPACT_ONLY:
        lines.append("ending      the run stopped after the impact window: " + (
            "the robot is balanced ([approach] balanced) and the simulation has no balance controller to hold it up "
            "after the impact" if s.get("balanced") else "until impact"))
    return "\n".join(lines)


def write_outputs(robot: "CardSimRobot", result: "CardClimbResult", folder: Path) -> list[str]:
    """``climb.csv``, ``climb.json`` and ``climb.png`` into ``folder``; returns what was written."""
    from admissible_energy.dynamics.simulation.card_climb import time_series

    columns = time_series(robot, result)
    return write_climb_files(folder, columns, result.summary(), lambda tmp: _figure(columns, result, tmp))


def _figure(columns: dict[str, np.ndarray], result: "CardClimbResult", path: Path) -> None:
    t = columns["t_s"]
    fig, axes = energy_figure(columns, columns["E_J"], result.Ta_J, " (3-D model)", 3, 8)
    for name, values in columns.items():
        if name.startswith("N_") and np.max(values, initial=0.0) > 0.0:
            axes[2].plot(t, values, label=name[2:-2].replace("_ground", " on ground").replace("_slope", " on slope"),
                         lw=1)
    axes[2].set_ylabel("normal force per wheel (N)")
    axes[2].set_xlabel("time (s)")
    axes[2].legend(fontsize=7, loc="best", ncol=2)
    finish_figure(fig, axes, path, result.t_impact_s, result.t_compression_end_s,
                  f"{result.robot}\ncoasting climb, {result.joint_model} joints, {result.terrain.describe()}: "
                  "impact (dashed), end of compression (dotted)", 8)


def mjcf_3d(args: argparse.Namespace) -> int:
    """``admissible mjcf`` of a robot card."""
    from admissible_energy.dynamics.robot.indicators3d import evaluate3d
    from admissible_energy.dynamics.simulation.card_climb import coasting_card
    from admissible_energy.dynamics.simulation.card_mjcf import CardScene
    from admissible_energy.dynamics.simulation.card_robot import card_mjcf_with_keyframe

    card, terrain, joints, _, params, _ = _setup(args)
    card = coasting_card(card)
    pose = evaluate3d(card, terrain, joints).pose  # a configuration without a contact pose is bad input
    output_file(args.output)
    offset = pose.slope_offset_m + params["protocol.coast_gap_m"] * float(terrain.normal[0])
    scene = CardScene(tuple(float(c) for c in pose.config), terrain, offset, args.joints)
    return write_mjcf(args.output, card_mjcf_with_keyframe(card, params, scene))


__all__ = ["card_parameters", "mjcf_3d", "simulate_3d", "summary_text", "write_outputs"]
