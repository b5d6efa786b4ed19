"""The ``admissible`` command line.

Every subcommand reports bad input and failed runs as one line on stderr,
``admissible: error: ...``, with exit code 2 for bad input and 1 for a failed or
infeasible optimisation or a run that failed for another reason (a full disk, a figure
that could not be drawn); no traceback. Output cut short by a closed pipe (``| head``)
ends quietly with exit code 141, as a process stopped by SIGPIPE. Ctrl-C (SIGINT) and
SIGTERM both end a command in order: one line, ``admissible: interrupted; finished
results are kept``, the workers shut down and the temporary files and folders removed,
and exit code 128 plus the signal's number (130, 143); a second signal ends it at once
(:mod:`studies.infra.interrupts`), and so does one while the command loads or exits. A run
that fails or is refused removes the output folders it made that are still empty.
"""

from __future__ import annotations

import argparse
import errno
import os
import math
import re
import signal
import sys
from typing import NoReturn, Sequence

from admissible_energy.dynamics.errors import AdmissibleError, InputError, RunError, SolveError


EXIT_INPUT = 2
EXIT_FAILED = 1
EXIT_PIPE = 141
#: OS errors that are the machine's fault (exit 1), not the input's.
_RUNTIME_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EFBIG, errno.ENOMEM, errno.EMFILE, errno.ENFILE)


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block) and exit code 2."""

    def error(self, message: str) -> NoReturn:
        sys.stderr.write(f"admissible: error: {message}\n")
        raise SystemExit(EXIT_INPUT)

    def parse_known_args(self, args: Sequence[str] | None = None,  # type: ignore[override]
                         namespace: argparse.Namespace | None = None) -> tuple[argparse.Namespace, list[str]]:
        """Parse, then refuse an option given an empty value (:func:`studies.cli.commands.blank_option`):
        every option of every subcommand, instead of each command treating "" as unset."""
        from .commands import blank_option

        parsed, extras = super().parse_known_args(args, namespace)
        for action in self._actions:
            problem = blank_option(action, getattr(parsed, action.dest, None))
            if problem:
                self.error(problem)
        return parsed, extras


def parse_q_deg(text: str) -> list[float]:
    """``"RE,RS,FS,FE"`` in degrees to a list of 4 floats."""
    from admissible_energy.dynamics.plausibility import check_joint_value

    parts = [s.strip() for s in text.split(",")]
    if len(parts) != 4:
        raise InputError(f"--q needs 4 comma-separated joint angles RE,RS,FS,FE in degrees, got {len(parts)}: {text!r}")
    values = []
    for name, part in zip(("RE", "RS", "FS", "FE"), parts):
        try:
            value = float(part)
        except ValueError:
            raise InputError(f"--q value for {name} is {part!r}; it must be a number of degrees") from None
        if not math.isfinite(value):
            raise InputError(f"--q value for {name} is {part!r}; it must be a finite number of degrees")
        check_joint_value(f"--q value for {name}", value, given_in="deg")
        values.append(value)
    return values


def check_angle_deg(value: float, option: str = "--angle") -> float:
    """Obstacle angle in degrees, within :data:`dynamics.parameters.ANGLE_RANGE_DEG`."""
    from admissible_energy.dynamics.plausibility import check_angle_deg as check

    return check(value, option)


def check_speed(value: float | None, option: str = "--speed") -> float | None:
    """Approach speed in m/s, within the range of :func:`dynamics.plausibility.check_speed`,
    or None for the platform's (or card's)."""
    from admissible_energy.dynamics.plausibility import check_speed as check

    return None if value is None else check(value, option)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand (:mod:`studies.cli.commands`: declared without
    importing the modules that run them)."""
    from .commands import add_commands, run_in

    parser = _Parser(prog="admissible", description="Admissible kinetic energy of wheeled robots meeting a slope.")
    parser.add_argument("-V", "--version", action="store_true",
                        help="print the versions of the toolkit and of the solvers it uses, then exit")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    add_commands(sub, {name: run_in("cli.indicator_commands", f"_cmd_{name}") for name in ("evaluate", "urdf", "optimise")})
    return parser


#: A value argparse would take for an option: a negative number, a comma-separated list of
#: numbers or a START:STOP:COUNT range.
_NEGATIVE_VALUE = re.compile(r"^-((\d|\.\d)[\d.,:eE+\- ]*|inf|infinity|nan)$", re.IGNORECASE)


def _attach_negative_values(argv: list[str]) -> list[str]:
    """Write ``--opt -1,2`` as ``--opt=-1,2``: argparse reads a lone ``-1,2`` as an option."""
    out: list[str] = []
    for token in argv:
        if out and out[-1].startswith("--") and "=" not in out[-1] and _NEGATIVE_VALUE.match(token):
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


def _start_sweep_workers_early(argv: list[str]) -> None:
    """For a sweep on the process backend, or a calibration, start the workers' forkserver
    before this process imports the toolkit: its own imports of the numerical stack (about
    0.7 s) then overlap this process's (about 0.45 s) instead of following them."""
    # From the worker server itself, not the backends: their process pools (concurrent.futures)
    # are imported while the server imports the numerical stack.
    if argv[:1] == ["calibrate"] and "-h" not in argv and "--help" not in argv:
        from admissible_energy.studies.infra.worker_server import QP_PRELOAD, start_forkserver

        # The calibration's checks evaluate through the impact QP.
        start_forkserver("admissible_energy.optim.calibration.tasks", QP_PRELOAD)
        return
    if argv[:1] != ["sweep"] or "-h" in argv or "--help" in argv:
        return
    backend = "processes"
    for i, token in enumerate(argv):
        if token == "--backend" and i + 1 < len(argv):
            backend = argv[i + 1]
        elif token.startswith("--backend="):
            backend = token.split("=", 1)[1]
    if backend == "processes":
        from admissible_energy.studies.infra.worker_server import start_forkserver

        # The module of the sweep's task (run_line), not the sweep's own: the workers need
        # neither the command line nor the table's bookkeeping.
        start_forkserver("admissible_energy.studies.sweep_point")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``admissible`` command; returns the exit code.

    ``argv`` None: the command of this process (``sys.argv``), whose exit handlers then
    run with SIGINT and SIGTERM ending the process at once
    (:func:`studies.infra.interrupts.end_now_on_signal`), and the interpreter's finalisation
    after them ignores both (:func:`studies.infra.interrupts.ignore_signals_after_exit_handlers`).
    """
    try:
        from admissible_energy.studies.infra.interrupts import ignore_signals_after_exit_handlers, terminate_as_interrupt

        if argv is None:
            ignore_signals_after_exit_handlers()
        with terminate_as_interrupt(then_end_at_once=argv is None):
            code = _main(sys.argv[1:] if argv is None else list(argv))
    except KeyboardInterrupt as exc:
        # Ctrl-C before the command's own handling began (nothing of it runs yet).
        code = _interrupted(exc)
    return code


def _interrupted(exc: KeyboardInterrupt) -> int:
    """The interrupted line (once) and the exit code, 128 plus the signal's number."""
    from admissible_energy.studies.infra.interrupts import report_interrupt

    return report_interrupt(getattr(exc, "signum", signal.SIGINT))


def _complete_interrupted_sets(args: argparse.Namespace) -> None:
    """Complete a set of calibration files an interrupted run left half installed, before
    the command reads one of them (:mod:`studies.infra.file_set`)."""
    from admissible_energy.studies.infra.file_set import complete_for_reading, files_read_by

    written = complete_for_reading(files_read_by(args))
    if written:
        sys.stderr.write(f"admissible: completed the set of calibration files of an interrupted run: "
                         f"{', '.join(map(str, written))}\n")


def _main(argv: list[str]) -> int:
    try:
        from admissible_energy.dynamics.environment import check_environment

        _tolerant_streams()
        if argv in (["--version"], ["-V"]):
            from admissible_energy.studies.infra.provenance import engine_line, version_lines

            print("\n".join([*version_lines(), engine_line()]))
            sys.stdout.flush()
            return 0
        check_environment()
        _start_sweep_workers_early(argv)
        args = build_parser().parse_args(_attach_negative_values(argv))
        _complete_interrupted_sets(args)
        from admissible_energy.studies.infra.atomic import empty_folders_removed_on_failure

        with empty_folders_removed_on_failure():
            code = int(args.func(args))
        sys.stdout.flush()
        return code
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_PIPE
    except SolveError as exc:
        return write_error(f"{exc} (status: {exc.status})", EXIT_FAILED)
    except RunError as exc:
        return write_error(str(exc), EXIT_FAILED)
    except AdmissibleError as exc:
        return write_error(str(exc), EXIT_INPUT)
    except MemoryError:
        return write_error("out of memory; use a smaller grid or fewer starts", EXIT_FAILED)
    except ImportError as exc:
        return write_error(f"a library failed to load ({exc}); check the installation and the memory limits",
                           EXIT_FAILED)
    except OSError as exc:
        where = f" {exc.filename}" if exc.filename else ""
        code = EXIT_FAILED if exc.errno in _RUNTIME_ERRNOS else EXIT_INPUT
        return write_error(f"cannot access{where}: {exc.strerror or exc}", code)
    except KeyboardInterrupt as exc:
        return _interrupted(exc)


def _tolerant_streams() -> None:
    """Text that the terminal's encoding cannot show (a platform name in another script)
    is escaped, not a crash."""
    for stream in (sys.stdout, sys.stderr):
        reconfigure = getattr(stream, "reconfigure", None)
        if reconfigure is not None:
            try:
                reconfigure(errors="backslashreplace")
            except (ValueError, OSError):
                pass


def write_error(message: str, code: int, prefix: str = "admissible: error: ") -> int:
    """Write ``message`` to stderr as one line (its whitespace runs made single spaces) after
    ``prefix``, and return ``code`` (the exit status; ``0`` with a warning's prefix)."""
    line = " ".join(message.split())
    try:
        sys.stderr.write(f"{prefix}{line}\n")
        sys.stderr.flush()
    except (BrokenPipeError, OSError):
        pass
    return code


def _silence_stdout() -> None:
    """After a closed pipe, send what is left of stdout nowhere, so that flushing it at
    exit raises nothing more."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass

