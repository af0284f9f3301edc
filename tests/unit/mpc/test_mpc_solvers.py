"""Transcription, compiled derivatives and the solvers on a small horizon."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ptctrl.mpc.control_model import build_control_model, gear_parameters
from ptctrl.mpc.derivatives import nlp_derivatives
from ptctrl.mpc.problem import MpcProblem
from ptctrl.mpc.solvers import SOLVERS, make_solver
from ptctrl.mpc.transcription import transcribe
from ptctrl.powertrain import default_parameters


@pytest.fixture(scope="module")
def instance():
    params = default_parameters()
    model = build_control_model(params, "open")
    problem = MpcProblem(horizon=4, solver_options={"jit": False})
    tr = transcribe(model, problem)
    x = np.array(
        [
            {
                "vehicle.v": 9.2,
                "engine.w": 150.0,
                "engine.p_m": 4.0e4,
                "engine.p_exh": 1.0e5,
                "engine.idle_integral": 0.03,
                "converter.w_s": 50.0,
                "converter.Q": 0.03,
            }[n]
            for n in model.x_names
        ]
    )
    ratio, eff = gear_parameters(params, 3)  # cruising at 33 km/h in third, speeding up
    P = np.array([[ratio, eff, 0.0, 295.0, 9.2 + 0.05 * k] for k in range(tr.N + 1)])
    X0 = tr.augment(x, [0.1, 0.0], 9.2)
    p = tr.parameters(X0, P)
    U = np.tile([0.1, 0.0, 0.0, 0.0], (tr.N, 1))
    w0 = tr.pack(tr.rollout(X0, U, P), U)
    return tr, w0, p


@pytest.fixture(scope="module")
def optimum(instance):
    """IPOPT's best KKT point over rollouts of constant throttles 0-0.15 (the start ``w0``
    among them). With its exact Hessian IPOPT stops at other stationary points of this
    nonconvex problem from some starts (cost 0.39-0.68 from throttle 0.05, 0.08 or 0.15, and
    from 0.1 once the engine was recalibrated), which are no optimum to compare with."""
    tr, _, p = instance
    X0, P = p[: tr.nX] * tr.scale, tr.stage_parameters(p)
    ipopt, found = make_solver(tr, "ipopt"), []
    for throttle in (0.0, 0.05, 0.1, 0.15):
        U = np.tile([throttle, 0.0, 0.0, 0.0], (tr.N, 1))
        res = ipopt.solve(tr.pack(tr.rollout(X0, U, P), U), p)
        if res.success:
            found.append(res)
    assert found
    return min(found, key=lambda r: r.cost)


def test_pack_unpack_round_trip(instance):
    tr, w0, _ = instance
    X, U = tr.unpack(w0)
    assert np.allclose(tr.pack(X, U), w0)
    assert X.shape == (tr.N + 1, tr.nX)
    assert U.shape == (tr.N, tr.nU)


def test_stage_derivatives_equal_casadi_ad(instance):
    tr, w0, p = instance
    d = nlp_derivatives(tr, jit=False)
    nlp = tr.nlp
    lam = np.random.default_rng(1).normal(size=tr.lbg.size)
    ref = ca.Function(
        "ref",
        [nlp["x"], nlp["p"]],
        [ca.gradient(nlp["f"], nlp["x"]), ca.jacobian(nlp["g"], nlp["x"])],
    )
    grad, J = (np.array(v) for v in ref(w0, p))
    assert np.allclose(np.array(d.grad_f(w0, p)[1]), grad, atol=1e-10)
    assert np.allclose(np.array(d.jac_g(w0, p)[1]), J, atol=1e-10)
    lf, lg = ca.MX.sym("lf"), ca.MX.sym("lg", tr.lbg.size)
    L = lf * nlp["f"] + ca.dot(lg, nlp["g"])
    H = ca.Function("H", [nlp["x"], nlp["p"], lf, lg], [ca.triu(ca.hessian(L, nlp["x"])[0])])
    H_ref = np.array(H(w0, p, 1.0, lam))
    H_ours = np.array(d.hess_lag(w0, p, 1.0, lam))
    assert np.allclose(H_ours, H_ref, atol=1e-8 * max(1.0, np.abs(H_ref).max()))


def test_rti_iterated_reaches_the_ipopt_optimum(instance, optimum):
    tr, w0, p = instance
    sqp = make_solver(tr, "sqp-gn-hpipm").solve(w0, p)
    assert sqp.success
    assert sqp.cost == pytest.approx(optimum.cost, rel=1e-4)


def test_sqp_qpoases_reaches_the_ipopt_optimum(instance, optimum):
    # sqpmethod takes the full (symmetric) Hessian and clips its negative eigenvalues
    tr, w0, p = instance
    sqp = make_solver(tr, "sqp-qpoases").solve(w0, p)
    assert sqp.success, sqp.status
    assert sqp.cost == pytest.approx(optimum.cost, rel=1e-4)


@pytest.mark.skipif(not ca.has_nlpsol("fatrop"), reason="no FATROP in this CasADi build")
def test_fatrop_reaches_the_ipopt_optimum(instance, optimum):
    # from the zero-throttle rollout: like IPOPT, FATROP stops at another stationary point
    # (cost 0.50) from w0
    tr, _, p = instance
    X0, P = p[: tr.nX] * tr.scale, tr.stage_parameters(p)
    U = np.zeros((tr.N, tr.nU))
    res = make_solver(tr, "fatrop").solve(tr.pack(tr.rollout(X0, U, P), U), p)
    assert res.success, res.status
    assert res.cost == pytest.approx(optimum.cost, rel=1e-4)
    assert res.lam_g is not None
    assert res.lam_g.shape == tr.lbg.shape


def test_qpoases_prints_nothing_on_stdout(instance, capfd):
    # qpOASES prints its banner from C whenever CasADi builds one of its QP objects
    tr, w0, p = instance
    for name in ("sqp-qpoases", "rti-qpoases"):
        make_solver(tr, name).solve(w0, p)
    assert capfd.readouterr().out == ""


def test_rti_steps_from_re_simulated_plans_converge_to_the_optimum(instance, optimum):
    tr, w0, p = instance
    from ptctrl.evaluation.benchmarking import plan_cost

    rti, best = make_solver(tr, "rti-hpipm"), optimum
    X0, P = p[: tr.nX] * tr.scale, tr.stage_parameters(p)
    w, lam = w0, None
    for _ in range(3):  # as the controller does: shift, re-simulate, one QP
        res = rti.solve(w, p, lam)
        assert res.success
        _, U = tr.unpack(res.w)
        w, lam = tr.pack(tr.rollout(X0, U, P), U), res.lam_g
    assert plan_cost(tr, rti, w, p) == pytest.approx(best.cost, rel=1e-4)


def test_iteration_limit_zero_is_a_failure_not_an_exception(instance):
    tr, w0, p = instance
    from dataclasses import replace

    tr0 = transcribe(tr.model, replace(tr.problem, max_iter=0))
    res = make_solver(tr0, "sqp-gn-hpipm").solve(w0, p)
    assert not res.success


def test_unknown_solver_is_reported(instance):
    from ptctrl.errors import PtctrlError

    with pytest.raises(PtctrlError, match="unknown MPC solver"):
        make_solver(instance[0], "simplex")
    assert {"ipopt", "rti-hpipm", "rti-qpoases", "sqp-qpoases", "fatrop"} <= set(SOLVERS)
    assert "sqp-osqp" not in SOLVERS  # see the solvers module's docstring


def test_step_damping_leaves_the_converged_optimum_unchanged(instance):
    # ½μ‖ΔU‖² penalises the step, not the plan: the fixed point of the iteration is the same
    tr, w0, p = instance
    from dataclasses import replace

    runs = {}
    for mu in (0.0, 1.0):
        damped = transcribe(tr.model, replace(tr.problem, step_damping=mu, max_iter=200))
        runs[mu] = make_solver(damped, "sqp-gn-hpipm").solve(w0, p)
        assert runs[mu].success
    assert runs[1.0].cost == pytest.approx(runs[0.0].cost, rel=1e-6)
    np.testing.assert_allclose(runs[1.0].w, runs[0.0].w, rtol=1e-4, atol=1e-6)


def test_negative_step_damping_is_named(instance):
    from dataclasses import replace

    from ptctrl.errors import PtctrlError

    tr = instance[0]
    with pytest.raises(PtctrlError, match="step_damping"):
        make_solver(transcribe(tr.model, replace(tr.problem, step_damping=-1.0)), "rti-hpipm")
