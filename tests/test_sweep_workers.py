"""The sweep's workers: what their forkserver imports before it forks them."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest

from admissible_energy.studies import cli
from admissible_energy.studies.infra import worker_server
from admissible_energy.studies.sweep_point import run_line


@pytest.mark.parametrize(("argv", "expected"), [
    (["sweep", "--angles", "30", "--output", "x"], "admissible_energy.studies.sweep_point"),
    (["sweep", "--backend", "processes", "--angles", "30"], "admissible_energy.studies.sweep_point"),
    (["sweep", "--backend=serial", "--angles", "30"], None),
    (["sweep", "--backend", "dask", "--angles", "30"], None),
    (["sweep", "--help"], None),
])
def test_a_process_sweep_starts_its_forkserver_with_the_module_of_its_task(monkeypatch, argv, expected) -> None:
    """The command line starts the forkserver before it imports the sweep, preloading the
    module of the task the workers run (run_line's), not the sweep's own."""
    started: list[str | None] = []
    monkeypatch.setattr(worker_server, "start_forkserver", lambda module=None, extra=(): started.append(module))
    cli._start_sweep_workers_early(argv)
    assert started == ([] if expected is None else [expected])
    assert run_line.__module__ == "admissible_energy.studies.sweep_point"


def test_every_preloaded_module_exists() -> None:
    """The forkserver skips a preload it cannot import without a word: a misspelt name
    would silently move its imports into every worker."""
    for name in worker_server.WORKER_PRELOAD:
        assert importlib.util.find_spec(name) is not None, name
    assert "admissible_energy._version" in worker_server.WORKER_PRELOAD


def test_the_task_module_imports_neither_the_sweep_nor_the_command_line() -> None:
    """What the forkserver preloads for a sweep (the task's module) leaves out the sweep's
    bookkeeping and the command line, which no worker runs."""
    code = ("import sys\nimport admissible_energy.studies.sweep_point\n"
            "print(' '.join(m for m in ('admissible_energy.studies.sweep', 'admissible_energy.studies.cli', "
            "'admissible_energy.studies.sweep_meta', 'argparse') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == ""
