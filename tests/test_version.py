"""The toolkit's version changes with its code and with nothing else."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from admissible_energy import _version

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def package_copy(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The package's shipped files copied to a folder of their own."""
    root = Path(_version.__file__).resolve().parent
    copy = tmp_path_factory.mktemp("package")
    for path in _version.shipped_files(root):
        target = copy / path.relative_to(root)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, target)
    return copy


def test_the_version_is_the_release_and_a_digest_of_the_code(package_copy: Path) -> None:
    release, _, local = _version.version(package_copy).partition("+")
    assert release == _version.RELEASE and local.startswith("c") and len(local) == 13
    assert _version.version(package_copy) == _version.__version__


def test_a_change_of_one_module_changes_the_version(package_copy: Path) -> None:
    before = _version.version(package_copy)
    module = package_copy / "optim" / "solve.py"
    text = module.read_text(encoding="utf-8")
    module.write_text(text + "\n# changed\n", encoding="utf-8")
    try:
        assert _version.version(package_copy) != before
    finally:
        module.write_text(text, encoding="utf-8")
    assert _version.version(package_copy) == before


def test_a_change_of_shipped_data_changes_the_version(package_copy: Path) -> None:
    before = _version.version(package_copy)
    card = package_copy / "dynamics" / "descriptions" / "rocker_bogie" / "card.toml"
    text = card.read_bytes()
    card.write_bytes(text + b"\n")
    try:
        assert _version.version(package_copy) != before
    finally:
        card.write_bytes(text)


def test_files_that_are_not_shipped_leave_the_version_alone(package_copy: Path) -> None:
    before = _version.version(package_copy)
    (package_copy / "README.md").write_text("notes\n", encoding="utf-8")
    cache = package_copy / "optim" / "__pycache__"
    cache.mkdir(exist_ok=True)
    (cache / "solve.cpython-311.pyc").write_bytes(b"\0")
    assert _version.version(package_copy) == before


def test_a_renamed_module_changes_the_version(package_copy: Path) -> None:
    before = _version.version(package_copy)
    (package_copy / "optim" / "nearest.py").rename(package_copy / "optim" / "nearest2.py")
    try:
        assert _version.version(package_copy) != before
    finally:
        (package_copy / "optim" / "nearest2.py").rename(package_copy / "optim" / "nearest.py")


def test_line_endings_leave_the_version_alone(package_copy: Path) -> None:
    """A checkout with CRLF line endings (git's default on Windows) names the same code."""
    before = _version.version(package_copy)
    module = package_copy / "optim" / "solve.py"
    text = module.read_bytes()
    module.write_bytes(text.replace(b"\n", b"\r\n"))
    try:
        assert _version.version(package_copy) == before
    finally:
        module.write_bytes(text)


def test_files_the_wheel_does_not_ship_leave_the_version_alone(package_copy: Path) -> None:
    """A scratch module in a folder that is no package, or a data file no package-data
    pattern takes, is not shipped: it must not enter the version either."""
    before = _version.version(package_copy)
    scratch = package_copy / "studies" / "scratch"
    scratch.mkdir()
    (scratch / "try.py").write_text("print(1)\n", encoding="utf-8")
    (package_copy / "dynamics" / "robot" / "notes.toml").write_text("x = 1\n", encoding="utf-8")
    (package_copy / "dynamics" / "descriptions" / "rocker_bogie" / "notes.csv").write_text("a\n", encoding="utf-8")
    assert _version.version(package_copy) == before


def test_no_files_is_no_digest(tmp_path: Path) -> None:
    """Imported where its files cannot be listed (a zip archive), the package names the
    installed distribution's version, never the digest of nothing."""
    import importlib.metadata

    assert _version.code_digest(tmp_path) is None
    assert _version.version(tmp_path) == importlib.metadata.version("admissible-energy")


def test_a_release_build_records_the_release_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ADMISSIBLE_RELEASE_BUILD", "1")
    assert _version.build_version() == _version.RELEASE
    monkeypatch.delenv("ADMISSIBLE_RELEASE_BUILD")
    assert _version.build_version() == _version.__version__


def test_the_shipped_data_patterns_are_pyprojects() -> None:
    import tomllib

    data = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]["package-data"]
    stated = {name.removeprefix("admissible_energy.").replace(".", "/"): set(patterns)
              for name, patterns in data.items() if name != "admissible_energy"}
    folders = [p for p in (ROOT / "dynamics" / "descriptions").iterdir() if p.is_dir() and p.name != "__pycache__"]
    folders.append(ROOT / "dynamics" / "descriptions")
    # Every folder ships the union of the patterns of every glob that matches it.
    expected = {f.relative_to(ROOT).as_posix(): {n for glob, names in _version.PACKAGE_DATA.items()
                                                 if f in ROOT.glob(glob) for n in names} for f in folders}
    assert stated == expected
    assert data["admissible_energy"] == [_version.TYPED_MARKER]


def test_the_committed_table_records_the_current_code() -> None:
    """The main job (Table 5.1 into results/) must leave the tree as committed; its report
    records the toolkit's version, so a change of the code needs the table regenerated
    with it: `admissible table-5-1 --ensemble`, then commit results/."""
    report = (ROOT / "results" / "table_5_1.md").read_text(encoding="utf-8")
    assert f"Computed with admissible-energy {_version.__version__}," in report, (
        "results/table_5_1.md records another version of the code: run `admissible table-5-1 --ensemble` "
        "and commit results/")
