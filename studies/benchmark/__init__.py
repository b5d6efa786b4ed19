"""Benchmark: the toolkit against what a Python user would write instead, and against the limit.

``admissible benchmark [--output DIR] [--quick] [--robot CARD]`` measures, side by side in one run, on
one machine:

1. Configuration NLP solves. The toolkit (:func:`optim.solve.optimise`: SQP with DAQP and
   exact CasADi derivatives on the NLP of each active set it visits, IPOPT where the SQP
   does not converge, optimum verified) against the
   peer a user would write without it: the Pinocchio model (mass matrix by CRBA, contact
   rows from frame Jacobians), the impact by LCP enumeration, T_a by the projectors of
   :mod:`dynamics.indicators`, and ``scipy.optimize.minimize(method="SLSQP")`` with
   finite-difference gradients, on the same problems, constraints
   (:func:`optim.solve.reference_constraints`; joint limits as bounds) and starts
   (:func:`optim.starts.default_starts`).
2. Batch indicator evaluation: :mod:`dynamics.batch` (one CasADi Function mapped over
   the configurations) against a per-configuration Pinocchio + numpy loop, and both
   against a floating-point limit (operations per evaluation over the core's peak).
3. Table 5.1 end to end: ``admissible table-5-1`` as a fresh process.
4. Growth: solve time against the number of starts; sweep time against sweep size and
   workers when :mod:`studies.sweep` provides a sweep; and the sweep of the targets,
   ``admissible sweep`` over 5 x 5 x 5 angles and link lengths as a fresh process, with 1
   and with 2 workers.
5. Simulated climbs per second (:mod:`studies.benchmark.simulation`): coasting and driven
   climbs in MuJoCo against bare MuJoCo stepping of the same model and steps.
6. Start-up (:mod:`studies.benchmark.coldstart`): ``admissible evaluate`` and ``admissible
   optimise`` as fresh processes, planar and 3-D (``--robot thesis_platform``), against
   importing the numerical stack alone.

``--robot`` sets the card of the 3-D section (its build and solve rows, default the thesis
platform); the other sections measure the planar thesis platform, the only planar model.

Every time is wall-clock (``time.perf_counter``) in s; batch rows also note the process
CPU time, which tells what the cores delivered when other processes shared them. Each
row of the CSV compares a
*subject* (the toolkit path) with a *reference* (the baseline, or the floating-point
limit): ``subject_s`` and ``reference_s`` are times per item (one solve, one
configuration) and ``ratio = reference_s / subject_s`` (> 1: the subject is faster;
against the limit it is the fraction of the limit attained).
"""

from __future__ import annotations

import argparse

from admissible_energy.studies.infra.atomic import output_folder


def _cmd_benchmark(args: argparse.Namespace) -> int:
    # The measurement modules import the whole numerical stack: only when the command runs.
    from .runner import run_benchmark

    robot = getattr(args, "robot", None)
    if robot:
        from admissible_energy.dynamics.robot.card import load_card

        load_card(robot)  # a card that cannot be read is refused before anything is measured or written
    output_folder(args.output)
    md_path, csv_path = run_benchmark(args.output, args.quick, robot)
    print(f"wrote {md_path} and {csv_path}")
    return 0
