"""The ``sweep`` command: optimal configurations over a grid of obstacle angles and link lengths.

See :mod:`studies.sweep` for what a sweep computes and writes, and how it resumes.
"""

from __future__ import annotations

import argparse

from admissible_energy.dynamics.errors import InputError, RunError

from admissible_energy.studies.infra.atomic import output_folder
from admissible_energy.studies.infra.backends import check_scheduler
from .commands import OBJECTIVE_CHOICES
from .ranges import check_angles_deg, check_lengths_m, parse_range
from admissible_energy.studies.sweep import SweepSpec, check_spec, run_sweep

def _cmd_sweep(args: argparse.Namespace) -> int:
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.optim.problems import DEFAULT_STARTS_3D

    from admissible_energy.studies.robot_sweep import run_robot_sweep, uses_robot

    if uses_robot(args):
        if args.starts is None:
            args.starts = DEFAULT_STARTS_3D
        return run_robot_sweep(args)
    spec = spec_from_args(args)
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers is {args.workers}; it must be at least 1")
    if args.scheduler is not None and args.backend != "dask":
        raise InputError(f"--scheduler {args.scheduler!r} needs --backend dask, not {args.backend}")
    if args.scheduler is not None:
        check_scheduler(args.scheduler)
    # The platform is read before the output folder is made: bad input creates nothing.
    load_platform(args.platform)
    output_folder(args.output)
    _warn_of_a_broken_compiler()
    summary = run_sweep(spec, args.output, args.backend, args.workers, args.scheduler, plots=not args.no_plots,
                        repair=args.repair)
    extra = "".join([f", {summary.retried} retried after a worker died" if summary.retried else "",
                     f", {summary.repaired} bad rows dropped and run again" if summary.repaired else ""])
    print(f"wrote {summary.table}: {summary.tasks} tasks ({summary.resumed} resumed, {summary.ran} run, "
          f"{summary.failed} without a verified optimum{extra}) in {summary.wall_time_s:.1f} s")
    for fig in summary.figures:
        print(f"wrote {fig}")
    if summary.failed == summary.tasks:
        raise RunError(f"no grid point of the sweep has a verified optimum ({summary.tasks} failed or infeasible; "
                       f"reasons in {summary.table})")
    return 0


def _warn_of_a_broken_compiler() -> None:
    """One line on stderr where the sweep would compile its solvers but the gcc on PATH
    does not answer as a compiler: the sweep runs them uncompiled, which is slower."""
    import sys

    from admissible_energy.dynamics.compiler import compiler_problem
    from admissible_energy.dynamics.environment import setting

    problem = compiler_problem() if setting("ADMISSIBLE_JIT") is not False else ""
    if problem:
        sys.stderr.write(f"admissible: warning: {problem}; the solvers run uncompiled (ADMISSIBLE_JIT=0 "
                         "skips the compiler and this warning)\n")


def spec_from_args(args: argparse.Namespace) -> SweepSpec:
    """The sweep grid of the command-line options."""
    angles = check_angles_deg(parse_range(args.angles, "--angles"), "--angles")
    own = _own_lengths(args.platform) if args.upper_link is None or args.lower_link is None else None
    upper = parse_range(args.upper_link, "--upper-link") if args.upper_link is not None else (own[0],)
    lower = parse_range(args.lower_link, "--lower-link") if args.lower_link is not None else (own[1],)
    spec = SweepSpec(angles, check_lengths_m(upper, "--upper-link"), check_lengths_m(lower, "--lower-link"),
                     OBJECTIVE_CHOICES[args.objective], args.indicator, args.starts, args.platform)
    return check_spec(spec)


def _own_lengths(platform_path: str | None) -> tuple[float, float]:
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.optim.link_lengths import own_link_lengths

    own = own_link_lengths(load_platform(platform_path))
    if own is None:
        raise InputError("the platform's front and rear limbs differ; give --upper-link and --lower-link")
    return own
