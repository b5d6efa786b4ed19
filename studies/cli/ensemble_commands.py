"""``evaluate --ensemble`` and ``optimise --ensemble``: the spread over the calibration ensemble.

The calibrated platform is one of many that reproduce the published data
(:mod:`optim.calibration.ensemble`); these commands run the same evaluation or
optimisation on every member of the ensemble (:mod:`dynamics.ensemble`) and report the
minimum, median and maximum of every indicator, and of the optimised joint angles, beside
the value on the calibrated platform. A spread much smaller than a difference you care
about means the calibration's uncertainty does not matter for it.
"""

from __future__ import annotations

import argparse
import math
from collections import Counter
from typing import Any, Sequence

import numpy as np

from admissible_energy.dynamics.indicator_names import energies_of, reported
from admissible_energy.dynamics.platform import JOINTS, Platform



def spread(values: Sequence[float]) -> dict[str, float]:
    """``{"min", "median", "max"}`` of finite ``values``."""
    data = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    if data.size == 0:
        return {"min": math.nan, "median": math.nan, "max": math.nan}
    return {"min": float(np.min(data)), "median": float(np.median(data)), "max": float(np.max(data))}


def load_members(args: argparse.Namespace) -> tuple[Platform, list[Platform], str]:
    """The platform of ``--platform``, the members of ``--ensemble`` on it, and the file shown."""
    from admissible_energy.dynamics.ensemble import default_ensemble_path, load_ensemble
    from admissible_energy.dynamics.platform import default_platform_path, load_platform

    base = load_platform(args.platform)
    path = None if args.ensemble in (None, "") else args.ensemble
    members = load_ensemble(path, base, args.platform or str(default_platform_path()))
    return base, members, path or f"built-in {default_ensemble_path().name}"


def evaluate_payload(args: argparse.Namespace, q_deg: list[float], angle: float, speed: float | None) -> dict[str, Any]:
    """Indicators on the calibrated platform and their spread over the ensemble."""
    from admissible_energy.dynamics.indicators import evaluate

    base, members, shown = load_members(args)
    q = [math.radians(v) for v in q_deg]
    nominal = evaluate(base, q, math.radians(angle), speed)
    results = [evaluate(m, q, math.radians(angle), speed) for m in members]
    contacts = Counter("+".join(r.active_contacts) for r in results)
    return {
        "q_deg": dict(zip(JOINTS, q_deg)), "angle_deg": angle, "ensemble": shown, "members": len(members),
        "calibrated": energies_of(nominal),
        "spread": {k: spread([getattr(r, k) for r in results]) for k, _ in reported()},
        "speed_m_s": spread([r.speed_m_s for r in results]),
        "active_contacts": dict(sorted(contacts.items())),
    }


def evaluate_text(payload: dict[str, Any]) -> str:
    q = payload["q_deg"]
    lines = ["q (deg)    " + " ".join(f"{j}={q[j]:g}" for j in JOINTS) + f"    slope {payload['angle_deg']:g} deg",
             f"ensemble   {payload['members']} members ({payload['ensemble']}); speed "
             f"{payload['speed_m_s']['min']:.4f} to {payload['speed_m_s']['max']:.4f} m/s",
             f"{'indicator':<10} {'calibrated':>10} {'min':>10} {'median':>10} {'max':>10}   (J)"]
    for key, label in reported():
        s = payload["spread"][key]
        lines.append(f"{label:<10} {payload['calibrated'][key]:>10.4f} {s['min']:>10.4f} {s['median']:>10.4f} "
                     f"{s['max']:>10.4f}")
    lines.append("contacts   " + ", ".join(f"{k}: {v}" for k, v in payload["active_contacts"].items()))
    return "\n".join(lines)


def optimise_payload(args: argparse.Namespace, angle: float) -> dict[str, Any]:
    """The optimum on the calibrated platform and the spread of optima over the ensemble."""
    from admissible_energy.dynamics.errors import SolveError
    from admissible_energy.optim.solve import optimise

    base, members, shown = load_members(args)
    theta = math.radians(angle)
    nominal = optimise(base, args.objective, theta, args.indicator, n_starts=args.starts)
    values, qs, failed = [], [], 0
    for member in members:
        try:
            r = optimise(member, args.objective, theta, args.indicator, n_starts=args.starts)
        except SolveError:
            failed += 1
            continue
        values.append(r.value_J)
        qs.append(np.degrees(r.q_rad))
    q_spread = {j: spread([q[i] for q in qs]) for i, j in enumerate(JOINTS)}
    return {
        "objective": args.objective, "indicator": args.indicator, "angle_deg": angle, "ensemble": shown,
        "members": len(members), "failed": failed,
        "calibrated": {"value_J": nominal.value_J, "q_deg": dict(zip(JOINTS, map(float, np.degrees(nominal.q_rad))))},
        "value_J": spread(values), "q_deg": q_spread,
    }


def optimise_text(payload: dict[str, Any]) -> str:
    lines = [f"{payload['objective']}imise {payload['indicator']} at {payload['angle_deg']:g} deg over "
             f"{payload['members']} ensemble members ({payload['ensemble']}); {payload['failed']} without an optimum",
             f"{'':<12} {'calibrated':>10} {'min':>10} {'median':>10} {'max':>10}"]
    v = payload["value_J"]
    lines.append(f"{payload['indicator'] + ' (J)':<12} {payload['calibrated']['value_J']:>10.4f} {v['min']:>10.4f} "
                 f"{v['median']:>10.4f} {v['max']:>10.4f}")
    for j in JOINTS:
        s = payload["q_deg"][j]
        lines.append(f"{j + ' (deg)':<12} {payload['calibrated']['q_deg'][j]:>10.2f} {s['min']:>10.2f} "
                     f"{s['median']:>10.2f} {s['max']:>10.2f}")
    return "\n".join(lines)
