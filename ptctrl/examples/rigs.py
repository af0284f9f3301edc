"""Small test rigs built from the basic library."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from ptctrl.plant import Plant, PlantBuilder
from ptctrl.plant.library import (
    PID,
    FrictionClutch,
    Inertia,
    PMDCMotor,
    SpeedSensor,
    SpringDamper,
    TorqueSource,
)
from ptctrl.sim.inputs import SignalLike

__all__ = ["Example", "clutch_engagement", "dynamometer_speed_hold"]


@dataclass(frozen=True)
class Example:
    """A plant with the parameters, inputs and initial state of one experiment."""

    title: str
    plant: Plant
    params: dict[str, float]
    #: Input signals by input path (read only: the experiment does not change them).
    inputs: Mapping[str, SignalLike]
    t_final: float
    x0: dict[str, float] = field(default_factory=dict)
    plot_signals: tuple[str, ...] = ()
    #: Axis label with unit of each plotted signal (``"load speed [rad/s]"``).
    signal_labels: dict[str, str] = field(default_factory=dict)
    #: What the experiment does, in a sentence or two (for a report).
    description: str = ""


def dynamometer_speed_hold(
    speed_ref: float = 150.0, load_torque: float = 20.0, load_step_time: float = 1.0
) -> Example:
    """A PMDC dynamometer with a PID speed loop holds a loaded inertia at ``speed_ref``.

    The rig starts in its steady state at ``speed_ref`` without load (speeds at the
    reference, no shaft twist, the armature current of the machine's viscous loss, the
    PID integral holding the armature voltage, no derivative kick), and the load torque
    comes on as a step at ``load_step_time``. A start from rest would instead hand the
    unlimited PID the whole speed error at t = 0 (kp · 150 rad/s = 750 V on a 0.2 Ω
    armature): a ~2000 N·m torque spike that is no part of holding a speed.

    Parameters
    ----------
    speed_ref
        Reference speed [rad/s].
    load_torque
        Torque braking the load inertia from ``load_step_time`` on [N·m].
    load_step_time
        When the load comes on [s].
    """
    b = PlantBuilder()
    motor = b.add(PMDCMotor("dyno"))
    shaft, load = b.add(SpringDamper("shaft")), b.add(Inertia("load"))
    brake = b.add(TorqueSource("load_torque"))
    sensor, pid = b.add(SpeedSensor("speed")), b.add(PID("pid"))
    b.connect(motor.flange, shaft.flange_a)
    b.connect(shaft.flange_b, load.flange_a)
    b.connect(load.flange_b, brake.flange)
    b.connect(load.flange_b, sensor.flange)
    b.connect(sensor.w, pid.measurement)
    b.connect(pid.y, motor.v)
    params = {
        "dyno.J": 0.05,
        "dyno.R": 0.2,
        "dyno.L": 2e-3,
        "dyno.k": 0.8,
        "shaft.c": 2e3,
        "shaft.d": 5.0,
        "load.J": 0.5,
        "pid.kp": 5.0,
        "pid.ki": 20.0,
    }
    # steady state at the reference, unloaded: tau_em = d w, v = R i + k w, e = 0
    current = PMDCMotor.d.required_default() * speed_ref / params["dyno.k"]
    voltage = params["dyno.R"] * current + params["dyno.k"] * speed_ref
    ramp = 1e-3  # [s] the load step, as a table the integrator steps onto
    return Example(
        title=f"PMDC dynamometer holding {speed_ref:g} rad/s against {load_torque:g} N·m",
        plant=b.build(),
        params=params,
        inputs={
            "pid.reference": speed_ref,
            "load_torque.tau": (
                (0.0, load_step_time, load_step_time + ramp),
                (0.0, 0.0, -load_torque),
            ),
        },
        t_final=6.0,
        x0={
            "dyno.w": speed_ref,
            "load.w": speed_ref,
            "dyno.i_a": current,
            "shaft.phi_rel": 0.0,
            "pid.integral": voltage / params["pid.ki"],
            "pid.e_filt": 0.0,
        },
        plot_signals=("load.w", "dyno.w", "dyno.tau_em", "shaft.tau", "pid.y"),
        signal_labels={
            "load.w": "load speed [rad/s]",
            "dyno.w": "dynamometer speed [rad/s]",
            "dyno.tau_em": "motor torque [N·m]",
            "shaft.tau": "shaft torque [N·m]",
            "pid.y": "armature voltage [V]",
        },
        description=(
            f"The rig starts in steady state at {speed_ref:g} rad/s without load (speeds at "
            "the reference, PID integral holding the armature voltage); a "
            f"{load_torque:g} N·m load comes on at t = {load_step_time:g} s and the speed "
            "loop pulls the speed back. The shaft torque is the one the load exerts on the "
            "shaft (the acausal sign convention): negative while the shaft drives the load."
        ),
    )


def clutch_engagement(normal_force: float = 400.0) -> Example:
    """A spinning inertia is clutched to one at rest; the clutch slips, then locks.

    Parameters
    ----------
    normal_force
        Clamp force on the friction faces [N].
    """
    b = PlantBuilder()
    src = b.add(TorqueSource("T"))
    j1, clutch, j2 = b.add(Inertia("J1")), b.add(FrictionClutch("clutch")), b.add(Inertia("J2"))
    b.connect(src.flange, j1.flange_a)
    b.connect(j1.flange_b, clutch.flange_a)
    b.connect(clutch.flange_b, j2.flange_a)
    return Example(
        title="Friction clutch engagement: slip, then lock-up",
        plant=b.build(),
        params={"J1.J": 0.4, "J2.J": 1.2},
        inputs={"T.tau": 5.0, "clutch.f_normal": normal_force},
        t_final=5.0,
        x0={"J1.w": 100.0},
        plot_signals=("J1.w", "J2.w", "clutch.tau_c", "clutch.w_rel"),
        signal_labels={
            "J1.w": "driving inertia speed [rad/s]",
            "J2.w": "driven inertia speed [rad/s]",
            "clutch.tau_c": "clutch torque [N·m]",
            "clutch.w_rel": "clutch slip speed [rad/s]",
        },
        description=(
            f"J1 spins at 100 rad/s, J2 is at rest; the clutch is clamped with "
            f"{normal_force:g} N from t = 0, slips while its friction torque evens the "
            "speeds and locks when the slip reaches zero (the event below)."
        ),
    )
