"""Each solver of a configuration NLP is built on first use: a solve whose SQP converges
builds no IPOPT (the fallback), planar and 3-D, and a solve whose SQP fails still falls
back to IPOPT (planar at the same optimum; in 3-D from four starts IPOPT alone ends in a
lower basin, as it is known to from starts on joint limits, so there it is held verified
and no better than the SQP's)."""

from __future__ import annotations

import math

import pytest

from admissible_energy.optim import nlp


@pytest.fixture
def built(monkeypatch) -> list[str]:
    """The plugin of every solver built from here on, in order, by fresh NLPs (the
    per-process caches of the planar and 3-D NLPs emptied first)."""
    from admissible_energy.dynamics.jit import clear_caches

    # Every in-process cache of built NLPs (the planar optimiser's dict of them included),
    # or a test after another optimisation would build nothing at all.
    clear_caches()
    plugins: list[str] = []
    build = nlp.build_solver

    def counted(name: str, plugin: str, *args, **kwargs):
        plugins.append(plugin)
        return build(name, plugin, *args, **kwargs)

    monkeypatch.setattr(nlp, "build_solver", counted)
    yield plugins
    # The NLPs built under the spy hold no state of it, but start the next test afresh.
    clear_caches()


def _sqp_never_converges(monkeypatch) -> None:
    """Plant an SQP failure: no SQP solve counts as converged (IPOPT's are judged as before)."""
    converged = nlp._converged
    monkeypatch.setattr(nlp, "_converged", lambda plugin, stats: plugin != "sqpmethod" and converged(plugin, stats))


def _optimise_planar():
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.optim.solve import optimise

    return optimise(load_platform(), "max", math.radians(40))


def _optimise_3d(n_starts: int):
    from admissible_energy.dynamics.robot.card import load_card
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim.robot_problem import optimise3d

    return optimise3d(load_card(), Terrain(math.radians(35)), "max", n_starts=n_starts)


def test_a_planar_optimisation_whose_sqp_converges_builds_no_ipopt(built) -> None:
    result = _optimise_planar()
    assert result.status == "Solve_Succeeded" and result.solver == "sqpmethod"
    assert built and set(built) == {"sqpmethod"}
    # One SQP per NLP the search used (an NLP per active set), none built twice.
    assert len(built) <= nlp.build_nlp.cache_info().currsize


def test_a_3d_optimisation_whose_sqp_converges_builds_no_ipopt(built) -> None:
    result = _optimise_3d(4)
    assert result.status == "Solve_Succeeded" and result.solver == "sqpmethod"
    assert built == ["sqpmethod"]


def test_a_planted_planar_sqp_failure_falls_back_to_ipopt_at_the_same_optimum(built, monkeypatch) -> None:
    reference = _optimise_planar()
    assert "ipopt" not in built
    _sqp_never_converges(monkeypatch)
    result = _optimise_planar()
    assert result.status == "Solve_Succeeded" and result.solver == "ipopt"
    assert "ipopt" in built
    assert result.value_J == pytest.approx(reference.value_J, abs=1e-6)


def test_a_planted_3d_sqp_failure_falls_back_to_ipopt_at_the_same_optimum(built, monkeypatch) -> None:
    reference = _optimise_3d(4)
    assert built == ["sqpmethod"]
    _sqp_never_converges(monkeypatch)
    result = _optimise_3d(4)
    assert result.status == "Solve_Succeeded" and result.solver == "ipopt"
    assert built == ["sqpmethod", "ipopt"]
    # A verified optimum of the same problem: within the NLP's bounds of what the SQP found.
    assert result.max_violation <= 1e-8
    assert 0.9 * reference.value_J < result.value_J <= reference.value_J + 1e-9
