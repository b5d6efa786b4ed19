"""Section 8: start-up. ``admissible evaluate`` and ``admissible optimise`` as fresh processes,
planar and 3-D (``--robot thesis_platform``: the card's model, its impact by Clarabel).

Each command runs once first (its byte code and its CasADi Functions are then on disk, as
after the first run on a machine), then ``repeats`` times; the median wall and CPU time
of those runs is reported, beside importing the numerical stack alone (casadi, pinocchio,
numpy), which no command can undercut. The toolkit's byte code goes to a temporary folder
(``PYTHONPYCACHEPREFIX``) even where the environment forbids writing it
(``PYTHONDONTWRITEBYTECODE``), as for an installed package, whose byte code is written
at installation; nothing is written beside the source. One more run with ``-X
importtime`` lists what the command imports of the libraries it should not need.
"""

from __future__ import annotations

import math
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Sequence

from .load import installed_byte_code
from .machine import admissible_command
from .records import Row, Section

#: The commands timed, by name, and the wall time each must start, run and end within, s.
COMMANDS: dict[str, tuple[tuple[str, ...], float]] = {
    "evaluate": (("evaluate", "--q", "45,45,-45,-45", "--angle", "25"), 0.45),
    "optimise": (("optimise", "--objective", "max", "--angle", "40"), 0.6),
    "evaluate_3d": (("evaluate", "--robot", "thesis_platform", "--q", "default", "--angle", "35"), 0.8),
    "optimise_3d": (("optimise", "--robot", "thesis_platform", "--objective", "max", "--angle", "35"), 1.5),
}
#: Importing the numerical stack alone: the floor of every command's start-up.
STACK = ("-c", "import casadi, pinocchio, numpy")
#: Libraries a planar evaluation or optimisation does not use.
FOREIGN = ("clarabel", "cvxpy", "scipy.sparse", "mujoco", "matplotlib", "pandas", "dask")
#: Of :data:`FOREIGN`, what a 3-D command uses: Clarabel solves its impact QP.
USED_IN_3D = ("clarabel",)


def _run(command: Sequence[str], env: dict[str, str], timeout_s: float) -> tuple[float, float, str]:
    """Wall and CPU time (s) of one fresh process, and why it failed ("" if it did not)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    try:
        done = subprocess.run(list(command), capture_output=True, text=True, env=env, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return math.nan, math.nan, f"timed out after {timeout_s:g} s"
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
        return math.nan, math.nan, f"exit code {done.returncode}: {last}"
    return wall, cpu, ""


def _timed(command: Sequence[str], env: dict[str, str], repeats: int, timeout_s: float) -> dict:
    """Medians over ``repeats`` runs after a first one."""
    first = _run(command, env, timeout_s)
    runs = [_run(command, env, timeout_s) for _ in range(repeats)] if not first[2] else [first]
    failed = next((r[2] for r in runs if r[2]), "")
    walls, cpus = [r[0] for r in runs], [r[1] for r in runs]
    return {"wall_s": math.nan if failed else statistics.median(walls),
            "cpu_s": math.nan if failed else statistics.median(cpus),
            "min_wall_s": math.nan if failed else min(walls), "runs": len(runs), "failed": failed,
            "first_wall_s": first[0]}


def _imported(argv: Sequence[str], env: dict[str, str], timeout_s: float) -> list[str]:
    """The :data:`FOREIGN` libraries ``admissible argv`` imports (by ``-X importtime``) that
    it does not use (:data:`USED_IN_3D` for a ``--robot`` command)."""
    command = [sys.executable, "-X", "importtime", "-m", "admissible_energy", *argv]
    done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=timeout_s)
    names = {line.rsplit("|", 1)[-1].strip() for line in done.stderr.splitlines() if line.startswith("import time:")}
    used = USED_IN_3D if "--robot" in argv else ()
    return [name for name in FOREIGN if name in names and name not in used]


def coldstart_section(repeats: int, timeout_s: float = 120.0) -> Section:
    """Fresh-process times of :data:`COMMANDS` and of importing :data:`STACK`."""
    with tempfile.TemporaryDirectory(prefix="admissible-pyc-") as pyc:
        env = installed_byte_code(pyc)
        stack = _timed([sys.executable, *STACK], env, repeats, timeout_s)
        measured = {}
        for name, (argv, target_s) in COMMANDS.items():
            measured[name] = {**_timed([*admissible_command(), *argv], env, repeats, timeout_s),
                              "foreign": _imported(argv, env, timeout_s), "target_s": target_s,
                              "command": f"admissible {' '.join(argv)}"}
    rows = [Row("cold_start_stack", "import casadi, pinocchio, numpy (fresh process)", "python -c", 1,
                stack["wall_s"], note=_note(stack))]
    for name, m in measured.items():
        note = _note(m) + (f"; imports {', '.join(m['foreign'])}" if m["foreign"] else "")
        rows.append(Row(f"cold_start_{name}", f"{m['command']} (fresh process)", f"admissible {name}", 1,
                        m["wall_s"], "import casadi, pinocchio, numpy", 1, stack["wall_s"], note=note))
    return Section(rows, _markdown(measured, stack), {"commands": measured, "stack": stack})


def _note(m: dict) -> str:
    if m["failed"]:
        return f"not available: {m['failed']}"
    return (f"median of {m['runs']} runs after a first ({m['first_wall_s']:.2f} s); CPU {m['cpu_s']:.3f} s; "
            f"fastest {m['min_wall_s']:.3f} s")


def _markdown(measured: dict, stack: dict) -> str:
    lines = ["## 8. Start-up", "",
             "Each command as a fresh process, after a first run (byte code and CasADi Functions on disk, as after "
             "the first run on the machine); median wall and CPU time of the runs that follow. Importing the "
             "numerical stack alone is the floor no command undercuts. Libraries a planar command does not use "
             f"({', '.join(FOREIGN)}; a 3-D command solves its impact with {', '.join(USED_IN_3D)}) are listed "
             "where it imports them.", "",
             "| command | wall (s) | CPU (s) | target (s) | imports it should not need |", "|---|---|---|---|---|",
             f"| `python -c \"{STACK[1]}\"` | {stack['wall_s']:.3f} | {stack['cpu_s']:.3f} | | |"]
    for m in measured.values():
        lines.append(f"| `{m['command']}` | {m['wall_s']:.3f} | {m['cpu_s']:.3f} | {m['target_s']:g} | "
                     f"{', '.join(m['foreign']) or 'none'} |")
    lines.append("")
    return "\n".join(lines)
