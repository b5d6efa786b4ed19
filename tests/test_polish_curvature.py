"""The second-order tests of the Newton polishes, end to end on hand-written NLPs.

Each polish's compiled call (:func:`optim.newton.newton_function`,
:func:`optim.constrained_newton.constrained_function`) is built on a two-joint NLP whose
stationary point is known exactly, and its accepted flag read:

- box polish: an interior strict saddle (f = x^2 - y^2 + 0.1 x y, started exactly there:
  the step vanishes, the gradient is zero, every constraint holds) is refused, the same
  NLP with a minimum there (f = x^2 + y^2 + 0.1 x y) is accepted;
- box polish: a joint at its limit with a clearly positive multiplier and negative
  curvature along that joint only is accepted (the held direction is not a feasible
  direction both ways), the same point with a zero multiplier is refused;
- constrained polish: a KKT point on a constraint (multiplier 1 > 0, stationary, feasible)
  where the Lagrangian's Hessian curves down along the constraint surface is refused, the
  same construction curving up is accepted, both through the polish's own path (the box
  polish ends violating the constraint, the constrained one takes over).

Where gcc answers, the calls are compiled into a scratch cache folder; elsewhere they run on
CasADi's virtual machine: the same Function either way.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from admissible_energy.optim import constrained_newton, newton
from admissible_energy.optim.nlp import ConfigurationNLP

LOWER, UPPER = np.array([-1.0, -1.0]), np.array([1.0, 1.0])


@pytest.fixture(autouse=True)
def _scratch_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Compiled calls go to a fresh cache: a hand-written NLP's key is its name alone."""
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path))


def _nlp(name: str, x: ca.SX, p: ca.SX, f: ca.SX, g: ca.SX, names: list[str]) -> ConfigurationNLP:
    return ConfigurationNLP.of_problem(name, {"x": x, "p": p, "f": f, "g": g, "value": -f}, names)


def _hessian_eigenvalues(nlp: ConfigurationNLP, x: np.ndarray, P: np.ndarray) -> np.ndarray:
    problem = nlp.problem
    hessian = ca.Function("h", [problem["x"], problem["p"]], [ca.hessian(problem["f"], problem["x"])[0]])
    return np.linalg.eigvalsh(np.array(hessian(x, P)))


def _interior_nlp() -> ConfigurationNLP:
    """f = x^2 + s y^2 + 0.1 x y, ``P = [s]``: a minimum at 0 for s = 1, a strict saddle
    for s = -1; one slack constraint (1 - x - y >= 0)."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    f = x[0] ** 2 + p[0] * x[1] ** 2 + 0.1 * x[0] * x[1]
    return _nlp("toy_interior", x, p, f, ca.vertcat(1.0 - x[0] - x[1]), ["clearance_toy"])


@pytest.mark.parametrize(("curvature", "accepted"), [(1.0, 1.0), (-1.0, 0.0)])
def test_the_box_polish_refuses_an_interior_saddle_and_accepts_a_minimum(curvature: float, accepted: float) -> None:
    nlp = _interior_nlp()
    P = np.array([curvature])
    out = newton.newton_function(nlp)(np.zeros(2), np.concatenate([P, LOWER, UPPER]))[0]
    # At the stationary point, no step, every constraint met: only the curvature tells them apart.
    np.testing.assert_array_equal(out[2:4], [0.0, 0.0])
    assert out[1] == 0.0 and out[4] == 1.0
    assert (_hessian_eigenvalues(nlp, out[2:4], P).min() < -1.0) == (accepted == 0.0)
    assert out[0] == accepted
    assert (newton.polish(nlp, np.zeros(2), P, LOWER, UPPER) is not None) == (accepted == 1.0)


def test_the_box_polish_converges_to_the_minimum_from_elsewhere() -> None:
    out = newton.newton_function(_interior_nlp())(np.array([0.4, -0.3]), np.concatenate([[1.0], LOWER, UPPER]))[0]
    assert out[0] == 1.0
    np.testing.assert_allclose(out[2:4], [0.0, 0.0], atol=1e-12)


def _held_nlp() -> ConfigurationNLP:
    """f = -(x - a)^2 + (y - 0.1)^2 + 0.3 (x - 0.5)(y - 0.1), ``P = [a]``: at x = 0.5 (its
    upper limit) and y = 0.1 the gradient is (-2 (0.5 - a), 0) and the Hessian curves down
    along x only (on the joints' block, [[-2, 0.3], [0.3, 2]])."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    f = -(x[0] - p[0]) ** 2 + (x[1] - 0.1) ** 2 + 0.3 * (x[0] - 0.5) * (x[1] - 0.1)
    return _nlp("toy_held", x, p, f, ca.vertcat(1.0 - x[1]), ["clearance_toy"])


@pytest.mark.parametrize(("a", "y0", "accepted"), [(0.0, 0.4, 1.0), (0.5, 0.1, 0.0)])
def test_negative_curvature_along_a_joint_held_by_a_positive_multiplier_is_accepted(a: float, y0: float,
                                                                                     accepted: float) -> None:
    # a = 0: multiplier 1 J/rad pushes x onto its limit, the down-curving direction is not
    # feasible both ways (y is found by Newton from 0.4); a = 0.5: zero multiplier (started at
    # the stationary point, where x is held by its vanishing gradient), x may leave the limit
    # inward, and f falls that way (-(x - 0.5)^2): not a minimum.
    nlp = _held_nlp()
    upper = np.array([0.5, 1.0])
    data = np.concatenate([[a], LOWER, upper])
    out = newton.newton_function(nlp)(np.array([0.5, y0]), data)[0]
    np.testing.assert_allclose(out[2:4], [0.5, 0.1], atol=1e-12)  # y by Newton, x held at its limit
    # The construction: x's multiplier (minus its outward gradient) 1 J/rad or 0, the Hessian
    # curving down along x, up along y, the free joint.
    problem = nlp.problem
    gradient = ca.Function("g", [problem["x"], problem["p"]], [ca.gradient(problem["f"], problem["x"])])
    np.testing.assert_allclose(np.array(gradient(out[2:4], [a])).ravel(), [-2.0 * (0.5 - a), 0.0], atol=1e-12)
    assert _hessian_eigenvalues(nlp, out[2:4], np.array([a])).min() < -2.0
    assert out[0] == accepted


def _surface_nlp() -> ConfigurationNLP:
    """min f = y + 0.2 x + (x^2 - y^2) / 2 subject to g = y - s x^2 + 0.2 x >= 0 (``P = [s]``):
    at the origin grad f = grad g = (0.2, 1), so a KKT point of multiplier 1 on g = 0. The
    Lagrangian's Hessian there is diag(1 + 2 s, -1): it curves down along y in both cases,
    which the surface's normal mostly is (a direction the equality leaves no freedom in);
    along the surface's tangent (1, -0.2) / sqrt(1.04) it is (1 + 2 s - 0.04) / 1.04:
    2.85 J/rad^2 for s = 1 (a minimum on the surface), -1 J/rad^2 for s = -1 (a maximum
    along it). A second constraint (2 - x - y >= 0) is slack."""
    x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    f = x[1] + 0.2 * x[0] + 0.5 * (x[0] ** 2 - x[1] ** 2)
    g = ca.vertcat(x[1] - p[0] * x[0] ** 2 + 0.2 * x[0], 2.0 - x[0] - x[1])
    return _nlp("toy_surface", x, p, f, g, ["stability_toy", "clearance_toy"])


def _multiplier_and_tangent_curvature(nlp: ConfigurationNLP, x: np.ndarray, P: np.ndarray) -> tuple[float, float]:
    """The multiplier of g_0 at a stationary point of f - lam g_0 (least squares, the
    residual asserted zero) and the curvature (J/rad^2) of that Lagrangian along g_0's
    surface."""
    problem = nlp.problem
    X, p, g0 = problem["x"], problem["p"], problem["g"][0]
    parts = ca.Function("parts", [X, p], [ca.gradient(problem["f"], X), ca.gradient(g0, X),
                                          ca.hessian(problem["f"], X)[0], ca.hessian(g0, X)[0]])
    grad_f, grad_g, hess_f, hess_g = (np.array(v) for v in parts(x, P))
    grad_f, grad_g = grad_f.ravel(), grad_g.ravel()
    lam = float(grad_f @ grad_g / (grad_g @ grad_g))
    np.testing.assert_allclose(grad_f, lam * grad_g, atol=1e-12)
    tangent = np.array([grad_g[1], -grad_g[0]]) / np.linalg.norm(grad_g)
    return lam, float(tangent @ (hess_f - lam * hess_g) @ tangent)


def _with_first_constraint(nlp: ConfigurationNLP, x0: np.ndarray, P: np.ndarray) -> np.ndarray:
    chosen = np.zeros((2, constrained_newton.MOST_CONSTRAINTS))
    chosen[0, 0] = 1.0
    data = np.concatenate([P, LOWER, UPPER, chosen.ravel(order="F"), [0.0]])
    return constrained_newton.constrained_function(nlp)(x0, data)[0]


@pytest.mark.parametrize(("curvature", "accepted"), [(1.0, 1.0), (-1.0, 0.0)])
def test_the_constrained_polish_refuses_negative_curvature_on_the_constraint_surface(curvature: float,
                                                                                      accepted: float) -> None:
    nlp = _surface_nlp()
    P = np.array([curvature])
    x0 = np.array([0.1, 0.05])
    out = _with_first_constraint(nlp, x0, P)
    # Newton on the KKT conditions reaches the KKT point in both cases: stationary, on the
    # surface, the other constraint slack; the multiplier (grad f = lam grad g) is 1.
    np.testing.assert_allclose(out[2:4], [0.0, 0.0], atol=1e-12)
    assert abs(out[4]) <= 1e-12 and out[5] > 1.0
    assert out[0] == accepted
    # The construction: multiplier 1, the Lagrangian's curvature along the surface of the sign
    # of s (and negative along y in both: the test is the one on the surface).
    lam, tangent_curvature = _multiplier_and_tangent_curvature(nlp, out[2:4], P)
    assert lam == pytest.approx(1.0, abs=1e-12)
    assert tangent_curvature == pytest.approx((1.0 + 2.0 * curvature - 0.04) / 1.04, abs=1e-12)
    # The polish's own path: the box polish ends at f's unconstrained minimum (-0.2, -1),
    # violating g_0; the constrained one is run with g_0 an equality and gives the same verdict.
    assert newton.polish(nlp, x0, P, LOWER, UPPER) is None
    solve = constrained_newton.polish(nlp, x0, P, LOWER, UPPER)
    assert (solve is not None) == (accepted == 1.0)
    if solve is not None:
        np.testing.assert_allclose(solve.x, [0.0, 0.0], atol=1e-12)
