"""The disk cache of compiled Functions (:mod:`dynamics.jit`)."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from admissible_energy.dynamics import compiler, jit
from admissible_energy.dynamics.processes import remove_orphaned_folders

pytestmark = pytest.mark.skipif(bool(compiler.jit_available()), reason=compiler.jit_available() or "gcc present")


def _builder(calls: list[int]):
    def build(options: dict) -> ca.Function:
        calls.append(1)
        x = ca.SX.sym("x", 2)
        return ca.Function("cubic", [x], [ca.sumsqr(x) * x[0]], options)

    return build


def test_a_compiled_function_is_saved_and_loaded_without_compiling(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path))
    calls: list[int] = []
    first = jit.compiled("cubic", "x0*|x|^2", _builder(calls))
    assert calls == [1] and len(list(tmp_path.glob("cubic-*.so"))) == 1
    second = jit.compiled("cubic", "x0*|x|^2", _builder(calls))
    assert calls == [1], "the second call compiled again instead of loading"
    x = np.array([0.3, -2.0])
    expected = float(x @ x * x[0])
    assert float(first(x)) == pytest.approx(expected, rel=1e-15)
    assert float(second(x)) == pytest.approx(expected, rel=1e-15)


def test_a_compiled_function_is_a_library_loaded_where_it_lies(tmp_path: Path, monkeypatch) -> None:
    """A plain Function's entry is a shared library, loaded in place: a second process's
    load writes nothing (no copy into any scratch folder that another process may remove)."""
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path))
    calls: list[int] = []
    jit.compiled("cubic", "k", _builder(calls))
    before = sorted((p.name, p.stat().st_size) for p in tmp_path.rglob("*"))
    again = jit.compiled("cubic", "k", _builder(calls))
    assert calls == [1] and again.is_a("External")
    assert sorted((p.name, p.stat().st_size) for p in tmp_path.rglob("*")) == before
    assert [p.suffix for p in tmp_path.iterdir()] == [".so"]


def test_another_key_or_flags_compile_anew(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path))
    calls: list[int] = []
    jit.compiled("cubic", "a", _builder(calls))
    jit.compiled("cubic", "b", _builder(calls))
    jit.compiled("cubic", "a", _builder(calls), flags=("-O2",))
    assert calls == [1, 1, 1] and len(list(tmp_path.glob("cubic-*.so"))) == 3


def test_an_unreadable_cache_file_is_compiled_again(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path))
    calls: list[int] = []
    jit.compiled("cubic", "k", _builder(calls))
    (path,) = tmp_path.glob("cubic-*.so")
    path.write_bytes(b"half-written")
    again = jit.compiled("cubic", "k", _builder(calls))
    assert calls == [1, 1] and float(again(np.array([1.0, 1.0]))) == pytest.approx(2.0)
    assert path.stat().st_size > len(b"half-written")


def test_default_jit_follows_the_environment(monkeypatch) -> None:
    monkeypatch.setenv("ADMISSIBLE_JIT", "0")
    assert compiler.default_jit() is False
    monkeypatch.setenv("ADMISSIBLE_JIT", "1")
    assert compiler.default_jit() is True


@pytest.mark.parametrize("method", ["spawn", "forkserver"])
def test_a_pool_workers_scratch_folder_is_removed_when_it_ends(method: str) -> None:
    """Pool workers end without ``atexit``: their folder must still go (1.5 MB each)."""
    import concurrent.futures
    import multiprocessing

    # The forkserver is the toolkit's own (started once per process, single-threaded numerics):
    # a plain one started here would be the one every later process pool of this process reuses.
    from admissible_energy.studies.infra.worker_server import start_forkserver

    context = start_forkserver() if method == "forkserver" else multiprocessing.get_context(method)
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=context) as pool:
        folder = Path(pool.submit(jit._jit_folder).result())
        assert folder.is_dir() and folder != Path(jit._jit_folder())
    assert not folder.exists(), f"worker's folder {folder} outlived the worker"
    assert Path(jit._jit_folder()).is_dir(), "the parent's folder went with the worker's"


def test_folders_of_dead_processes_are_removed_and_live_ones_kept(tmp_path: Path, monkeypatch) -> None:
    import os
    import subprocess

    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    finished = subprocess.Popen(["true"])
    finished.wait()
    dead = tmp_path / f"admissible-jit-{finished.pid}-abc"
    live = tmp_path / f"admissible-jit-{os.getpid()}-abc"
    other = tmp_path / "admissible-jit-notapid-abc"
    for folder in (dead, live, other):
        folder.mkdir()
        (folder / "batch.c").write_text("int x;")
    remove_orphaned_folders(("admissible-jit-",))
    assert not dead.exists() and live.exists() and other.exists()


def _square(calls: list[int]):
    def build() -> ca.Function:
        calls.append(1)
        x = ca.SX.sym("x")
        return ca.Function("square", [x], [x * x])

    return build


def test_the_key_follows_the_code_the_libraries_and_the_flags(monkeypatch) -> None:
    """A changed code digest, CasADi or gcc version or flag names another entry; the
    arguments of the build are the rest of the key."""
    base = jit.entry_path("f", "key", ("-O1",))
    assert jit.entry_path("f", "key", ("-O1",)) == base
    assert jit.entry_path("f", "other", ("-O1",)) != base
    assert jit.entry_path("f", "key", ("-O3",)) != base
    assert jit.entry_path("f", "key", None) != base
    interpreted = jit.entry_path("f", "key", None)
    real = compiler._compiler
    monkeypatch.setattr(compiler, "_compiler", lambda path: (real(path)[0], "gcc (another) 99.1", ""))
    assert jit.entry_path("f", "key", ("-O1",)) != base
    assert jit.entry_path("f", "key", None) == interpreted, "code that is not compiled does not depend on gcc"
    monkeypatch.setattr(jit.ca, "__version__", "9.9.9")
    assert jit.entry_path("f", "key", None) != interpreted
    monkeypatch.undo()
    monkeypatch.setattr(jit, "code_version", lambda: "0.2.0+c0123456789ab")
    changed = jit.entry_path("f", "key", ("-O1",))
    assert changed != base and "-0123456789ab-" in changed.name


def test_a_changed_code_digest_builds_and_compiles_again(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path))
    calls: list[int] = []
    jit.compiled("cubic", "k", _builder(calls))
    jit.stored("square", "k", _square(calls))
    jit.compiled("cubic", "k", _builder(calls))
    jit.stored("square", "k", _square(calls))
    assert len(calls) == 2
    monkeypatch.setattr(jit, "code_version", lambda: "0.2.0+c0123456789ab")
    jit.compiled("cubic", "k", _builder(calls))
    jit.stored("square", "k", _square(calls))
    assert len(calls) == 4
    assert len(list(tmp_path.glob("cubic-*.so"))) == 2 and len(list(tmp_path.glob("square-*.casadi"))) == 2


def test_entries_of_code_states_not_used_lately_are_removed(tmp_path: Path, monkeypatch) -> None:
    """Of one name, the entries of the last KEEP_CODE_STATES states of the code used are
    kept (with the one just written); other names and other files are left alone."""
    import os

    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path))
    other = tmp_path / "cube-aaaaaaaaaaaa-0123.casadi"
    foreign = tmp_path / "square-0add01f1e054d4d8f005f77777ac8718.casadi"
    for path in (other, foreign):
        path.write_bytes(b"not ours")
    states = [f"{k:012x}" for k in range(jit.KEEP_CODE_STATES + 3)]
    for age, state in enumerate(states):
        monkeypatch.setattr(jit, "code_version", lambda state=state: f"0.2.0+c{state}")
        path = jit.entry_path("square", "k", None)
        jit.stored("square", "k", _square([]))
        os.utime(path, (1e9 + age, 1e9 + age))
    monkeypatch.setattr(jit, "code_version", lambda: f"0.2.0+c{states[1]}")
    jit.stored("square", "k", _square([]))  # an old state used again: now among the last
    kept = sorted(p.name.split("-")[1] for p in tmp_path.glob("square-*-*.casadi"))
    assert kept == sorted([states[1], *states[-(jit.KEEP_CODE_STATES - 1):]])
    assert other.exists() and foreign.exists()


def test_nothing_is_kept_where_the_cache_is_off(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", "0")
    monkeypatch.chdir(tmp_path)
    calls: list[int] = []
    first, second = jit.stored("square", "k", _square(calls)), jit.stored("square", "k", _square(calls))
    assert calls == [1, 1] and float(first(3.0)) == float(second(3.0)) == 9.0
    assert list(tmp_path.iterdir()) == []


def test_an_entry_whose_load_fails_once_is_read_again_not_built(tmp_path: Path, monkeypatch) -> None:
    """A compiled entry's library is written back into the folder of the process that compiled
    it, which any other process may remove as an orphan at that moment: a load that fails is
    tried again before the entry is built anew; one that always fails is built again."""
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path))
    calls: list[int] = []
    jit.stored("square", "k", _square(calls))
    assert len(calls) == 1
    real = jit.ca.Function.load
    failures = iter([True] * (jit.LOAD_ATTEMPTS - 1))

    def flaky(path: str) -> ca.Function:
        if next(failures, False):
            raise RuntimeError("Cannot load shared library (its folder was removed)")
        return real(path)

    monkeypatch.setattr(jit.ca.Function, "load", staticmethod(flaky))
    f = jit.stored("square", "k", _square(calls))
    assert len(calls) == 1 and float(f(3.0)) == 9.0
    monkeypatch.setattr(jit.ca.Function, "load", staticmethod(lambda path: (_ for _ in ()).throw(RuntimeError("bad"))))
    assert float(jit.stored("square", "k", _square(calls))(2.0)) == 4.0
    assert len(calls) == 2


def _keyed(value: float):
    def build(options: dict) -> ca.Function:
        x = ca.SX.sym("x")
        return ca.Function("keyed", [x], [value * x], options)

    return build


def test_without_a_cache_each_key_gets_its_own_library(monkeypatch) -> None:
    """With nothing kept, two Functions of one name and two keys are two libraries: a
    library once loaded at a path is what every later load there returns."""
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", "0")
    two, three = jit.compiled("keyed", "2", _keyed(2.0)), jit.compiled("keyed", "3", _keyed(3.0))
    assert float(two(1.0)) == 2.0 and float(three(1.0)) == 3.0


def test_an_unwritable_cache_compiles_for_the_process_alone(tmp_path: Path, monkeypatch) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(blocker / "cache"))
    f = jit.compiled("keyed", "5", _keyed(5.0))
    assert f.is_a("External") and float(f(2.0)) == 10.0


def test_a_library_cut_short_is_compiled_again_not_loaded(tmp_path: Path, monkeypatch) -> None:
    """dlopen maps a truncated library and faults on it: the loader checks the length first."""
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path))
    calls: list[int] = []
    jit.compiled("cubic", "k", _builder(calls))
    (path,) = tmp_path.glob("cubic-*.so")
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    again = jit.compiled("cubic", "k", _builder(calls))
    assert calls == [1, 1] and float(again(np.array([1.0, 1.0]))) == pytest.approx(2.0)
