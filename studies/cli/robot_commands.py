"""``--robot``, terrain and joint options of ``evaluate`` and ``optimise``: any robot card in 3-D.

``admissible evaluate`` and ``admissible optimise`` take ``--robot CARD.toml`` (or the name
of a built-in card: ``thesis_platform``, ``rocker_bogie``, ``upkie``), the terrain (``--yaw DEG``,
``--side left|right|both``), joint roles at impact (``--passive`` and ``--locked``, e.g.
``--passive differential_left`` to unlock the thesis platform's differential) and joint
angles by name (``--q rear_left_shoulder=45,front_left_knee=10``; group names such as
``RS`` set both sides; unnamed joints keep the card's defaults; ``--q default`` keeps them
all). The thesis's four-angle form ``--q RE,RS,FS,FE`` stays valid wherever the card has
four groups.

Without ``--robot`` a case that the planar model describes exactly (the thesis
platform, an unyawed slope across both sides, left and right limbs alike, no role
changed) runs the planar model, unchanged and fast; any other case runs the thesis
platform's 3-D card.

``evaluate`` reports, as in the plane, whether the configuration is feasible and each
violated constraint with the amount it is missed by (:mod:`optim.feasibility`): JSON
``feasible`` and ``violated_constraints``; in text, a warning on stderr. What reading the
URDF replaced or left out (a mesh for its bounding box) is a warning on stderr and the
JSON ``warnings``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.indicator_names import energies_of, reported


def _names(text: str | None) -> list[str]:
    return [n.strip() for n in text.split(",") if n.strip()] if text else []


def refuse_ensemble(args: argparse.Namespace, options: str = "--robot, --yaw, --side, --passive, --locked, "
                                                            "--asymmetric, left and right apart") -> None:
    """Refuse ``--ensemble`` in 3-D, naming the robot: its members are calibrations of the
    thesis platform's planar model, and no card, the thesis platform's own included, has any."""
    if getattr(args, "ensemble", None) is not None:
        robot = getattr(args, "robot", None) or "thesis_platform"
        raise InputError(f"--ensemble holds members of the planar platform (the thesis platform's calibration); "
                         f"robot {robot!r} in 3-D has no ensemble, so it cannot be combined with the 3-D options "
                         f"({options})")


def uses_3d(args: argparse.Namespace) -> bool:
    """Whether the command runs the 3-D model (see the module docstring).

    A named ``--q`` that the planar model describes (left and right alike) is rewritten
    in the four-angle form, degrees, for the planar path.
    """
    if args.robot or args.yaw != 0.0 or args.side != "both" or args.passive or args.locked \
            or getattr(args, "asymmetric", False):
        if getattr(args, "platform", None):
            raise InputError("--platform describes the planar model; give --robot CARD.toml for the 3-D options")
        refuse_ensemble(args)
        return True
    q = getattr(args, "q", None)
    if q is None or "=" not in q:
        return False
    from admissible_energy.dynamics.robot.card import load_card

    card = load_card()
    joints = parse_q(q, card)
    if any(len({round(joints[m], 12) for m in members}) > 1 for members in card.groups.values()):
        refuse_ensemble(args)
        return True
    args.q = ",".join(repr(math.degrees(joints[members[0]])) for members in card.groups.values())
    return False


def load_robot(args: argparse.Namespace):
    """The card of ``--robot`` (a path or a built-in name) with the roles of ``--passive``/``--locked``."""
    from admissible_energy.dynamics.robot.card import load_card

    card = load_card(args.robot or None)
    roles = {n: "passive" for n in _names(args.passive)}
    for n in _names(args.locked):
        if n in roles:
            raise InputError(f"joint {n!r} is given both to --passive and --locked")
        roles[n] = "locked"
    return card.with_roles(roles) if roles else card


def parse_q(text: str, card) -> dict[str, float]:
    """``--q`` as joint values (rad, m for prismatic joints): by name, or positional over the
    card's groups, each within one turn (the joint limits are the feasibility check's)."""
    from admissible_energy.dynamics.plausibility import check_joint_value
    from admissible_energy.dynamics.robot.pose import check_joint_name, resolve_joints

    if text.strip() == "default":
        return resolve_joints(card)
    parts = [s.strip() for s in text.split(",") if s.strip()]
    if not parts:
        raise InputError("--q is empty; give NAME=DEG pairs or one angle per joint group")
    named = ["=" in p for p in parts]
    if any(named) and not all(named):
        raise InputError(f"--q {text!r} mixes named and positional values; use NAME=DEG throughout")
    if all(named):
        pairs = [p.split("=", 1) for p in parts]
    else:
        groups = list(card.groups)
        if len(parts) != len(groups):
            raise InputError(f"--q has {len(parts)} positional values; {card.name!r} takes {len(groups)} "
                             f"({','.join(groups)}) or NAME=DEG pairs")
        pairs = list(zip(groups, parts))

    values: dict[str, float] = {}
    set_by: dict[str, str] = {}
    for name, raw in pairs:
        name = name.strip()
        members = check_joint_name(card, name)
        # Two values for one joint (a name repeated, or a group and one of its joints):
        # which one was meant cannot be told.
        if name in set_by.values():
            raise InputError(f"--q names {name!r} twice; give each joint one value")
        for joint in members:
            if joint in set_by:
                raise InputError(f"--q sets joint {joint!r} twice (by {set_by[joint]!r} and {name!r}); "
                                 "give each joint one value")
            set_by[joint] = name
        try:
            value = float(raw)
        except ValueError:
            raise InputError(f"--q value for {name} is {raw!r}; it must be a number of degrees") from None
        if not math.isfinite(value):
            raise InputError(f"--q value for {name} is {raw!r}; it must be finite")
        prismatic = all(card.urdf.joints[m].kind == "prismatic" for m in members)
        # The turn in the unit given; the limits in resolve_joints, as from Python.
        check_joint_value(f"--q value for {name}", value, prismatic=prismatic, given_in="deg")
        values[name] = value if prismatic else math.radians(value)
    return resolve_joints(card, values)


def terrain_of(args: argparse.Namespace):
    """The terrain of ``--angle``, ``--yaw`` and ``--side``."""
    from admissible_energy.dynamics.robot.terrain import Terrain

    from admissible_energy.dynamics.plausibility import check_angle_deg

    if not math.isfinite(args.yaw):
        raise InputError(f"--yaw is {args.yaw:g}; it must be a finite number of degrees")
    check_angle_deg(args.angle, "--angle", step=True)
    return Terrain(math.radians(args.angle), math.radians(args.yaw), args.side)


def _deg(card, joints: dict[str, float]) -> dict[str, float]:
    return {n: v if card.urdf.joints[n].kind == "prismatic" else math.degrees(v) for n, v in joints.items()}


def indicators_payload(card, ind) -> dict:
    """JSON-ready summary of 3-D indicators (angles in degrees, energies in J)."""
    return {
        "robot": card.name, "model": "3-D",
        "angle_deg": math.degrees(ind.terrain.angle_rad), "yaw_deg": math.degrees(ind.terrain.yaw_rad),
        "side": ind.terrain.side, "speed_m_s": ind.speed_m_s,
        "joints_deg": _deg(card, ind.pose.joints),
        # Solved, not given: the pose on flat ground (balanced, for a robot on two wheels).
        "base_roll_deg": math.degrees(ind.pose.config[3]), "base_pitch_deg": math.degrees(ind.pose.config[4]),
        "roles": {n: j.role for n, j in card.joints.items() if j.role in ("locked", "passive")},
        **energies_of(ind),
        "wheel_spins": "locked" if card.spins_locked else "free",
        "first_contact": list(ind.pose.touching), "active_contacts": list(ind.active_contacts),
        "supporting": list(ind.pose.supporting),
        "lifted": [w.name for w in card.wheels if w.name not in ind.pose.supporting],
        "impulses_Ns": ind.impulses_Ns, "impulses_unique": ind.impulses_unique, "rank_deficiency": ind.rank_deficiency,
        "warnings": [*card.warnings, *card.urdf.notes],
    }


def contact_notes(payload: dict) -> list[str]:
    """Text lines for a rest on some of the wheels and for impulses that are not unique."""
    lines = []
    if payload["lifted"]:
        lines.append(f"rests on   {', '.join(payload['supporting'])} ({', '.join(payload['lifted'])} off the ground, "
                     "no ground contact at impact)")
    if not payload["impulses_unique"]:
        lines.append(f"impulses   not unique: the active contacts' rows have a rank deficiency of "
                     f"{payload['rank_deficiency']}; the minimum-norm impulses are shown")
    return lines


def warn(message: str) -> None:
    """One ``admissible: warning: ...`` line on stderr."""
    from admissible_energy.studies.cli import write_error

    write_error(message, 0, prefix="admissible: warning: ")


def card_warnings(card) -> list[str]:
    """The card's warnings (a wheel that may sit off its link origin) and what reading its URDF
    replaced or left out (a mesh's bounding box), one line each on stderr; returned for JSON."""
    found = [*card.warnings, *card.urdf.notes]
    for message in found:
        warn(message)
    return found


def evaluate_3d(args: argparse.Namespace) -> int:
    """``admissible evaluate`` in 3-D."""
    from admissible_energy.dynamics.robot.indicators3d import evaluate3d
    from admissible_energy.optim.feasibility import check_feasibility3d

    from admissible_energy.studies.cli import check_speed

    card = load_robot(args)
    terrain = terrain_of(args)
    speed = check_speed(args.speed)
    joints = parse_q(args.q, card)
    ind = evaluate3d(card, terrain, joints, speed)
    feasibility = check_feasibility3d(card, ind)
    payload = indicators_payload(card, ind)
    payload.update(feasible=feasibility.feasible, violated_constraints=feasibility.violations,
                   not_checked=list(feasibility.not_checked), warnings=card_warnings(card))
    if args.json:
        print(json.dumps(payload))
        return 0
    if not feasibility.feasible:
        worst = ", ".join(f"{name} by {amount:.3g}" for name, amount in list(feasibility.violations.items())[:3])
        warn(f"configuration is not feasible ({len(feasibility.violations)} constraints violated: {worst}); "
             "indicators computed anyway")
    print(f"robot      {card.name} (3-D)")
    print(f"terrain    {terrain.describe()}    speed {ind.speed_m_s:g} m/s    wheel spins {payload['wheel_spins']}")
    print("joints     " + " ".join(f"{n}={v:.4g}" for n, v in payload["joints_deg"].items()))
    # Rounding noise of the pose solve (1e-16 deg) printed as zero.
    roll, pitch = (0.0 if abs(v) < 1e-9 else v for v in (payload["base_roll_deg"], payload["base_pitch_deg"]))
    print(f"base       roll {roll:.3f} pitch {pitch:.3f} (deg, nose down positive)"
          f"{'; balanced on its wheels' if card.balanced else ''}")
    print("passive    " + (", ".join(n for n, r in payload["roles"].items() if r == "passive") or "none"))
    print("indicator      value (J)")
    for key, label in reported():
        print(f"{label:<12} {payload[key]:>10.4f}")
    print("contact                 impulse (N s)")
    for name, value in ind.impulses_Ns.items():
        print(f"{name:<22} {value:>10.4f}  {'active' if name in ind.active_contacts else ''}")
    for line in contact_notes(payload):
        print(line)
    for line in feasibility.not_checked:
        print(f"checks     {line}")
    return 0


def optimisation_payload_3d(card, result) -> dict:
    """JSON-ready summary of a 3-D optimum."""
    out = indicators_payload(card, result.indicators)
    out.update({"objective": result.objective, "indicator": result.indicator, "value_J": result.value_J,
                "variables_deg": _deg(card, {n: v for n, v in result.variables.items() if n in card.joints})
                | {n: math.degrees(v) for n, v in result.variables.items() if n not in card.joints},
                "status": result.status, "solver": result.solver, "max_violation": result.max_violation,
                "binding_constraints": list(result.binding_constraints), "solve_time_s": result.solve_time_s,
                "starts": result.starts})
    return out


def optimise_3d(args: argparse.Namespace) -> int:
    """``admissible optimise`` in 3-D."""
    from admissible_energy.dynamics.plausibility import check_angle_deg
    from admissible_energy.optim.robot_problem import STEP_REASON, optimise3d

    card = load_robot(args)
    check_angle_deg(args.angle, "--angle", why=STEP_REASON)
    terrain = terrain_of(args)
    from admissible_energy.optim.problems import MAX_STARTS

    if args.starts is not None and not 1 <= args.starts <= MAX_STARTS:
        raise InputError(f"--starts is {args.starts}; it must be a whole number from 1 to {MAX_STARTS}")
    symmetric = None if not args.asymmetric else False
    warnings = card_warnings(card)
    # Without --starts the search (the 16-start multistart where nothing it finds verifies).
    result = optimise3d(card, terrain, args.objective, args.indicator, n_starts=args.starts, symmetric=symmetric)
    payload = optimisation_payload_3d(card, result) | {"warnings": warnings}
    if args.json:
        print(json.dumps(payload))
        return 0
    print(f"{args.objective}imise {args.indicator} of {card.name} (3-D) on the {terrain.describe()}")
    print("optimum    " + " ".join(f"{n}={v:.3f}" for n, v in payload["variables_deg"].items()))
    print(f"{args.indicator:<10} {result.value_J:.6f} J   (T_a {result.indicators.Ta:.6f} J)")
    print(f"contacts   {', '.join(result.indicators.active_contacts)}")
    for line in contact_notes(payload):
        print(line)
    print(f"status     {result.status} ({result.solver}), max violation {result.max_violation:.2e}")
    print(f"binding    {', '.join(result.binding_constraints) or 'none'}")
    how = "best screened points polished" if result.searched else "starts"
    print(f"solve time {result.solve_time_s:.3f} s over {result.starts} {how}, {result.candidates} candidates")
    return 0
