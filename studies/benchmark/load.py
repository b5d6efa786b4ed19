"""What else the machine was doing, and what the cores delivered: the load average, the
share of CPU time the hypervisor stole (from ``/proc/stat``), the CPU time of a command's
whole process tree, and the machine's two-process capacity measured by a CPU-bound loop.

The machine is shared: every figure of a run is read beside the load it ran under.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Sequence

#: ``/proc/stat`` cpu fields: user nice system idle iowait irq softirq steal.
_IDLE, _IOWAIT, _STEAL = 3, 4, 7


def _cpu_counters() -> list[int] | None:
    """The aggregate ``cpu`` line of ``/proc/stat`` (clock ticks), ``None`` where unreadable."""
    try:
        first = Path("/proc/stat").read_text(encoding="utf-8").splitlines()[0].split()
    except (OSError, IndexError):
        return None
    return [int(x) for x in first[1:9]] if first and first[0] == "cpu" and len(first) >= 9 else None


@dataclasses.dataclass(frozen=True)
class Snapshot:
    """The machine's load at one moment."""

    load: tuple[float, float, float]
    counters: list[int] | None


def snapshot() -> Snapshot:
    """The load average (1, 5, 15 min) and the CPU counters now."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    return Snapshot(tuple(load), _cpu_counters())


def between(start: Snapshot, end: Snapshot) -> dict[str, Any]:
    """Load average at both ends; stolen and busy shares of all cores' time in between
    (NaN where ``/proc/stat`` is unreadable); busy counts every process on the machine."""
    steal = busy = math.nan
    if start.counters and end.counters:
        delta = [b - a for a, b in zip(start.counters, end.counters)]
        total = sum(delta)
        if total > 0:
            steal = delta[_STEAL] / total
            busy = 1.0 - (delta[_IDLE] + delta[_IOWAIT]) / total
    return {"load_start": start.load, "load_end": end.load, "steal": steal, "busy": busy}


def load_text(load: dict[str, Any]) -> str:
    """One phrase: load average (1 min) at start and end, steal and busy shares."""
    # NaN: /proc/stat unreadable, or the section too short for its counters to move.
    steal = f"{load['steal']:.1%}" if math.isfinite(load["steal"]) else "n/a"
    busy = f"{load['busy']:.0%}" if math.isfinite(load["busy"]) else "n/a"
    return (f"load {load['load_start'][0]:.2f} -> {load['load_end'][0]:.2f}, steal {steal}, all cores busy "
            f"{busy}")


def process_tree_cpu_s(pid: int) -> float:
    """CPU time (s) of process ``pid`` and of its children it has reaped (``/proc``); NaN
    where unreadable."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text(encoding="utf-8").rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return math.nan
    # After the name: state is field 3; utime, stime, cutime, cstime are fields 14-17.
    return sum(int(fields[i]) for i in range(11, 15)) / os.sysconf("SC_CLK_TCK")


#: Runs a command as the reaper of every process it leaves (PR_SET_CHILD_SUBREAPER), so
#: that the forkserver and workers of a sweep are reaped here and their CPU time counted.
_REAPER = """
import ctypes, json, os, resource, subprocess, sys, time
ok = ctypes.CDLL(None, use_errno=True).prctl(36, 1, 0, 0, 0) == 0
t0 = time.perf_counter()
try:
    code = subprocess.call(sys.argv[3:], timeout=float(sys.argv[2]))
except subprocess.TimeoutExpired:
    code = None
wall = time.perf_counter() - t0
while True:
    try:
        os.wait()
    except ChildProcessError:
        break
use = resource.getrusage(resource.RUSAGE_CHILDREN)
with open(sys.argv[1], "w") as f:
    json.dump({"wall_s": wall, "cpu_s": use.ru_utime + use.ru_stime if ok else None, "code": code}, f)
"""


@dataclasses.dataclass(frozen=True)
class MeasuredRun:
    """A fresh-process command's wall time (until it exits), the CPU time of its whole
    process tree (NaN where not measurable), exit code (``None``: timed out) and stderr."""

    wall_s: float
    cpu_s: float
    code: int | None
    stderr: str


def installed_byte_code(pyc: str) -> dict[str, str]:
    """This process's environment for a fresh command whose byte code is kept in the folder
    ``pyc`` (``PYTHONPYCACHEPREFIX``) even where the environment forbids writing it
    (``PYTHONDONTWRITEBYTECODE``): as for an installed package, whose byte code is written at
    installation, the command compiles the toolkit's sources once (in an untimed first run),
    not in every timed one; nothing is written beside the source."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = pyc
    return env


def run_measured(command: Sequence[str], timeout_s: float, env: dict[str, str] | None = None) -> MeasuredRun:
    """Run ``command`` (its output captured; environment ``env``, default this process's),
    timing its wall and process-tree CPU time."""
    with tempfile.TemporaryDirectory(prefix="admissible-cpu-") as tmp:
        record = Path(tmp) / "run.json"
        done = subprocess.run([sys.executable, "-c", _REAPER, str(record), str(timeout_s), *command],
                              capture_output=True, text=True, timeout=timeout_s + 60.0, env=env)
        measured = json.loads(record.read_text(encoding="utf-8"))
    cpu = measured["cpu_s"]
    return MeasuredRun(measured["wall_s"], math.nan if cpu is None else cpu, measured["code"], done.stderr)


#: A CPU-bound loop with no memory traffic (prints its wall time): what one core delivers.
_LOOP = """
import time
t0 = time.perf_counter()
x = 0
for i in range({n}):
    x += i * i
print(time.perf_counter() - t0)
"""
CALIBRATION_LOOP_N = 4_000_000


def loop_capacity(repeats: int, n: int = CALIBRATION_LOOP_N) -> dict[str, float]:
    """The machine's two-process capacity now: the loop alone, then two copies at once,
    alternately ``repeats`` times, the minimum of each kept; ``capacity`` = 2 alone /
    together (2 on two free cores, 1 when the other processes leave one core's worth)."""
    command = [sys.executable, "-c", _LOOP.format(n=n)]
    alone, together = [], []
    for _ in range(repeats):
        alone.append(float(subprocess.run(command, capture_output=True, text=True, check=True).stdout))
        pair = [subprocess.Popen(command, stdout=subprocess.PIPE, text=True) for _ in range(2)]
        together.append(max(float(p.communicate()[0]) for p in pair))
    return {"alone_s": min(alone), "together_s": min(together), "capacity": 2 * min(alone) / min(together),
            "measured_at": time.time()}
