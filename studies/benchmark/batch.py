"""Section 2: batch T_a evaluation, the CasADi map (serial, threads, JIT) against a
per-configuration Pinocchio + numpy loop, and both against the floating-point limit
(operations per evaluation over the core's peak)."""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from admissible_energy.dynamics.compiler import jit_available
from admissible_energy.dynamics.errors import AdmissibleError
from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.reference import reference_for

from .baseline import joint_bounds, pinocchio_ta
from .batch_peer import LABEL as VECTORISED_LABEL
from .batch_peer import vectorised_ta
from .records import Row, Section
from .sizes import Sizes

BENCHMARK_SEED = 20240920
BATCH_ANGLE_DEG = 35.0
PINOCCHIO_LOOP = "Pinocchio + numpy loop (CRBA, Jacobians, LCP enumeration, projectors)"


def random_configurations(platform: Platform, n: int, seed: int = BENCHMARK_SEED) -> np.ndarray:
    """Joint angles uniform within the joint limits, shape (n, 4), rad."""
    bounds = np.array(joint_bounds(platform))
    return bounds[:, 0] + np.random.default_rng(seed).random((n, 4)) * (bounds[:, 1] - bounds[:, 0])


def _time_batch(platform: Platform, q: np.ndarray, angle_rad: float, workers: int, jit: bool,
                repeats: int) -> tuple[float, float, np.ndarray]:
    """Best wall time (s) of one mapped call over every configuration, the process CPU
    time (s) of that call, and the values (J)."""
    import casadi as ca

    from admissible_energy.dynamics.batch import mapped_function

    f = mapped_function(len(q), workers, "Ta", platform.convention, jit)
    args = (ca.DM(q.T), platform.vector(), angle_rad, platform.speed_m_s)
    f(*args)
    best, cpu = math.inf, math.nan
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        out = f(*args)
        wall, used = time.perf_counter() - t0, time.process_time() - c0
        if wall < best:
            best, cpu = wall, used
    return best, cpu, np.asarray(out.full()).ravel()


def _time_loop(platform: Platform, q: np.ndarray, angle_rad: float) -> tuple[float, float, np.ndarray]:
    """Wall and process CPU time (s) of the Pinocchio loop over the configurations, and the values (J)."""
    ref = reference_for(platform)
    values = np.full(len(q), math.nan)
    c0, t0 = time.process_time(), time.perf_counter()
    for i, qi in enumerate(q):
        try:
            values[i] = pinocchio_ta(ref, qi, angle_rad, platform.speed_m_s, platform.convention)
        except AdmissibleError:
            pass
    return time.perf_counter() - t0, time.process_time() - c0, values


#: Cost of one scalar operation when the evaluation is vectorised over the SIMD lanes,
#: in cycles per operation per lane, by kind (x86-64, AVX2, 4 doubles a vector):
#: additions and multiplications issue on two vector ports a cycle (2 x 4 per cycle);
#: comparisons, selections, absolute values and min/max on one or two (about 4 per cycle);
#: a vector division or square root has a reciprocal throughput of about 8 cycles (2 a
#: lane); vectorised transcendental functions (libmvec / SLEEF class: sin, cos, atan2,
#: asin, exp, log, pow) take about 40 cycles a vector (10 a lane).
LANE_CYCLES: dict[str, float] = {"add/mul": 0.125, "logic": 0.25, "div/sqrt": 2.0, "transcendental": 10.0}


def operation_counts(f: Any) -> dict[str, int]:
    """Operations of one evaluation of an SX Function by kind (see :data:`LANE_CYCLES`):
    ``add/mul`` (+ - * neg, square, twice), ``div/sqrt``, ``transcendental`` (sin, cos,
    tan, asin, acos, atan, atan2, exp, log, pow, hypot), ``logic`` (comparisons, and/or,
    if_else, fabs, fmin/fmax), and ``total``."""
    import casadi as ca

    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER}
    kinds = {
        "transcendental": ("SIN", "COS", "TAN", "ASIN", "ACOS", "ATAN", "ATAN2", "EXP", "LOG", "POW", "CONSTPOW",
                           "HYPOT"),
        "div/sqrt": ("DIV", "SQRT", "INV"),
        "logic": ("LE", "LT", "EQ", "NE", "AND", "OR", "NOT", "IF_ELSE_ZERO", "FMAX", "FMIN", "FABS"),
    }
    lookup = {getattr(ca, f"OP_{name}"): kind for kind, names in kinds.items() for name in names
              if hasattr(ca, f"OP_{name}")}
    counts = {"add/mul": 0, "div/sqrt": 0, "transcendental": 0, "logic": 0}
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        if op not in skip:
            counts[lookup.get(op, "add/mul")] += 1
    counts["total"] = sum(counts.values())
    return counts


def reachable_limit_s(counts: dict[str, int], clock_hz: float) -> float:
    """Seconds per evaluation of code doing exactly ``counts`` operations, vectorised over
    the SIMD lanes at :data:`LANE_CYCLES` (no memory traffic, no dependency stalls)."""
    return sum(counts[kind] * cycles for kind, cycles in LANE_CYCLES.items()) / clock_hz


@dataclasses.dataclass(frozen=True)
class BatchTiming:
    """One batch path timed over every configuration.

    Attributes
    ----------
    wall_s, cpu_s
        Wall time (best of the repeats) and process CPU time of that call, s.
    values
        T_a per configuration, J, shape (n,).
    workers
        Threads of the map.
    """

    wall_s: float
    cpu_s: float
    values: np.ndarray
    workers: int


def _batch_paths(platform: Platform, q: np.ndarray, repeats: int) -> tuple[dict[str, BatchTiming], float, str]:
    """Every batch path by label, the JIT build time (s, NaN if none) and why JIT is missing ("" if not)."""
    from admissible_energy.dynamics.batch import batch_function

    angle = math.radians(BATCH_ANGLE_DEG)
    variants = [("CasADi VM", False)]
    jit_note, jit_build_s = jit_available(), math.nan
    if not jit_note:
        try:
            t0 = time.perf_counter()
            batch_function("Ta", platform.convention, True)
            jit_build_s = time.perf_counter() - t0
            variants.append(("CasADi JIT (C, -O3)", True))
        except Exception as exc:  # noqa: BLE001 - any compiler failure only removes the JIT rows
            jit_note = f"JIT failed: {exc}"
    paths = {}
    for label, jit in variants:
        for workers, kind in ((1, "serial map, 1 thread"), (2, "thread map, 2 threads")):
            wall, cpu, values = _time_batch(platform, q, angle, workers, jit, repeats)
            paths[f"{label}, {kind}"] = BatchTiming(wall, cpu, values, workers)
    return paths, jit_build_s, jit_note


def _limit_rows(paths: dict[str, BatchTiming], n: int, loop_n: int, t_loop: float, limit_s: float) -> list[Row]:
    """Single-thread paths and the Pinocchio loop against the reachable limit."""
    label = f"reachable limit: the closed form's operations vectorised ({limit_s * 1e9:.0f} ns per configuration)"
    rows = [Row("limit", f"{name} vs reachable limit", name, n, p.wall_s, label, 1, limit_s, size=n,
                workers=1, note="ratio = fraction of the limit attained")
            for name, p in paths.items() if p.workers == 1]
    rows.append(Row("limit", "Pinocchio loop vs reachable limit", PINOCCHIO_LOOP, loop_n, t_loop, label, 1,
                    limit_s, size=loop_n, workers=1,
                    note="same operation count: the work the closed form needs, not what the loop does"))
    return rows


def batch_section(platform: Platform, sizes: Sizes, info: dict[str, Any]) -> Section:
    """Batch T_a rates: CasADi map (serial, 2 threads, JIT) vs the Pinocchio loop, and vs the limit."""
    from admissible_energy.dynamics.batch import batch_function

    q = random_configurations(platform, sizes.batch_n)
    n, loop_n = len(q), sizes.loop_n
    t_loop, cpu_loop, loop_values = _time_loop(platform, q[:loop_n], math.radians(BATCH_ANGLE_DEG))
    paths, jit_build_s, jit_note = _batch_paths(platform, q, sizes.repeats)
    t_vec, cpu_vec, vec_values = vectorised_ta(platform, q[:loop_n], BATCH_ANGLE_DEG)
    rows = [Row("batch", name, name, n, p.wall_s, PINOCCHIO_LOOP, loop_n, t_loop, size=n, workers=p.workers,
                note=f"{int(np.isfinite(p.values).sum())} of {n} configurations valid; process CPU time "
                     f"{p.cpu_s:.4g} s (loop {cpu_loop:.4g} s)")
            for name, p in paths.items()]
    rows += [Row("batch_baseline", name, name, n, p.wall_s, VECTORISED_LABEL, loop_n, t_vec, size=n,
                 workers=p.workers, note=f"against the competent batch baseline (process CPU {cpu_vec:.4g} s)")
             for name, p in paths.items()]
    counts = operation_counts(batch_function("Ta", platform.convention, False))
    clock_hz = info["clock_mhz"] * 1e6 if math.isfinite(info["clock_mhz"]) else 2.5e9
    limit_s = reachable_limit_s(counts, clock_hz)
    rows += _limit_rows(paths, n, loop_n, t_loop, limit_s)
    serial = paths["CasADi VM, serial map, 1 thread"].values
    both = np.isfinite(loop_values) & np.isfinite(serial[:loop_n])
    one_core = {name: n / p.wall_s for name, p in paths.items() if p.workers == 1}
    cpu_rates = ({name: n / p.cpu_s for name, p in paths.items()} | {PINOCCHIO_LOOP: loop_n / cpu_loop}
                 | {VECTORISED_LABEL: loop_n / cpu_vec})
    both_vec = np.isfinite(vec_values) & np.isfinite(serial[:loop_n])
    summary = {
        "one_core_rates": one_core, "fastest_one_core": max(one_core, key=one_core.get),
        "loop_rate": loop_n / t_loop, "ops": counts, "limit_s": limit_s, "clock_hz": clock_hz,
        "jit_build_s": jit_build_s, "jit_note": jit_note,
        "agreement_J": float(np.max(np.abs(loop_values[both] - serial[:loop_n][both]), initial=0.0)),
        "valid": int(np.isfinite(serial).sum()), "n": n, "loop_n": loop_n, "cpu_rates": cpu_rates,
        "vectorised_rate": loop_n / t_vec,
        "vectorised_agreement_J": float(np.max(np.abs(vec_values[both_vec] - serial[:loop_n][both_vec]), initial=0.0)),
        "vectorised_valid": int(np.isfinite(vec_values).sum()),
    }
    return Section(rows, _batch_markdown(rows, summary), summary)


def _batch_markdown(rows: list[Row], summary: dict[str, Any]) -> str:
    ops = summary["ops"]
    lines = [
        "## 2. Batch indicator evaluation",
        "",
        f"T_a of {summary['n']} random configurations within the joint limits at {BATCH_ANGLE_DEG:g} deg "
        f"({summary['valid']} valid). Toolkit: `dynamics.batch` (closed-form T_a of the 4 active sets, selected "
        "by the LCP sign conditions with CasADi `if_else`, CSE, mapped over the configurations; one call). "
        f"Baseline: the Pinocchio + numpy loop on the first {summary['loop_n']} configurations, rate extrapolated. "
        f"Largest |difference| between the two on common configurations: {summary['agreement_J']:.2e} J.",
        "",
        "Rates are configurations per second of wall time (the measurement, best of the repeats); the last "
        "column divides by the process CPU time of the same call instead, which is what the cores delivered "
        "while other processes shared them.",
        "",
        f"The competent batch baseline ({VECTORISED_LABEL}) runs on the same {summary['loop_n']} configurations: "
        f"{summary['vectorised_valid']} valid, largest |difference| from the toolkit's "
        f"{summary['vectorised_agreement_J']:.2e} J.",
        "",
        "| path | configurations/s | us per configuration | speedup vs Pinocchio loop | speedup vs the competent "
        "batch baseline | configurations per CPU-s |",
        "|---|---|---|---|---|---|",
    ]
    cpu = summary["cpu_rates"]
    for r in (r for r in rows if r.section == "batch"):
        against = next(b for b in rows if b.section == "batch_baseline" and b.subject == r.subject)
        lines.append(f"| {r.subject} | {1 / r.subject_s:,.0f} | {r.subject_s * 1e6:.2f} | {r.ratio:.0f}x "
                     f"| {against.ratio:.0f}x | {cpu[r.subject]:,.0f} |")
    vec = summary["vectorised_rate"]
    lines.append(f"| {VECTORISED_LABEL} | {vec:,.0f} | {1e6 / vec:.1f} | {vec / summary['loop_rate']:.1f}x | 1x "
                 f"| {cpu[VECTORISED_LABEL]:,.0f} |")
    lines.append(f"| {PINOCCHIO_LOOP} | {summary['loop_rate']:,.0f} | {1e6 / summary['loop_rate']:.1f} | 1x | "
                 f"{summary['loop_rate'] / vec:.2f}x | {cpu[PINOCCHIO_LOOP]:,.0f} |")
    if summary["jit_note"]:
        lines += ["", f"JIT rows not measured: {summary['jit_note']}."]
    else:
        lines += ["", f"The JIT build (C code generation and compilation) took {summary['jit_build_s']:.2f} s, "
                  "once; it is not in the rates."]
    lines += [
        "",
        "### The reachable limit",
        "",
        f"Operations per evaluation (CasADi SX instructions after CSE, inputs/outputs/constants excluded): "
        f"{ops['total']}: {ops['add/mul']} additions and multiplications, {ops['div/sqrt']} divisions and square "
        f"roots, {ops['transcendental']} transcendental functions, {ops['logic']} comparisons and selections. "
        "The limit is what code doing exactly these operations could reach on one core if it were vectorised "
        "over the SIMD lanes (4 doubles with AVX2) with no memory traffic and no dependency stalls, at these "
        "costs per operation and lane: " + ", ".join(f"{k} {v:g} cycles" for k, v in LANE_CYCLES.items())
        + " (the reciprocal throughputs of vector instructions and of vectorised transcendental libraries, "
        f"over 4 lanes). At {summary['clock_hz'] / 1e9:.2f} GHz: "
        f"{summary['limit_s'] * 1e9:.0f} ns per configuration, {1 / summary['limit_s']:,.0f} configurations/s. "
        "CasADi's generated C is scalar (one configuration at a time), so a fraction of this limit is expected; "
        "the fraction says how far vectorising across configurations could go.",
        "",
        "| path | configurations/s | fraction of the reachable limit |",
        "|---|---|---|",
    ]
    for r in (r for r in rows if r.section == "limit"):
        lines.append(f"| {r.subject} | {1 / r.subject_s:,.0f} | {_percent(r.ratio)} |")
    lines.append("")
    return "\n".join(lines)


def _percent(fraction: float) -> str:
    """A fraction as a percentage with three significant digits."""
    return f"{fraction * 100:.3g}%"
