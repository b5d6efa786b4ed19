"""Quick timing: ``optimise(..., jit=True)`` as a user calls it against the polish peer.

Not part of the benchmark report: a check that the grid search is faster, run as
``python -m admissible_energy.studies.benchmark.search_timing [repeats]``. For each of the
benchmark's 12 planar problems the two are run in turn (interleaved, so the shared machine's
load falls on both), ``repeats`` times; the fastest of each is printed, with the optima.
The peer's time includes its screening, polishes and the judge's verification, as in the
benchmark.
"""

from __future__ import annotations

import statistics
import sys
import time

from admissible_energy.dynamics.platform import load_platform

from .polish import polish_solve, polish_warm_up
from .solves import Problem, verify_best

ANGLES_DEG = (15.0, 25.0, 35.0, 40.0, 50.0, 65.0)


def main(repeats: int = 7) -> None:
    """Print per problem: toolkit s, peer s, ratio (peer / toolkit), both optima (J)."""
    from admissible_energy.optim.solve import optimise

    platform = load_platform()
    problems = [Problem(o, a) for o in ("max", "min") for a in ANGLES_DEG]
    for problem in problems:
        polish_warm_up(platform, problem)
        optimise(platform, problem.objective, problem.angle_rad, jit=True)
    ratios, slowest = [], 0.0
    print("problem | toolkit ms | polish peer ms | ratio | toolkit J | peer J | polished")
    for problem in problems:
        own, peer, value, peer_value, polished = [], [], 0.0, 0.0, 0
        for _ in range(repeats):
            t0 = time.perf_counter()
            result = optimise(platform, problem.objective, problem.angle_rad, jit=True)
            own.append(time.perf_counter() - t0)
            value, polished = result.value_J, result.starts
            t0 = time.perf_counter()
            _, outcomes = polish_solve(platform, problem)
            verdict = verify_best(platform, problem, outcomes)
            peer.append(time.perf_counter() - t0)
            peer_value = verdict.value_J
        ratio = min(peer) / min(own)
        ratios.append(ratio)
        slowest = max(slowest, min(own))
        print(f"{problem.name} | {1e3 * min(own):.2f} | {1e3 * min(peer):.2f} | {ratio:.2f} | {value:.6f} | "
              f"{peer_value:.6f} | {polished}")
    print(f"ratio smallest {min(ratios):.2f}, median {statistics.median(ratios):.2f}; "
          f"slowest toolkit problem {1e3 * slowest:.2f} ms")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 7)
