"""Small test rigs built from the basic library."""

from __future__ import annotations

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
    inputs: dict[str, SignalLike]
    t_final: float
    x0: dict[str, float] = field(default_factory=dict)
    plot_signals: tuple[str, ...] = ()


def dynamometer_speed_hold(speed_ref: float = 150.0, load_torque: float = 20.0) -> Example:
    """A PMDC dynamometer with a PID speed loop holds a loaded inertia at ``speed_ref``.

    Parameters
    ----------
    speed_ref
        Reference speed [rad/s].
    load_torque
        Constant torque braking the load inertia [N·m].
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
    return Example(
        title=f"PMDC dynamometer holding {speed_ref:g} rad/s against {load_torque:g} N·m",
        plant=b.build(),
        params=params,
        inputs={"pid.reference": speed_ref, "load_torque.tau": -load_torque},
        t_final=6.0,
        plot_signals=("load.w", "dyno.w", "dyno.tau_em", "shaft.tau", "pid.y"),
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
    )
