"""The benchmark's measuring parts on their own: the IPOPT fallback count, the competent
batch baseline, the load and steal shares, and the process-tree CPU time."""

from __future__ import annotations

import math
import os
import sys

import numpy as np
import pytest

from admissible_energy.dynamics.platform import load_platform


def test_fallback_count_counts_solves_that_tried_a_second_solver() -> None:
    """Every solve counts; one in which IPOPT ran (after the SQP, or alone) is a fallback too."""
    from types import SimpleNamespace
    from unittest import mock

    from admissible_energy.optim import nlp
    from admissible_energy.studies.benchmark.fallbacks import counting_solves

    runs = iter([(("sqpmethod", "Solve_Succeeded"),),
                 (("sqpmethod", "Maximum_Iterations_Exceeded"), ("ipopt", "Solve_Succeeded")),
                 (("ipopt", "Solve_Succeeded"),), (("sqpmethod", "Solve_Succeeded"),)])
    fake = lambda *a, **k: SimpleNamespace(attempts=next(runs))  # noqa: E731 - a stand-in solver
    with mock.patch.object(nlp, "solve_in_turn", fake), counting_solves() as count:
        for _ in range(4):
            nlp.solve_in_turn(None, (), ())
    assert (count.solves, count.fallbacks) == (4, 2)
    assert count.text() == "2 of 4"


def test_fallback_count_sees_a_real_optimisation() -> None:
    """A planar optimisation inside the block is counted (every NLP solve it makes)."""
    from admissible_energy.optim.solve import optimise
    from admissible_energy.studies.benchmark.fallbacks import counting_solves

    with counting_solves() as count:
        optimise(load_platform(), "max", math.radians(35.0), n_starts=2, screen=False)
    assert count.solves >= 2 and 0 <= count.fallbacks <= count.solves


def test_competent_batch_baseline_agrees_with_the_toolkit() -> None:
    """The vectorised baseline's T_a equals the toolkit's closed form on random configurations."""
    import casadi as ca

    from admissible_energy.dynamics.batch import mapped_function
    from admissible_energy.studies.benchmark.batch import random_configurations
    from admissible_energy.studies.benchmark.batch_peer import vectorised_ta

    platform = load_platform()
    q = random_configurations(platform, 40)
    _, _, values = vectorised_ta(platform, q, 35.0)
    f = mapped_function(len(q), 1, "Ta", platform.convention, False)
    toolkit = np.ravel(f(ca.DM(q.T), platform.vector(), math.radians(35.0), platform.speed_m_s).full())
    both = np.isfinite(values) & np.isfinite(toolkit)
    assert both.sum() >= 30
    np.testing.assert_allclose(values[both], toolkit[both], rtol=1e-9, atol=1e-12)


def test_steal_and_busy_shares_come_from_the_counters_between_two_snapshots() -> None:
    from admissible_energy.studies.benchmark.load import Snapshot, between, load_text

    # user nice system idle iowait irq softirq steal
    a = Snapshot((1.0, 1.0, 1.0), [100, 0, 0, 100, 0, 0, 0, 0])
    b = Snapshot((2.0, 1.0, 1.0), [160, 0, 0, 120, 0, 0, 0, 20])
    load = between(a, b)
    assert load["steal"] == pytest.approx(0.2) and load["busy"] == pytest.approx(0.8)
    assert "steal 20.0%" in load_text(load) and "1.00 -> 2.00" in load_text(load)
    assert math.isnan(between(a, Snapshot((1.0,) * 3, None))["steal"])


def test_a_commands_cpu_time_includes_what_its_orphans_ran() -> None:
    """A command whose child outlives it (as a sweep's forkserver and workers do) still has
    that child's CPU time counted."""
    from admissible_energy.studies.benchmark.load import process_tree_cpu_s, run_measured

    orphan = ("import subprocess, sys; subprocess.Popen([sys.executable, '-c', "
              "'import time\\nt = time.process_time()\\nwhile time.process_time() - t < 1.0: pass'])")
    run = run_measured([sys.executable, "-c", orphan], 60.0)
    assert run.code == 0
    assert run.cpu_s >= 1.0
    assert process_tree_cpu_s(os.getpid()) > 0


def test_a_timed_command_keeps_its_byte_code_where_the_environment_forbids_writing_it(monkeypatch, tmp_path) -> None:
    """The sweep and start-up sections time commands as an installed package runs them: its
    byte code in a folder of the benchmark's (written by the first run, read by the next),
    whatever PYTHONDONTWRITEBYTECODE says; nothing beside the source."""
    from admissible_energy.studies.benchmark.load import installed_byte_code, run_measured

    monkeypatch.setenv("PYTHONDONTWRITEBYTECODE", "1")
    env = installed_byte_code(str(tmp_path / "pyc"))
    assert env["PYTHONPYCACHEPREFIX"] == str(tmp_path / "pyc") and "PYTHONDONTWRITEBYTECODE" not in env
    module = tmp_path / "src" / "timed_module.py"
    module.parent.mkdir()
    module.write_text("VALUE = 1\n", encoding="utf-8")
    command = [sys.executable, "-c", f"import sys; sys.path.insert(0, {str(module.parent)!r}); import timed_module"]
    assert run_measured(command, 60.0, env).code == 0
    assert list((tmp_path / "pyc").rglob("timed_module*.pyc"))
    assert not (module.parent / "__pycache__").exists()
    assert run_measured(command, 60.0).code == 0  # this process's environment: nothing written
    assert len(list((tmp_path / "pyc").rglob("timed_module*.pyc"))) == 1
    assert not (module.parent / "__pycache__").exists()


def test_a_console_script_of_another_version_is_not_timed(tmp_path) -> None:
    """The ``admissible`` script beside the interpreter is timed only if it calls an entry
    point this package has; one installed from another version falls back to ``-m``."""
    from admissible_energy.studies.benchmark.machine import _runs_this_package

    ours, other = tmp_path / "ours", tmp_path / "other"
    ours.write_text("import sys\nfrom admissible_energy.studies.cli import main\nsys.exit(main())\n", encoding="utf-8")
    other.write_text("import sys\nfrom admissible_energy.__main__ import no_such_entry\n", encoding="utf-8")
    assert _runs_this_package(ours)
    assert not _runs_this_package(other)
    assert not _runs_this_package(tmp_path / "missing")


def test_a_peer_whose_verification_is_skipped_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """One problem, the exact peer, the rows the benchmark writes: the real run passes the
    check; a planted peer whose verification runs outside its timer (its verdict with the
    time of an empty block) is refused, as is one that claims an optimum nothing judged."""
    import time

    from admissible_energy.dynamics.errors import RunError
    from admissible_energy.optim.starts import default_starts
    from admissible_energy.studies.benchmark import nlp
    from admissible_energy.studies.benchmark.checks import check_peer_times
    from admissible_energy.studies.benchmark.sizes import QUICK
    from admissible_energy.studies.benchmark.solves import Problem, Verdict

    platform = load_platform()
    problem = Problem("max", 35.0)
    starts = default_starts(platform, 2)
    monkeypatch.setattr(nlp, "peer_names", lambda jit: ["exact"])
    judge = nlp.judge_row(platform, problem, repeats=5)
    rows = nlp._problem_rows(platform, problem, starts, QUICK, False)
    check_peer_times([*rows, judge], ["exact"])
    with pytest.raises(RunError, match="no timed judgement"):
        check_peer_times(rows, ["exact"])
    real = nlp.verify_best

    def outside_the_timer(platform, problem, outcomes):
        verdict = real(platform, problem, outcomes)
        t0 = time.perf_counter()
        return Verdict(verdict.value_J, time.perf_counter() - t0, verdict.judged)

    monkeypatch.setattr(nlp, "verify_best", outside_the_timer)
    skipped = nlp._problem_rows(platform, problem, starts, QUICK, False)
    with pytest.raises(RunError, match="it is not in its time"):
        check_peer_times([*skipped, judge], ["exact"])

    def nothing_judged(platform, problem, outcomes):
        verdict = real(platform, problem, outcomes)
        return Verdict(verdict.value_J, verdict.time_s, 0)

    monkeypatch.setattr(nlp, "verify_best", nothing_judged)
    unjudged = nlp._problem_rows(platform, problem, starts, QUICK, False)
    with pytest.raises(RunError, match="0 solutions judged"):
        check_peer_times([*unjudged, judge], ["exact"])
