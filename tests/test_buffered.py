"""Buffered CasADi calls give what ordinary calls give, per thread, and report failures."""

from __future__ import annotations

import threading

import casadi as ca
import numpy as np
import pytest

from admissible_energy.dynamics.buffered import BufferedFunction
from admissible_energy.dynamics.model import model_functions


def test_matches_an_ordinary_call(platform) -> None:
    fn = model_functions(platform.wheels_rolling)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = rng.uniform(-0.5, 0.5, 4) + np.array([0.8, 0.8, -0.8, -0.8])
        theta = rng.uniform(0.1, 1.2)
        direct = [np.array(x) for x in fn.impact_data(q, platform.vector(), theta, 1.1)]
        buffered = fn.impact_numeric(q, platform.vector(), theta, 1.1)
        for a, b in zip(direct, buffered):
            assert np.array_equal(a.reshape(b.shape), b)


def test_sparse_outputs_come_back_dense() -> None:
    x = ca.SX.sym("x", 2)
    f = ca.Function("f", [x], [ca.diag(x), x[0] * x[1]])
    M, y = BufferedFunction(f)(np.array([2.0, 3.0]))
    assert M.shape == (2, 2) and np.array_equal(M, np.diag([2.0, 3.0]))
    assert y.shape == (1,) and y[0] == 6.0


def test_results_are_copies() -> None:
    x = ca.SX.sym("x")
    f = BufferedFunction(ca.Function("f", [x], [2 * x]))
    first = f(1.0)[0]
    f(5.0)
    assert first[0] == 2.0


def test_every_argument_is_required() -> None:
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    f = BufferedFunction(ca.Function("f", [x, y], [x + y]))
    with pytest.raises(TypeError, match="takes 2 arguments"):
        f(1.0)


def test_none_is_refused_not_read_as_nan() -> None:
    x, y = ca.SX.sym("x"), ca.SX.sym("y")
    f = BufferedFunction(ca.Function("f", [x, y], [x + y]))
    with pytest.raises(TypeError, match="argument 1 of 'f' holds None, not numbers"):
        f(1.0, None)
    v = ca.SX.sym("v", 2)
    g = BufferedFunction(ca.Function("g", [v], [v[0] + v[1]]))
    with pytest.raises(TypeError, match="argument 0 of 'g' holds"):
        g([1.0, None])


def test_sparse_input_rejected() -> None:
    x = ca.SX.sym("x", ca.Sparsity.diag(2))
    with pytest.raises(ValueError, match="sparse"):
        BufferedFunction(ca.Function("f", [x], [ca.sum1(ca.sum2(x))]))


def test_threads_keep_their_own_buffers() -> None:
    x = ca.SX.sym("x", 3)
    f = BufferedFunction(ca.Function("f", [x], [ca.sin(x) * ca.cos(x) + x**2]))
    errors: list[float] = []

    def work(offset: float) -> None:
        for k in range(300):
            value = np.full(3, offset + k * 1e-3)
            expected = np.sin(value) * np.cos(value) + value**2
            errors.append(float(np.max(np.abs(f(value)[0] - expected))))

    threads = [threading.Thread(target=work, args=(float(i),)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(errors) == 1200 and max(errors) < 1e-12


def test_failed_solve_is_reported_not_raised() -> None:
    """An infeasible NLP: the solver's failure is readable from the buffered call."""
    x = ca.SX.sym("x")
    solver = ca.nlpsol("s", "ipopt", {"x": x, "f": x**2, "g": x},
                       {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"})
    f = BufferedFunction(solver, raise_on_failure=False)
    f(0.0, np.zeros(0), -1.0, 1.0, 2.0, 3.0, 0.0, 0.0)  # x in [-1, 1] but g = x in [2, 3]
    assert f.stats()["success"] is False
    assert "Infeasible" in f.stats()["return_status"]
    x_opt = f(0.5, np.zeros(0), -1.0, 1.0, -1.0, 1.0, 0.0, 0.0)[0]
    assert f.stats()["success"] is True
    assert abs(x_opt[0]) < 1e-8


def test_solver_counters_are_per_evaluation() -> None:
    """CasADi accumulates call counters in a buffer's memory; stats() gives each call's own."""
    x = ca.SX.sym("x", 2)
    solver = ca.nlpsol("s", "ipopt", {"x": x, "f": ca.sumsqr(x - 1) + x[0] ** 4},
                       {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes"})
    f = BufferedFunction(solver, raise_on_failure=False)
    counts = []
    for _ in range(3):
        f(np.zeros(2), np.zeros(0), -10.0 * np.ones(2), 10.0 * np.ones(2), np.zeros(0), np.zeros(0),
          np.zeros(2), np.zeros(0))
        counts.append(f.stats()["n_call_nlp_f"])
    direct = solver(x0=np.zeros(2), lbx=-10, ubx=10)
    assert counts == [solver.stats()["n_call_nlp_f"]] * 3
    assert np.allclose(np.array(direct["x"]).ravel(), f(np.zeros(2), np.zeros(0), -10.0 * np.ones(2),
                       10.0 * np.ones(2), np.zeros(0), np.zeros(0), np.zeros(2), np.zeros(0))[0])


def test_a_single_number_for_a_vector_input_is_refused_not_spread() -> None:
    x = ca.SX.sym("x", 3)
    f = BufferedFunction(ca.Function("f", [x], [ca.sum1(x)]))
    assert f(np.array([1.0, 2.0, 3.0]))[0].item() == 6.0
    with pytest.raises(TypeError, match="1 numbers, not 3"):
        f(np.array([2.0]))
    assert f(2.0)[0].item() == 6.0  # a scalar fills the input, as CasADi's own call does
