"""The ``validate`` study: simulated climbs against the indicators (thesis 5.2-5.4 in silico).

``admissible validate [--grid full|small|tiny] [--parts ...] [--output DIR]`` simulates
the climbs of :mod:`studies.validation.grid` in MuJoCo (in parallel, resumable like
``sweep``), then writes ``validation.md`` (checks, statistics, correlations, the
sensitivity study and a plain statement of what the simulation supports), summary CSVs
and figures. One climb that cannot be set up, diverges or is not resolved by the timestep
is recorded in its row and the study goes on. ``--repair`` drops the bad rows of a resumed
table (:mod:`studies.infra.results_table`) and simulates their climbs again.
"""

from __future__ import annotations

import argparse

#: The study's parts (:mod:`studies.validation.grid`), in the order they run.
PARTS = ("contact", "impact", "manoeuvre", "ability", "optimised", "sensitivity")
#: Names of its sizes (``studies.validation.grid.GRIDS``), largest first.
GRID_NAMES = ("full", "small", "tiny")
#: The full study's defaults of the options left unset on the command line.
DEFAULTS = {"grid": "full", "seed": 20240601, "backend": "processes"}


def _cmd_validate(args: argparse.Namespace) -> int:
    from admissible_energy.dynamics.errors import InputError

    from admissible_energy.studies.infra.atomic import output_folder
    from .grid import ValidationSpec, check_parts
    from .runner import run_validation

    if args.draws is not None and not args.like_for_like:
        raise InputError(f"--draws is {args.draws}; it is the number of noise draws of --like-for-like, which is not "
                         "given")
    if args.like_for_like or args.pictures:
        return _cmd_like_for_like(args)
    for name, value in DEFAULTS.items():
        if getattr(args, name) is None:
            setattr(args, name, value)
    if args.robot is not None:
        return _cmd_validate_robots(args)
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers is {args.workers}; it must be at least 1")
    if args.scheduler is not None and args.backend != "dask":
        raise InputError(f"--scheduler {args.scheduler!r} needs --backend dask, not {args.backend}")
    from .grid import PARTS

    parts = check_parts(tuple(p.strip() for p in (args.parts or ",".join(PARTS)).split(",") if p.strip()))
    args.output = args.output or "results/validation"
    output_folder(args.output)
    run = run_validation(ValidationSpec(args.grid, args.seed, parts), args.output, args.backend, args.workers,
                         args.scheduler, report=not args.no_report, plots=not args.no_plots,
                         platform_path=args.platform, params_path=args.sim_params, repair=args.repair)
    repaired = f", {run.repaired} bad rows dropped and simulated again" if run.repaired else ""
    print(f"wrote {run.table}: {run.tasks} climbs ({run.resumed} resumed, {run.ran} simulated in "
          f"{run.climbs_wall_s:.1f} s, {run.failed} without a result{repaired}) in {run.wall_time_s:.1f} s")
    for path in run.outputs:
        print(f"wrote {path}")
    if run.tasks and run.failed == run.tasks:
        # As a sweep without a single verified optimum: a study of nothing is a failed run.
        from admissible_energy.dynamics.errors import RunError

        raise RunError(f"no climb of the study has a result ({run.tasks} failed; reasons in {run.table})")
    return 0


def _cmd_like_for_like(args: argparse.Namespace) -> int:
    """``validate --like-for-like`` (:mod:`studies.validation.like_for_like`) and ``--pictures``
    (:mod:`studies.validation.pictures`)."""
    from admissible_energy.dynamics.errors import InputError

    from admissible_energy.studies.infra.atomic import output_folder

    for option, value in (("--robot", args.robot), ("--parts", args.parts), ("--grid", args.grid),
                          ("--seed", args.seed), ("--backend", args.backend), ("--workers", args.workers),
                          ("--platform", args.platform), ("--sim-params", args.sim_params),
                          ("--scheduler", args.scheduler)):
        if value is not None:
            given = f" {value!r}" if option == "--robot" else ""
            raise InputError(f"{option}{given} belongs to the full study; --like-for-like and --pictures simulate the "
                             "built-in thesis platform in the thesis's conditions")
    if args.pictures and args.no_plots:
        raise InputError("--no-plots cannot be given with --pictures: the pictures are figures")
    if args.repair or args.no_report:
        raise InputError("--repair and --no-report belong to the full study's table; --like-for-like and "
                         "--pictures write their files once their climbs have run")
    folder = output_folder(args.output or "results/validation")
    paths = []
    if args.like_for_like:
        from .like_for_like import DEFAULT_DRAWS, run_like_for_like
        from .like_for_like_report import write_like_for_like

        draws = DEFAULT_DRAWS if args.draws is None else args.draws
        study = run_like_for_like(folder, draws)
        paths += write_like_for_like(study, folder, f"admissible validate --like-for-like --draws {draws}",
                                     plots=not args.no_plots)
    if args.pictures:
        from .pictures import write_pictures

        paths += write_pictures(folder)
    for path in paths:
        print(f"wrote {path}")
    return 0


def _cmd_validate_robots(args: argparse.Namespace) -> int:
    """``validate --robot``: the robot cards' impact check (:mod:`studies.validation.robots`)."""
    import time

    from admissible_energy.dynamics.errors import InputError
    from admissible_energy.dynamics.robot.card import load_card

    from admissible_energy.studies.infra.atomic import output_folder
    from .robots import GRIDS as ROBOT_GRIDS
    from .robots import robot_names, run_robot_validation

    for option, value in (("--platform", args.platform), ("--parts", args.parts), ("--workers", args.workers),
                          ("--scheduler", args.scheduler)):
        if value is not None:
            raise InputError(f"{option} belongs to the planar study; validate --robot simulates robot cards in 3-D, "
                             "one climb after another in this process")
    if args.repair:
        raise InputError("--repair belongs to the planar study's resumable table; validate --robot writes its "
                         "files once every climb has run")
    if args.grid not in ROBOT_GRIDS:
        raise InputError(f"--grid is {args.grid!r}; validate --robot takes {', '.join(ROBOT_GRIDS)}")
    robots = robot_names(args.robot)
    for name in robots:
        load_card(name)  # a bad card is refused before anything is simulated
    output = output_folder(args.output or "results/robot3d")
    t0 = time.perf_counter()
    paths = run_robot_validation(robots, output, args.grid, args.seed, args.sim_params, plots=not args.no_plots)
    print(f"simulated the impact check of {', '.join(robots)} in {time.perf_counter() - t0:.1f} s")
    for path in paths:
        print(f"wrote {path}")
    return 0
