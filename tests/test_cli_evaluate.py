"""``admissible evaluate``: one JSON object with the documented keys, consistent energies,
equal to :func:`dynamics.indicators.evaluate`."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

from admissible_energy.dynamics.indicators import Indicators, evaluate
from admissible_energy.dynamics.platform import default_platform_path, load_platform

ARGV = ["evaluate", "--q", "45,45,-45,-45", "--angle", "25", "--json"]
Q_DEG = (45.0, 45.0, -45.0, -45.0)
ANGLE_DEG = 25.0
KEYS = {"q_deg", "angle_deg", "speed_m_s", "T", "Ta", "Tc", "Ta_com", "Ta_ul", "T_post", "climb", "wheel_spins", "active_contacts",
        "impulses_Ns", "feasible", "violated_constraints"}
JOINT_KEYS = ["RE", "RS", "FS", "FE"]
CONTACT_KEYS = {"front_slope", "front_ground", "rear_ground"}
ENERGIES = ("T", "Ta", "Tc", "Ta_com", "Ta_ul", "T_post")


def _file_hash(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _parse_one_object(stdout: str) -> dict[str, Any]:
    """The output must be exactly one JSON object on one line."""
    lines = stdout.splitlines()
    assert len(lines) == 1, stdout
    payload = json.loads(lines[0])
    assert isinstance(payload, dict)
    return payload


def _check_schema(payload: dict[str, Any]) -> None:
    assert set(payload) == KEYS
    assert list(payload["q_deg"]) == JOINT_KEYS
    assert [payload["q_deg"][j] for j in JOINT_KEYS] == list(Q_DEG)
    assert payload["angle_deg"] == ANGLE_DEG
    assert set(payload["impulses_Ns"]) == CONTACT_KEYS
    assert payload["active_contacts"][0] == "front_slope"
    assert set(payload["active_contacts"]) <= CONTACT_KEYS
    numbers = [payload[k] for k in (*ENERGIES, "speed_m_s")] + list(payload["impulses_Ns"].values())
    assert all(isinstance(x, float) and math.isfinite(x) for x in numbers)
    assert payload["T"] == pytest.approx(payload["Ta"] + payload["Tc"], rel=1e-10)


def _check_equal(payload: dict[str, Any], result: Indicators) -> None:
    assert payload["speed_m_s"] == result.speed_m_s
    for key in ENERGIES:
        assert payload[key] == pytest.approx(getattr(result, key), rel=1e-12), key
    assert payload["active_contacts"] == list(result.active_contacts)
    for contact, value in result.impulses_Ns.items():
        assert payload["impulses_Ns"][contact] == pytest.approx(value, rel=1e-12, abs=1e-15), contact


def _reference(path: Path | None = None) -> Indicators:
    return evaluate(load_platform(path), np.radians(Q_DEG), math.radians(ANGLE_DEG))


def test_evaluate_json_subprocess(run_subprocess: Callable) -> None:
    """The real command prints one JSON object equal to evaluate() on the built-in platform."""
    before = _file_hash(default_platform_path())
    run = run_subprocess(["evaluate", "--q", "45,45,-45,-45", "--angle", "25", "--json"])
    assert run.code == 0, run.err
    assert run.err == ""
    payload = _parse_one_object(run.out)
    _check_schema(payload)
    result = _reference()
    if _file_hash(default_platform_path()) != before:
        pytest.skip("the built-in platform file changed during the test")
    _check_equal(payload, result)


def test_evaluate_json_in_process(run_cli: Callable, write_platform: Callable, builtin_text: str) -> None:
    """In-process, on a pinned copy of the platform: same object as evaluate()."""
    path = write_platform(builtin_text)
    run = run_cli([*ARGV, "--platform", str(path)])
    assert run.code == 0 and run.err == ""
    payload = _parse_one_object(run.out)
    _check_schema(payload)
    _check_equal(payload, _reference(path))


def test_evaluate_speed_option(run_cli: Callable, write_platform: Callable, builtin_text: str) -> None:
    """--speed overrides the platform's approach speed."""
    path = write_platform(builtin_text)
    run = run_cli([*ARGV, "--platform", str(path), "--speed", "2.5"])
    payload = _parse_one_object(run.out)
    assert payload["speed_m_s"] == 2.5
    expected = evaluate(load_platform(path), np.radians(Q_DEG), math.radians(ANGLE_DEG), 2.5)
    assert payload["Ta"] == pytest.approx(expected.Ta, rel=1e-12)


def test_evaluate_negative_leading_angle(run_cli: Callable, write_platform: Callable,
                                        builtin_doc: dict[str, Any]) -> None:
    """A --q list that starts with a negative angle is read as the value of --q (on a
    platform whose limits admit it)."""
    builtin_doc["joint_limits"]["RE_deg"]["value"] = [-20.0, 90.0]
    path = write_platform(builtin_doc)
    run = run_cli(["evaluate", "--q", "-10,45,-45,-45", "--angle", "25", "--json", "--platform", str(path)])
    assert run.code == 0, run.err
    assert _parse_one_object(run.out)["q_deg"]["RE"] == -10.0


def test_evaluate_text_output(run_cli: Callable, write_platform: Callable, builtin_text: str) -> None:
    """Without --json the command prints a table with every indicator and contact."""
    path = write_platform(builtin_text)
    run = run_cli(["evaluate", "--q", "45,45,-45,-45", "--angle", "25", "--platform", str(path)])
    assert run.code == 0 and run.err == ""
    for label in ("T_a", "T_c", "T_a-COM", "T_a-ul", *CONTACT_KEYS):
        assert label in run.out
