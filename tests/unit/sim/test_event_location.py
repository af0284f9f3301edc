"""Event location by Newton on the guard, and the Adams option of the integrator."""

import numpy as np
import pytest

from ptctrl.errors import SimulationError
from ptctrl.plant import PlantBuilder
from ptctrl.plant.library import FrictionClutch, Inertia, SpringDamper, TorqueSource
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
