"""Switchable PID and Switch: declarations and the assembled DAE of every mode.

The DAE tests evaluate the assembled ``f``/``h`` of each mode combination at a chosen
point and compare with the hand-written equations; one short simulation checks that a
commanded ``frozen -> active`` change keeps the held integral (the hand-over of a
dynamometer from torque to speed control).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pytest

from ptctrl.errors import AssemblyError, ModeError
from ptctrl.plant import Plant, PlantBuilder
from ptctrl.plant.library import PID, Inertia, SpeedSensor, Switch, TorqueSource
from ptctrl.sim import simulate

GAINS = {"pid.kp": 2.5, "pid.ki": 4.0, "pid.kd": 0.3, "pid.T_d": 0.02}


def evaluate(
    plant: Plant,
    modes: Mapping[str, str],
    x: Mapping[str, float],
    u: Mapping[str, float],
    p: Mapping[str, float],
) -> tuple[dict[str, float], dict[str, float]]:
    """``(ẋ by name, y by name)`` of the DAE of ``modes`` at the point ``(x, u, p)``."""
    dae = plant.dae(modes)
    assert dae.is_ode
    assert set(x) == set(dae.x_names)
    assert set(u) == set(dae.u_names)
    args = (
        np.array([x[n] for n in dae.x_names]),
        np.zeros(0),
        np.array([u[n] for n in dae.u_names]),
        plant.parameter_vector(p),
    )
    xdot = np.array(dae.f(*args)).ravel()
    y = np.array(dae.h(*args)).ravel()
    return dict(zip(dae.x_names, xdot, strict=True)), dict(zip(dae.y_names, y, strict=True))


def standalone_pid(**options: object) -> Plant:
    b = PlantBuilder()
    b.add(PID("pid", **options))  # type: ignore[arg-type]
    return b.build()


# -- PID ---------------------------------------------------------------------------------
def test_plain_pid_declares_no_mode() -> None:
    plant = standalone_pid()
    assert plant.mode_variables == {}
    assert plant.dae().guard_info == ()


@pytest.mark.parametrize("initial", ["active", "frozen"])
def test_switchable_pid_declares_a_commanded_mode(initial: str) -> None:
    plant = standalone_pid(switchable=True, initial_mode=initial)
    mode = plant.mode_variables["pid.state"]
    assert mode.values == ("active", "frozen")
    assert mode.initial == initial
    assert mode.commanded
    for value in mode.values:
        assert plant.dae({"pid.state": value}).guard_info == ()


def test_pid_mode_options_are_checked() -> None:
    with pytest.raises(AssemblyError, match="initial_mode"):
        PID("pid", switchable=True, initial_mode="paused")
    with pytest.raises(AssemblyError, match="switchable=True"):
        PID("pid", initial_mode="frozen")
    with pytest.raises(ModeError):
        standalone_pid(switchable=True).dae({"pid.state": "held"})


REF, MEAS, XI, XF = 3.0, 1.2, 0.7, 0.4
E = REF - MEAS
ED = (E - XF) / GAINS["pid.T_d"]
Y = GAINS["pid.kp"] * E + GAINS["pid.ki"] * XI + GAINS["pid.kd"] * ED


@pytest.mark.parametrize(
    ("modes", "integral_rate"),
    [({}, E), ({"pid.state": "active"}, E), ({"pid.state": "frozen"}, 0.0)],
    ids=["plain", "active", "frozen"],
)
def test_pid_equations_per_mode(modes: dict[str, str], integral_rate: float) -> None:
    """Active: the plain PID; frozen: integral held, D filter and output unchanged."""
    plant = standalone_pid(switchable=bool(modes))
    xdot, y = evaluate(
        plant,
        modes,
        {"pid.integral": XI, "pid.e_filt": XF},
        {"pid.reference": REF, "pid.measurement": MEAS},
        GAINS,
    )
    assert xdot["pid.integral"] == pytest.approx(integral_rate, rel=1e-12, abs=1e-14)
    assert xdot["pid.e_filt"] == pytest.approx(ED, rel=1e-12)
    assert y["pid.y"] == pytest.approx(Y, rel=1e-12)


# -- Switch ------------------------------------------------------------------------------
def test_switch_declarations() -> None:
    b = PlantBuilder()
    b.add(Switch("sw", unit="A"))
    plant = b.build()
    mode = plant.mode_variables["sw.select"]
    assert (mode.values, mode.initial, mode.commanded) == (("a", "b"), "a", True)
    assert set(plant.input_names) == {"sw.in_a", "sw.in_b"}
    assert plant.input_units == {"sw.in_a": "A", "sw.in_b": "A"}
    assert plant.state_names == ()
    with pytest.raises(AssemblyError, match="initial"):
        Switch("sw", initial="c")
    b = PlantBuilder()
    b.add(Switch("sw", initial="b"))
    assert b.build().default_modes() == {"sw.select": "b"}


@pytest.mark.parametrize(("select", "expected"), [("a", -2.5), ("b", 7.25)])
def test_switch_passes_the_selected_input(select: str, expected: float) -> None:
    b = PlantBuilder()
    b.add(Switch("sw"))
    plant = b.build()
    _, y = evaluate(plant, {"sw.select": select}, {}, {"sw.in_a": -2.5, "sw.in_b": 7.25}, {})
    assert y == {"sw.y": expected}


def two_controller_rig(initial_b: str = "frozen") -> Plant:
    """PID ``ca`` (torque command a) and switchable PID ``cb`` -> Switch -> TorqueSource ->
    Inertia ``J``; both controllers measure the speed of ``J``."""
    b = PlantBuilder()
    ca_, cb = b.add(PID("ca", switchable=True)), b.add(PID("cb", switchable=True))
    sw, src = b.add(Switch("sw")), b.add(TorqueSource("src"))
    j, speed = b.add(Inertia("J")), b.add(SpeedSensor("speed"))
    b.connect(ca_.y, sw.in_a)
    b.connect(cb.y, sw.in_b)
    b.connect(sw.y, src.tau)
    b.connect(src.flange, j.flange_a)
    b.connect(j.flange_b, speed.flange)
    b.connect(speed.w, ca_.measurement)
    b.connect(speed.w, cb.measurement)
    return b.build()


RIG_P = {"J.J": 0.5, "ca.kp": 2.0, "ca.ki": 1.0, "cb.kp": 5.0, "cb.ki": 3.0}


@pytest.mark.parametrize(
    ("modes", "driver"),
    [
        ({"sw.select": "a", "ca.state": "active", "cb.state": "frozen"}, "ca"),
        ({"sw.select": "b", "ca.state": "frozen", "cb.state": "active"}, "cb"),
    ],
)
def test_switch_hands_the_actuator_between_controllers(modes: dict[str, str], driver: str) -> None:
    plant = two_controller_rig()
    w, refs = 4.0, {"ca.reference": 10.0, "cb.reference": 6.0}
    integral = {"ca": 0.3, "cb": -1.5}
    x = {"J.w": w, "ca.e_filt": 0.0, "cb.e_filt": 0.0}
    x |= {f"{c}.integral": v for c, v in integral.items()}
    xdot, _ = evaluate(plant, modes, x, refs, RIG_P)
    e = {c: refs[f"{c}.reference"] - w for c in integral}
    out = {c: RIG_P[f"{c}.kp"] * e[c] + RIG_P[f"{c}.ki"] * integral[c] for c in integral}
    assert xdot["J.w"] == pytest.approx(out[driver] / RIG_P["J.J"], rel=1e-12)
    for c in integral:
        rate = e[c] if modes[f"{c}.state"] == "active" else 0.0
        assert xdot[f"{c}.integral"] == pytest.approx(rate, abs=1e-14)
    energy = np.array(plant.dae(modes).energy(*_point(plant, modes, x, refs))).ravel()
    assert energy[0] == pytest.approx(0.5 * RIG_P["J.J"] * w**2)  # only the inertia stores


def _point(
    plant: Plant, modes: Mapping[str, str], x: Mapping[str, float], u: Mapping[str, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    dae = plant.dae(modes)
    return (
        np.array([x[n] for n in dae.x_names]),
        np.zeros(0),
        np.array([u[n] for n in dae.u_names]),
        plant.parameter_vector(RIG_P),
    )


def test_frozen_integral_is_held_and_resumes_after_the_command() -> None:
    """Simulated hand-over ``a -> b`` at t = 1 s: ``cb``'s integral stays at its start
    until then (bumpless preset), then integrates; ``ca``'s integral stops there."""
    plant = two_controller_rig()
    t_switch, preset = 1.0, 2.0
    res = simulate(
        plant,
        RIG_P,
        {"ca.reference": 10.0, "cb.reference": 12.0},
        2.0,
        x0={"cb.integral": preset},
        modes={"ca.state": "active", "cb.state": "frozen", "sw.select": "a"},
        dt=0.05,
        mode_schedule=[(t_switch, {"sw.select": "b", "ca.state": "frozen", "cb.state": "active"})],
    )
    before, after = res.t < t_switch, res.t > t_switch
    np.testing.assert_array_equal(res["cb.integral"][before], preset)
    assert np.ptp(res["cb.integral"][after]) > 0.1
    held = res["ca.integral"][np.searchsorted(res.t, t_switch)]
    np.testing.assert_allclose(res["ca.integral"][after], held, rtol=0, atol=1e-12)
    # the switch output follows the selected controller on both sides of the switch
    np.testing.assert_allclose(res["sw.y"][before], res["ca.y"][before], rtol=1e-12)
    np.testing.assert_allclose(res["sw.y"][after], res["cb.y"][after], rtol=1e-12)
    assert [e.path for e in res.events] == ["ca.state", "cb.state", "sw.select"]
