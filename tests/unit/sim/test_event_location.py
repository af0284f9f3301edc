"""Event location by Newton on the guard, and the Adams option of the integrator."""

import numpy as np
import pytest

from ptctrl.errors import SimulationError
from ptctrl.plant import PlantBuilder
from ptctrl.plant.library import Fixed, FrictionClutch, Inertia, SpringDamper, TorqueSource
from ptctrl.sim import SolverOptions, simulate
from ptctrl.sim.simulator import Simulator

J1, J2, T, W10 = 0.4, 1.2, 5.0, 100.0
CLUTCH = {
    "J1.J": J1,
    "J2.J": J2,
    "clutch.mu": 0.3,
    "clutch.r_inner": 0.1,
    "clutch.r_outer": 0.15,
    "clutch.n_faces": 2.0,
}
F_NORMAL = 400.0
CAPACITY = 0.3 * (0.1 + 0.15) * F_NORMAL  # 30 N·m (mean radius × μ × F × faces / 2)
T_LOCK = W10 / (CAPACITY / J2 + (CAPACITY - T) / J1)  # slip falls linearly to zero


def _clutch_rig():
    b = PlantBuilder()
    src = b.add(TorqueSource("T"))
    j1, clutch, j2 = b.add(Inertia("J1")), b.add(FrictionClutch("clutch")), b.add(Inertia("J2"))
    b.connect(src.flange, j1.flange_a)
    b.connect(j1.flange_b, clutch.flange_a)
    b.connect(clutch.flange_b, j2.flange_a)
    return b.build()


class _CountingSimulator(Simulator):
    """Counts integrator calls (what event location costs)."""

    calls = 0

    def _integrate_with_energy(self, tools, h):  # type: ignore[no-untyped-def]
        self.calls += 1
        return super()._integrate_with_energy(tools, h)


def test_linear_guard_is_located_exactly_in_few_integrations():
    # the slip falls linearly, so the guard's rate predicts the crossing exactly: the
    # look-ahead step brackets it and one Newton step lands on it
    plant = _clutch_rig()
    sim = _CountingSimulator(plant, CLUTCH, SolverOptions(rtol=1e-10, atol=1e-12))
    u = np.array([{"T.tau": T, "clutch.f_normal": F_NORMAL}[n] for n in plant.input_names])
    sim.reset(0.0, {"J1.w": W10}, u=u)
    sim.advance(10.0)
    locks = [e for e in sim.events if e.after == "stuck"]
    assert len(locks) == 1
    assert locks[0].t == pytest.approx(T_LOCK, abs=1e-9)
    assert sim.calls <= 5  # Illinois from the whole interval took ~10 (bracket to 1e-10 s)


def test_adams_and_bdf_agree_on_a_smooth_ode():
    b = PlantBuilder()
    src = b.add(TorqueSource("T"))
    j1, spring, j2 = b.add(Inertia("J1")), b.add(SpringDamper("k")), b.add(Inertia("J2"))
    b.connect(src.flange, j1.flange_a)
    b.connect(j1.flange_b, spring.flange_a)
    b.connect(spring.flange_b, j2.flange_a)
    plant = b.build()
    params = {"J1.J": 0.5, "J2.J": 1.5, "k.c": 200.0, "k.d": 0.5}
    runs = {
        method: simulate(
            plant,
            params,
            {"T.tau": 1.0},
            1.0,
            x0={"J1.w": 10.0},
            dt=0.01,
            options=SolverOptions(rtol=1e-9, atol=1e-11, method=method),
        )
        for method in ("bdf", "adams")
    }
    np.testing.assert_allclose(runs["adams"]["J1.w"], runs["bdf"]["J1.w"], rtol=0, atol=1e-6)


def test_unknown_integration_method_is_named():
    with pytest.raises(SimulationError, match="method"):
        SolverOptions(method="rk45")


# -- grazing: a stuck clutch whose torque reaches its capacity ------------------------------
# T drives J1; the clutch couples J2, which a damper d holds back. Stuck, the clutch torque
# T − J1·ẇ rises as the pair speeds up and reaches the capacity at w* with zero relative
# acceleration: slipping forward from there, the slip grows from zero with zero slope.
GRAZE_T, GRAZE_D = 35.0, 0.5
W_STAR = (GRAZE_T - (J1 + J2) * (GRAZE_T - CAPACITY) / J1) / GRAZE_D  # 30 rad/s
DTAU_DW = J1 * GRAZE_D / (J1 + J2)  # clutch torque per speed, stuck [N·m·s/rad]


def _grazing_rig():
    b = PlantBuilder()
    src = b.add(TorqueSource("T"))
    j1, clutch, j2 = b.add(Inertia("J1")), b.add(FrictionClutch("clutch")), b.add(Inertia("J2"))
    damper, ground = b.add(SpringDamper("damper")), b.add(Fixed("ground"))
    b.connect(src.flange, j1.flange_a)
    b.connect(j1.flange_b, clutch.flange_a)
    b.connect(clutch.flange_b, j2.flange_a)
    b.connect(j2.flange_b, damper.flange_a)
    b.connect(damper.flange_b, ground.flange)
    return b.build()


def test_grazing_stick_to_slip_does_not_chatter_and_slips_as_the_analytic_solution():
    plant = _grazing_rig()
    params = {**CLUTCH, "damper.c": 0.0, "damper.d": GRAZE_D}
    u = np.array([{"T.tau": GRAZE_T, "clutch.f_normal": F_NORMAL}[n] for n in plant.input_names])
    # start stuck 5e-9 N·m below the capacity (inside guard_tol) with the torque rising: the
    # clutch must slip, and slipping its relative acceleration is -1.7e-8 rad/s² — the size of
    # round-off, which the old rule (any rate below -guard_tol) read as "sticks again"
    w0 = W_STAR - 5e-9 / DTAU_DW
    sim = Simulator(plant, params, SolverOptions(rtol=1e-10, atol=1e-12))
    sim.reset(0.0, {"J1.w": w0, "J2.w": w0}, modes={"clutch.state": "stuck"}, u=u)
    assert sim.modes["clutch.state"] == "slip_forward"
    t = 0.5
    sim.advance(t)
    assert [e.after for e in sim.events] == ["slip_forward"]
    # slipping: J1 accelerates at (T − cap)/J1; J2 relaxes to cap/d with time constant J2/d
    w1 = w0 + (GRAZE_T - CAPACITY) / J1 * t
    w_inf = CAPACITY / GRAZE_D
    w2 = w_inf + (w0 - w_inf) * np.exp(-GRAZE_D * t / J2)
    state = sim.state_dict()
    assert state["J1.w"] == pytest.approx(w1, rel=1e-8)
    assert state["J2.w"] == pytest.approx(w2, rel=1e-8)


def test_negative_boundary_lookahead_is_named():
    with pytest.raises(SimulationError, match="boundary_lookahead"):
        SolverOptions(boundary_lookahead=-1.0)
