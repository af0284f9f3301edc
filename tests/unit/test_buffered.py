"""Calls through a CasADi function's buffer equal the ordinary call."""

import casadi as ca
import numpy as np
import pytest

from ptctrl.buffered import BufferedFunction


def _function() -> ca.Function:
    x, p = ca.SX.sym("x", 3), ca.SX.sym("p", 2)
    # the second output is structurally sparse: its middle entry is a constant zero
    sparse = ca.vertcat(x[0] * p[0], ca.SX(1, 1), ca.sin(x[2]) + p[1])
    return ca.Function("f", [x, p], [ca.dot(x, x) * p, sparse], ["x", "p"], ["a", "b"])


def test_buffered_call_equals_the_ordinary_call_including_a_sparse_output():
    f = _function()
    x, p = np.array([0.3, -1.2, 2.0]), np.array([1.5, -0.25])
    a, b = BufferedFunction(f)(x, p)
    np.testing.assert_allclose(a, f(x, p)[0].full().ravel(), rtol=0, atol=1e-15)
    np.testing.assert_allclose(b, ca.densify(f(x, p)[1]).full().ravel(), rtol=0, atol=1e-15)
    assert b[1] == 0.0


def test_each_call_returns_fresh_arrays():
    fast = BufferedFunction(_function())
    first = fast(np.ones(3), np.ones(2))[0]
    kept = first.copy()
    fast(np.zeros(3), np.ones(2))
    np.testing.assert_array_equal(first, kept)


def test_selected_inputs_and_outputs_of_an_integrator():
    x, k = ca.SX.sym("x"), ca.SX.sym("k")
    integ = ca.integrator(
        "decay",
        "cvodes",
        {"x": x, "p": k, "ode": -k * x},
        0.0,
        1.0,
        {"reltol": 1e-10, "abstol": 1e-12},
    )
    fast = BufferedFunction(integ, inputs=("x0", "p"), outputs=("xf",))
    (xf,) = fast(np.array([2.0]), np.array([0.5]))
    assert xf[0] == pytest.approx(2.0 * np.exp(-0.5), rel=1e-6)


def test_wrong_argument_size_names_the_argument():
    fast = BufferedFunction(_function())
    with pytest.raises(ValueError, match=r"'p'.*3 values, expected 2"):
        fast(np.ones(3), np.ones(3))
