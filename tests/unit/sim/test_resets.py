"""Discrete state updates at events: the triggered sampler latches speed once per cycle."""

import numpy as np
import pytest

from ptctrl.errors import ModeError
from ptctrl.plant import Component, PlantBuilder
from ptctrl.plant.library import Inertia, TorqueSource, TriggeredSampler
from ptctrl.sim import SolverOptions, simulate


class _Crank(Component):
    """Integrates its flange speed to an angle and outputs angle and speed."""

    def __init__(self, name):
        super().__init__(name)
        self.flange = self.add_flange("flange")
        self.theta = self.add_state("theta", "rad")
        self.angle = self.add_output("angle", "rad")
        self.speed = self.add_output("speed", "rad/s")

    def equations(self, eq):
        eq.add(eq.der(self.theta.sym) - self.flange.w, self.flange.tau)
        eq.output(self.angle, self.theta.sym)
        eq.output(self.speed, self.flange.w)


def _plant():
    b = PlantBuilder()
    src, j, crank = b.add(TorqueSource("T")), b.add(Inertia("J")), b.add(_Crank("crank"))
    sampler = b.add(TriggeredSampler("sampler"))
    b.connect(src.flange, j.flange_a)
    b.connect(j.flange_b, crank.flange)
    b.connect(crank.angle, sampler.angle)
    b.connect(crank.speed, sampler.u)
    return b.build()


def test_sampler_latches_speed_every_720_degrees_of_an_accelerating_crank():
    # J = 1, T = 10: θ = 5 t², samples at θ = 4πk, i.e. t_k = sqrt(4πk/5), w = 10 t_k
    res = simulate(
        _plant(),
        {"J.J": 1.0},
        {"T.tau": 10.0},
        3.0,
        dt=0.01,
        options=SolverOptions(rtol=1e-11, atol=1e-12),
    )
    t_k = np.sqrt(4 * np.pi * np.arange(1, 4) / 5)
    events = [e.t for e in res.events if e.path == "sampler.phase"]
    np.testing.assert_allclose(events, t_k, atol=1e-7)
    for k, t in enumerate(t_k):
        held = res.at(t + 0.02)["sampler.y"]
        assert held == pytest.approx(10 * t, rel=1e-7), k
    # between samples the held speed does not follow the crank
    assert res.at(2.0)["sampler.y"] == pytest.approx(10 * t_k[0], rel=1e-7)


def test_motion_states_cannot_be_reset():
    from ptctrl.plant import Mode

    class Bad(Inertia):
        modes_declared = (Mode("phase", ("a", "b"), "a"),)

        def equations(self, eq):
            super().equations(eq)
            eq.reset("phase", self.w, 0.0)

    b = PlantBuilder()
    src, j = b.add(TorqueSource("T")), b.add(Bad("J"))
    b.connect(src.flange, j.flange_a)
    with pytest.raises(ModeError, match=r"J\.w: motion states cannot be reset"):
        b.build()
