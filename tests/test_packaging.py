"""Packaging: the project builds from pyproject.toml without deprecation warnings, and every
package and data file the toolkit needs is part of the distribution."""

from __future__ import annotations

import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_licence_is_an_spdx_expression_with_its_file() -> None:
    project = _pyproject()["project"]
    # MIT, and Apache-2.0 for the shipped Upkie URDF.
    assert isinstance(project["license"], str) and project["license"] == "MIT AND Apache-2.0"
    assert "dynamics/descriptions/upkie/LICENSE" in project["license-files"]
    assert all((ROOT / name).is_file() for name in project["license-files"])
    assert any(req.startswith("setuptools>=77") for req in _pyproject()["build-system"]["requires"])


def test_every_package_of_the_source_tree_is_distributed() -> None:
    listed = set(_pyproject()["tool"]["setuptools"]["packages"])
    found = {"admissible_energy." + str(p.parent.relative_to(ROOT)).replace("/", ".") for p in ROOT.glob("*/**/__init__.py")
             if p.parts[len(ROOT.parts)] in ("dynamics", "constraints", "optim", "studies")}
    assert found <= listed, f"packages missing from pyproject.toml: {sorted(found - listed)}"
    robots = {"admissible_energy." + str(p.parent.relative_to(ROOT)).replace("/", ".") for p in (ROOT / "dynamics" / "descriptions").glob("*/card.toml")}
    assert robots and robots <= listed, f"robot folders missing from pyproject.toml: {sorted(robots - listed)}"
    data = _pyproject()["tool"]["setuptools"]["package-data"]
    assert all(set(data.get(r, ())) >= {"card.toml", "robot.urdf"} for r in robots)


@pytest.mark.slow
def test_the_wheel_builds_without_deprecation_warnings(tmp_path: Path) -> None:
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "-v", "--no-deps", str(ROOT), "-w", str(tmp_path)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    log = (done.stdout + done.stderr).lower()
    assert "deprecat" not in log.replace("deprecated-location", "")
    wheel = next(tmp_path.glob("admissible_energy-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "admissible_energy/dynamics/descriptions/thesis_platform/thesis_platform.toml" in names
    assert not any(name.split("/")[0] in ("dynamics", "constraints", "optim", "studies") for name in names)
    # The wheel ships exactly the files whose digest is the version (and its metadata says so).
    from admissible_energy import _version

    shipped = {"admissible_energy/" + f.relative_to(ROOT).as_posix() for f in _version.shipped_files(ROOT)}
    assert {n for n in names if n.startswith("admissible_energy/")} == shipped
    assert wheel.name.startswith(f"admissible_energy-{_version.version(ROOT)}-".replace("+", "+"))
