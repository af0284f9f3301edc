"""Exact linearization against finite differences, python-control, and analytic transfer
functions; frequency responses, ZPK forms and the rigid-inertia normalisation."""

from __future__ import annotations

import casadi as ca
import control as ct
import numpy as np
import pytest

from ptctrl.linearize import (
    FrequencyResponse,
    find_operating_point,
    frequency_response,
    linearize,
    normalised,
    zpk,
)
from ptctrl.plant import PlantBuilder
from ptctrl.plant.component import Component, Equations, Parameter
from ptctrl.plant.converter.benches import (
    PUMP_TORQUE,
    TURBINE_TORQUE,
    converter_between_torque_sources,
)
from ptctrl.plant.library import BearingFriction, Inertia, SpringDamper, TorqueSource

CONVERTER_OUTPUTS = [
    "converter.w_p",
    "converter.w_t",
    "converter.Q",
    "converter.tau_s",
    "converter.P_loss",
]


# -- test plants ---------------------------------------------------------------------------
class SinhCoupling(Component):
    """Massless viscous coupling with a nonlinear law ``τ = k sinh((w_a − w_b)/w0)``."""

    k = Parameter("N*m", default=2.0, positive=True, doc="torque scale")
    w0 = Parameter("rad/s", default=5.0, positive=True, doc="slip scale")

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange_a = self.add_flange("flange_a")
        self.flange_b = self.add_flange("flange_b")
        self.tau = self.add_algebraic("tau", "N*m", doc="torque passed a -> b")

    def equations(self, eq: Equations) -> None:
        a, b = self.flange_a, self.flange_b
        eq.add(self.tau.sym - self.k * ca.sinh((a.w - b.w) / self.w0))
        eq.add(a.tau - self.tau.sym, b.tau + self.tau.sym)
        eq.energy(dissipated=self.tau.sym * (a.w - b.w))


class LinearCoupling(Component):
    """Massless viscous coupling ``τ = d (w_a − w_b)`` (a linear algebraic loop in series)."""

    d = Parameter("N*m*s/rad", default=0.4, positive=True, doc="damping")

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.flange_a = self.add_flange("flange_a")
        self.flange_b = self.add_flange("flange_b")

    def equations(self, eq: Equations) -> None:
        a, b = self.flange_a, self.flange_b
        eq.add(a.tau - self.d * (a.w - b.w), b.tau + a.tau)
        eq.energy(dissipated=self.d * (a.w - b.w) ** 2)


def coupled_pair(coupling: type[Component]):
    """T → J1 → coupling c1 → massless node → coupling c2 → J2 → bearing."""
    b = PlantBuilder()
    src, j1 = b.add(TorqueSource("T")), b.add(Inertia("J1"))
    c1, c2 = b.add(coupling("c1")), b.add(coupling("c2"))
    j2, brg = b.add(Inertia("J2")), b.add(BearingFriction("brg"))
    b.connect(src.flange, j1.flange_a)
    b.connect(j1.flange_b, c1.flange_a)
    b.connect(c1.flange_b, c2.flange_a)
    b.connect(c2.flange_b, j2.flange_a)
    b.connect(j2.flange_b, brg.flange)
    return b.build()


PAIR_PARAMS = {"J1.J": 0.2, "J2.J": 0.5, "brg.d": 0.5, "brg.tau_coulomb": 1.0}


# -- finite differences of the DAE and of its implicit function ---------------------------------
def finite_difference_jacobians(dae, op, outputs, rel=1e-5):
    """Central differences of ``(ẋ, y)`` in ``x`` and ``u``; with algebraic variables, ``z``
    is re-solved from ``g(x, z, u) = 0`` at every perturbed point (the implicit function)."""
    idx = [dae.signal_names.index(o) for o in outputs]
    x0, z0, u0, p = op.x_vector, op.z_vector, op.u_vector, op.p
    if dae.z.numel():
        res = ca.Function(
            "r", [dae.z, ca.vertcat(dae.x, dae.u)], [ca.substitute(dae.alg_expr, dae.p, ca.DM(p))]
        )
        solver = ca.rootfinder(
            "z", "newton", res, {"abstol": 1e-15, "abstolStep": 1e-16, "error_on_fail": False}
        )

    def evaluate(x, u):
        z = np.array(solver(z0, np.concatenate([x, u]))).ravel() if dae.z.numel() else z0
        if dae.z.numel():
            assert np.max(np.abs(np.array(dae.g(x, z, u, p)))) < 1e-12
        xdot = np.array(dae.f(x, z, u, p)).ravel()
        return xdot, np.array(dae.signals(x, z, u, p)).ravel()[idx]

    def columns(v, fun):
        df, dh = [], []
        for j in range(v.size):
            h = rel * max(abs(v[j]), 1e-2)
            vp, vm = v.copy(), v.copy()
            vp[j] += h
            vm[j] -= h
            (fp, hp), (fm, hm) = fun(vp), fun(vm)
            df.append((fp - fm) / (2 * h))
            dh.append((hp - hm) / (2 * h))
        return np.array(df).T, np.array(dh).T

    A, C = columns(x0, lambda x: evaluate(x, u0))
    B, D = columns(u0, lambda u: evaluate(x0, u))
    return A, B, C, D


def assert_jacobians_close(model, fd, rtol=1e-6):
    for name, exact, approx in zip("ABCD", (model.A, model.B, model.C, model.D), fd, strict=True):
        # relative per entry; entries that vanish exactly get an absolute floor far below
        # the matrix's scale
        floor = 1e-9 * max(float(np.max(np.abs(exact), initial=0.0)), 1e-12)
        np.testing.assert_allclose(approx, exact, rtol=rtol, atol=floor, err_msg=name)


def converter_point(plant, label):
    if label == "multiplication":
        return find_operating_point(
            plant,
            modes={"converter.stator": "locked"},
            fix={PUMP_TORQUE: 100.0, TURBINE_TORQUE: -150.0},
            guess={"converter.w_p": 227.0, "converter.w_t": 128.0, "converter.Q": 0.062},
        )
    speeds, guess = {
        "coupling": ((223.0, 205.0), (11.0, 0.035, 64.0)),
        "reverse": ((165.0, 376.0), (136.0, -0.073, -241.0)),
    }[label]
    return find_operating_point(
        plant,
        modes={"converter.stator": "free"},
        fix={"converter.w_p": speeds[0], "converter.w_t": speeds[1]},
        free=[PUMP_TORQUE, TURBINE_TORQUE],
        guess={
            "converter.w_s": guess[0],
            "converter.Q": guess[1],
            PUMP_TORQUE: guess[2],
            TURBINE_TORQUE: -guess[2],
        },
    )


@pytest.fixture(scope="module")
def converter():
    return converter_between_torque_sources(variant="hybrid")


# -- Jacobians -------------------------------------------------------------------------------
@pytest.mark.parametrize("label", ["multiplication", "coupling", "reverse"])
def test_converter_jacobians_equal_central_differences(converter, label):
    op = converter_point(converter, label)
    model = linearize(converter, op, outputs=CONVERTER_OUTPUTS)
    fd = finite_difference_jacobians(converter.dae(op.modes), op, CONVERTER_OUTPUTS)
    assert_jacobians_close(model, fd)
    if label == "multiplication":
        # the locked stator's reaction τ_s = ρ S_s Q̇ + T_s feeds the shaft torques through
        # the fluid inertia: D = ρ S_s (M⁻¹)_Q,τ with M the mass matrix without the stator
        rho, S_p, S_t, S_s, L_f, A = 840.0, -0.001, -0.00002, 0.002, 0.28, 0.0097
        M = np.array(
            [[0.092, 0, rho * S_p], [0, 0.026, rho * S_t], [rho * S_p, rho * S_t, rho * L_f / A]]
        )
        expected = rho * S_s * np.linalg.inv(M)[2, :2]
        row = model.D[CONVERTER_OUTPUTS.index("converter.tau_s")]
        np.testing.assert_allclose(row, expected, rtol=1e-10)


def test_smooth_converter_jacobians_equal_central_differences():
    plant = converter_between_torque_sources(variant="smooth")
    op = find_operating_point(
        plant,
        fix={"converter.w_p": 223.0, "converter.w_t": 205.0},
        free=[PUMP_TORQUE, TURBINE_TORQUE],
        guess={"converter.w_s": 11.0, "converter.Q": 0.035, PUMP_TORQUE: 64.0},
    )
    model = linearize(plant, op, outputs=CONVERTER_OUTPUTS)
    assert_jacobians_close(model, finite_difference_jacobians(plant.dae(), op, CONVERTER_OUTPUTS))


def test_linear_algebraic_loop_is_eliminated_and_exact():
    plant = coupled_pair(LinearCoupling)
    dae = plant.dae()
    assert dae.z_names == ()  # the massless node's linear balance is solved symbolically
    op = find_operating_point(plant, PAIR_PARAMS, fix={"T.tau": 10.0}, guess={"J1.w": 30.0})
    outputs = ["J1.w", "J2.w", "c1.flange_b.w", "brg.flange.tau"]
    model = linearize(plant, op, outputs=outputs)
    assert_jacobians_close(model, finite_difference_jacobians(dae, op, outputs))
    # independent: node speed is the d-weighted mean, w_n = (w1 + w2)/2 for equal couplings
    np.testing.assert_allclose(model.C[2], [0.5, 0.5], rtol=1e-12)


def test_nonlinear_algebraic_block_linearizes_through_the_implicit_function():
    plant = coupled_pair(SinhCoupling)
    dae = plant.dae()
    assert "c1.flange_b.w" in dae.z_names  # the node speed solves a sinh balance
    op = find_operating_point(
        plant, PAIR_PARAMS, fix={"T.tau": 10.0}, guess={"J1.w": 40.0, "J2.w": 18.0}
    )
    outputs = ["J1.w", "J2.w", "c1.tau", "c1.flange_b.w"]
    model = linearize(plant, op, outputs=outputs)
    assert_jacobians_close(model, finite_difference_jacobians(dae, op, outputs))
    # independent closed form: series slip conductances k/w0 cosh(Δ/w0), node speed weights
    k, w0 = 2.0, 5.0
    w1, w2, wn = op["J1.w"], op["J2.w"], op["c1.flange_b.w"]
    g1 = k / w0 * np.cosh((w1 - wn) / w0)
    g2 = k / w0 * np.cosh((wn - w2) / w0)
    np.testing.assert_allclose(model.C[3], [g1 / (g1 + g2), g2 / (g1 + g2)], rtol=1e-10)
    g = g1 * g2 / (g1 + g2)
    np.testing.assert_allclose(model.A[0], [-g / 0.2, g / 0.2], rtol=1e-10)


@pytest.mark.parametrize("label", ["multiplication", "coupling", "reverse"])
def test_python_control_linearize_agrees_to_its_finite_difference_accuracy(converter, label):
    op = converter_point(converter, label)
    dae = converter.dae(op.modes)
    outputs = ["converter.w_p", "converter.w_t", "converter.Q"]
    idx = [dae.signal_names.index(o) for o in outputs]
    sys = ct.nlsys(
        lambda t, x, u, params: np.array(dae.f(x, [], u, op.p)).ravel(),
        lambda t, x, u, params: np.array(dae.signals(x, [], u, op.p)).ravel()[idx],
        states=len(dae.x_names),
        inputs=len(dae.u_names),
        outputs=len(outputs),
    )
    eps = 1e-6
    fd = ct.linearize(sys, op.x_vector, op.u_vector, eps=eps)
    model = linearize(converter, op, outputs=outputs)
    # forward differences with an absolute step eps: truncation ~ eps/|x| relative, largest
    # for the flow column (|Q| ~ 0.03-0.07 m³/s: eps/|Q| ~ 3e-5); column-scaled comparison
    for exact, approx in ((model.A, fd.A), (model.B, fd.B), (model.C, fd.C)):
        scale = np.maximum(np.abs(exact).max(axis=0, keepdims=True), 1e-300)
        assert np.max(np.abs(approx - exact) / scale) < 2 * eps / np.min(np.abs(op.x_vector))
    # and the error is the FD truncation: it shrinks with the step
    fd_small = ct.linearize(sys, op.x_vector, op.u_vector, eps=eps / 10)
    q = dae.x_names.index("converter.Q")
    assert np.max(np.abs(fd_small.A[:, q] - model.A[:, q])) < 0.3 * np.max(
        np.abs(fd.A[:, q] - model.A[:, q])
    )


# -- transfer functions: an analytic two-inertia shaft ---------------------------------------
J1, J2, C_SHAFT, D_SHAFT = 0.3, 0.7, 500.0, 2.0


def two_inertia(d: float):
    b = PlantBuilder()
    src, j1, shaft, j2 = (
        b.add(TorqueSource("T")),
        b.add(Inertia("J1")),
        b.add(SpringDamper("shaft")),
        b.add(Inertia("J2")),
    )
    b.connect(src.flange, j1.flange_a)
    b.connect(j1.flange_b, shaft.flange_a)
    b.connect(shaft.flange_b, j2.flange_a)
    plant = b.build()
    params = {"J1.J": J1, "J2.J": J2, "shaft.c": C_SHAFT, "shaft.d": d}
    op = find_operating_point(
        plant,
        params,
        fix={"T.tau": 0.0, "J1.w": 10.0},
        steady=["J2.w", "shaft.phi_rel"],
        guess={"J2.w": 10.0},
    )
    return linearize(plant, op, outputs=["J1.w", "J2.w"])


def analytic(s, d):
    """w1/τ = (J2 s² + d s + c) / (s (J1 J2 s² + d (J1+J2) s + c (J1+J2)))."""
    return (J2 * s**2 + d * s + C_SHAFT) / (
        s * (J1 * J2 * s**2 + d * (J1 + J2) * s + C_SHAFT * (J1 + J2))
    )


def test_zpk_of_two_inertia_shaft_matches_the_closed_form():
    model = two_inertia(0.0)
    g = zpk(model, "J1.w", "T.tau")
    wz = np.sqrt(C_SHAFT / J2)
    wp = np.sqrt(C_SHAFT * (J1 + J2) / (J1 * J2))
    np.testing.assert_allclose(sorted(g.zeros.imag), [-wz, wz], rtol=1e-10)
    np.testing.assert_allclose(np.abs(g.zeros.real), 0.0, atol=1e-9)
    np.testing.assert_allclose(sorted(np.abs(g.poles)), [0.0, wp, wp], atol=1e-9, rtol=1e-10)
    assert g.gain == pytest.approx(1.0 / J1, rel=1e-12)  # high frequency: J1 alone
    # the cross channel w2/τ = c / (s (...)): no zeros, relative degree 3
    g21 = zpk(model, "J2.w", "T.tau")
    assert g21.zeros.size == 0
    assert g21.gain == pytest.approx(C_SHAFT / (J1 * J2), rel=1e-10)


def test_normalisation_cancels_the_rigid_body_pole():
    model = two_inertia(D_SHAFT)
    J0 = J1 + J2
    for out in ("J1.w", "J2.w"):
        g = normalised(zpk(model, out, "T.tau"), J0)
        assert np.min(np.abs(g.poles)) > 1.0  # the s = 0 pole is gone
        assert g.cancelled.size == 1
        assert abs(g.cancelled[0]) < 1e-9
        # at low frequency the shaft is rigid: exactly the converter-less driveline
        assert abs(g(0.0)) == pytest.approx(1.0, rel=1e-9)
    # damping of the shaft mode, closed form
    poles = zpk(model, "J1.w", "T.tau").poles
    lam = poles[np.argmax(poles.imag)]
    zeta = D_SHAFT * (J1 + J2) / (2 * np.sqrt(C_SHAFT * (J1 + J2) * J1 * J2))
    assert -lam.real / abs(lam) == pytest.approx(zeta, rel=1e-9)


def test_frequency_response_matches_closed_form_and_zpk():
    model = two_inertia(D_SHAFT)
    omega = np.logspace(-1, 3, 50)
    fr = frequency_response(model, "J1.w", "T.tau", omega, name="G11")
    assert isinstance(fr, FrequencyResponse)
    exact = analytic(1j * omega, D_SHAFT)
    np.testing.assert_allclose(fr.magnitude, np.abs(exact), rtol=1e-9)
    np.testing.assert_allclose(np.exp(1j * fr.phase), exact / np.abs(exact), atol=1e-9)
    np.testing.assert_allclose(fr.magnitude_db, 20 * np.log10(np.abs(exact)), atol=1e-8)
    g = zpk(model, "J1.w", "T.tau")
    np.testing.assert_allclose(g(1j * omega), exact, rtol=1e-9)
    # the python-control TF built from the ZPK form gives the same response
    np.testing.assert_allclose(
        frequency_response(g.to_tf(), omega=omega).magnitude, np.abs(exact), rtol=1e-8
    )
    assert fr.names == ("J1.w", "T.tau")
    ax = fr.plot()
    assert ax.get_xscale() == "log"


def test_zpk_is_accurate_on_the_badly_scaled_converter(converter):
    op = converter_point(converter, "coupling")
    model = linearize(converter, op, outputs=["converter.w_p", "converter.w_t"])
    omega = np.logspace(-1, 4, 60)
    for out in model.output_names:
        for inp in model.input_names:
            g = zpk(model, out, inp)
            fr = frequency_response(model, out, inp, omega)
            ref = fr.magnitude * np.exp(1j * fr.phase)
            np.testing.assert_allclose(g(1j * omega), ref, rtol=1e-8)
            # the same channel picked by name from the named python-control system
            named = frequency_response(model.to_ss(), out, inp, omega)
            np.testing.assert_allclose(named.magnitude, fr.magnitude, rtol=1e-12)
