"""The machine and the installation: CPU, cores, load, Python and package versions, date,
the per-core floating-point peak (theoretical and measured), and how to run the
``admissible`` command as a fresh process."""

from __future__ import annotations

import datetime
import importlib.metadata
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

PACKAGES: dict[str, str] = {
    "casadi": "casadi", "pinocchio": "pin", "numpy": "numpy", "scipy": "scipy", "cvxpy": "cvxpy",
    "clarabel": "clarabel",
}


def _cpuinfo() -> dict[str, str]:
    """First processor's fields of /proc/cpuinfo (empty where unavailable)."""
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8")
    except OSError:
        return {}
    fields: dict[str, str] = {}
    for line in text.split("\n\n")[0].splitlines():
        key, _, value = line.partition(":")
        fields[key.strip()] = value.strip()
    return fields


def _package_version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def machine_info() -> dict[str, Any]:
    """CPU model, clock (MHz), vector units, cores, load, Python and package versions, date."""
    cpu = _cpuinfo()
    flags = set(cpu.get("flags", "").split())
    vector = "AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else "SSE2"
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count() or 1
    return {
        "cpu": cpu.get("model name", "unknown"),
        "clock_mhz": float(cpu.get("cpu MHz", "nan")),
        "vector": vector,
        "fma": "fma" in flags,
        "cores": os.cpu_count() or 1,
        "usable_cores": usable,
        "load_average": os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3,
        "python": sys.version.split()[0],
        "packages": {name: _package_version(dist) for name, dist in PACKAGES.items()},
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def theoretical_peak_flops(info: dict[str, Any]) -> float:
    """Per-core peak double-precision rate, flop/s: clock x doubles per vector x 2 (FMA)
    x 2 FMA units (assumed; server cores of this class have two)."""
    doubles = {"AVX-512": 8, "AVX2": 4, "SSE2": 2}[info["vector"]]
    fma = 2 if info["fma"] else 1
    return info["clock_mhz"] * 1e6 * doubles * fma * 2


def measured_peak_flops(n: int) -> float:
    """Single-thread numpy matmul rate (flop/s, best of 3) in a fresh process with BLAS on one thread."""
    code = (
        "import time, numpy as np\n"
        f"n = {n}\n"
        "rng = np.random.default_rng(0); a = rng.random((n, n)); b = rng.random((n, n)); a @ b\n"
        "best = min(((t := time.perf_counter()), a @ b, time.perf_counter() - t)[2] for _ in range(3))\n"
        "print(2 * n**3 / best)\n"
    )
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True, timeout=300)
    return float(out.stdout.strip())


def admissible_command() -> list[str]:
    """The ``admissible`` executable of this environment, else ``python -m admissible_energy``.

    Taken beside the running interpreter, not from PATH: another ``admissible`` earlier on
    PATH (another environment, or an unrelated program of that name) would be timed instead.
    """
    exe = Path(sys.executable).parent / "admissible"
    return [str(exe)] if exe.is_file() and _runs_this_package(exe) else [sys.executable, "-m", "admissible_energy"]


def _runs_this_package(exe: Path) -> bool:
    """Whether the console script ``exe`` calls an entry point this package has (a script
    installed from another version of the package may name one it lacks)."""
    import importlib
    import re

    try:
        found = re.search(r"^from (\S+) import (\w+)", exe.read_text(encoding="utf-8"), re.MULTILINE)
        return bool(found) and hasattr(importlib.import_module(found.group(1)), found.group(2))
    except (OSError, UnicodeDecodeError, ImportError):
        return False
