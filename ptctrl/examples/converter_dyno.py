"""The torque-converter dynamometer test bench of thesis §3.1.2 (Figs. 3.6–3.12).

Two PMDC dynamometers with ideal current drives (:data:`DYNAMOMETER`, the machine of
:class:`~ptctrl.plant.library.dynamometer.Dynamometer` with a 0.1 kg·m² armature) hold
the converter between them::

    pump_dyno ─ pump_torque (sensor) ─ converter.pump
    converter.turbine ─ turbine_torque (sensor) ─ turbine_dyno
                     └ turbine_speed (sensor)

Both torque sensors are mounted with ``flange_a`` on the dynamometer side, so their
outputs are the shaft torques *acting on the converter*: ``pump_torque.tau = τ_p`` and
``turbine_torque.tau = τ_t`` (``τ_t < 0`` while the turbine is loaded).

Control:

- ``pump_pid`` (K_P = 1 A/(N·m), K_I = 100 A/(N·m·s), K_D = 0.01 A·s/(N·m), as in the
  thesis) makes ``τ_p`` follow the pump torque reference; its output is the pump drive's
  current command.
- On the turbine side a :class:`~ptctrl.plant.library.Switch` ``turbine_switch`` feeds the
  turbine drive from the torque controller ``torque_pid`` (``select = "a"``) or from the
  speed controller ``speed_pid`` (``"b"``). Both controllers are switchable
  (:class:`~ptctrl.plant.library.PID` with ``switchable=True``): the one not selected is
  frozen, so its integral does not wind up. At ``t_switch`` the ``mode_schedule`` selects
  ``b``, activates ``speed_pid`` and freezes ``torque_pid``.

The hand-over is bumpless: the example trims the converter at the end of the torque-control
phase (stator locked, ``τ_p`` and ``τ_t`` held) and starts the speed reference at that
turbine speed and ``speed_pid.integral`` at ``i*/K_I`` (``i*`` the turbine drive current
there), so at ``t_switch`` the speed controller outputs the current the torque controller
was giving.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from ptctrl.examples.rigs import Example
from ptctrl.plant import Plant, PlantBuilder
from ptctrl.plant.converter import TorqueConverter
from ptctrl.plant.library import PID, SpeedSensor, Switch, TorqueSensor
from ptctrl.plant.library.dynamometer import Dynamometer
from ptctrl.sim import SimulationResult, SolverOptions, simulate

__all__ = [
    "DEFAULT_PARAMS",
    "DYNAMOMETER",
    "PUMP_TORQUE_REF",
    "TURBINE_SPEED_REF",
    "TURBINE_TORQUE_REF",
    "DynamometerExample",
    "build_bench",
    "converter_dynamometer",
]

#: The machine of both dynamometers: a 1 N·m/A machine with a stiff current drive. The
#: bench drives it through its own loops (torque PIDs, the switched speed PI below), so
#: only the machine's numbers of the record are used.
DYNAMOMETER = Dynamometer(J=0.1)
#: Parameters of the bench (the converter keeps its Table 3.1 defaults).
DEFAULT_PARAMS: dict[str, float] = {
    **DYNAMOMETER.machine_parameters("pump_dyno"),
    **DYNAMOMETER.machine_parameters("turbine_dyno"),
    # pump torque loop: the thesis's gains
    "pump_pid.kp": 1.0,
    "pump_pid.ki": 100.0,
    "pump_pid.kd": 0.01,
    # turbine torque loop: the same gains
    "torque_pid.kp": 1.0,
    "torque_pid.ki": 100.0,
    "torque_pid.kd": 0.01,
    # turbine speed loop (PI): 5 N·m/(rad/s) against ~0.13 kg·m² (about 40 rad/s)
    "speed_pid.kp": 5.0,
    "speed_pid.ki": 20.0,
    "speed_pid.kd": 0.0,
}

#: Input names of the bench.
PUMP_TORQUE_REF = "pump_pid.reference"
TURBINE_TORQUE_REF = "torque_pid.reference"
TURBINE_SPEED_REF = "speed_pid.reference"


@dataclass(frozen=True)
class DynamometerExample(Example):
    """An :class:`~ptctrl.examples.rigs.Example` with commanded mode changes.

    Attributes
    ----------
    mode_schedule
        ``(t, {mode path: value})`` commands for :func:`ptctrl.sim.simulate`.
    handover
        The trimmed state at the end of the torque-control phase: ``w_p``, ``w_t``
        [rad/s], ``Q`` [m³/s], ``i_turbine`` [A] (turbine drive current) and ``t_switch``
        [s].
    """

    mode_schedule: tuple[tuple[float, dict[str, str]], ...] = ()
    handover: dict[str, float] = field(default_factory=dict)

    def simulate(
        self, dt: float = 0.01, *, options: SolverOptions | None = None
    ) -> SimulationResult:
        """Run the experiment with output (and reference-hold) interval ``dt`` [s]."""
        return simulate(
            self.plant,
            self.params,
            self.inputs,
            self.t_final,
            x0=self.x0,
            dt=dt,
            mode_schedule=self.mode_schedule,
            options=options,
        )


def build_bench() -> Plant:
    """The bench plant: converter (hybrid), two current-driven dynamometers, sensors and
    the three controllers. Inputs: :data:`PUMP_TORQUE_REF`, :data:`TURBINE_TORQUE_REF`,
    :data:`TURBINE_SPEED_REF`."""
    b = PlantBuilder()
    pump_dyno = b.add(DYNAMOMETER.machine("pump_dyno"))
    pump_torque = b.add(TorqueSensor("pump_torque"))
    tc = b.add(TorqueConverter("converter", variant="hybrid"))
    turbine_torque = b.add(TorqueSensor("turbine_torque"))
    turbine_dyno = b.add(DYNAMOMETER.machine("turbine_dyno"))
    turbine_speed = b.add(SpeedSensor("turbine_speed"))
    pump_pid = b.add(PID("pump_pid", input_unit="N*m", output_unit="A"))
    torque_pid = b.add(PID("torque_pid", input_unit="N*m", output_unit="A", switchable=True))
    speed_pid = b.add(
        PID(
            "speed_pid",
            input_unit="rad/s",
            output_unit="A",
            switchable=True,
            initial_mode="frozen",
        )
    )
    switch = b.add(Switch("turbine_switch", unit="A", initial="a"))

    b.connect(pump_dyno.flange, pump_torque.flange_a)
    b.connect(pump_torque.flange_b, tc.pump)
    b.connect(turbine_dyno.flange, turbine_torque.flange_a)
    b.connect(turbine_torque.flange_b, tc.turbine)
    b.connect(tc.turbine, turbine_speed.flange)

    b.connect(pump_torque.tau, pump_pid.measurement)
    b.connect(pump_pid.y, pump_dyno.i_cmd)
    b.connect(turbine_torque.tau, torque_pid.measurement)
    b.connect(turbine_speed.w, speed_pid.measurement)
    b.connect(torque_pid.y, switch.in_a)
    b.connect(speed_pid.y, switch.in_b)
    b.connect(switch.y, turbine_dyno.i_cmd)
    return b.build()


def _handover(
    params: Mapping[str, float], pump_torque: float, turbine_torque: float
) -> dict[str, float]:
    """Steady state of the torque-control phase (stator locked) and the drive current."""
    from ptctrl.linearize import find_operating_point
    from ptctrl.plant.converter.benches import (
        PUMP_TORQUE,
        TURBINE_TORQUE,
        converter_between_torque_sources,
    )

    bench = converter_between_torque_sources(variant="hybrid")
    converter_params = {k: v for k, v in params.items() if k.startswith("converter.")}
    op = find_operating_point(
        bench,
        converter_params,
        modes={"converter.stator": "locked"},
        fix={PUMP_TORQUE: pump_torque, TURBINE_TORQUE: turbine_torque},
        guess={"converter.w_p": 240.0, "converter.w_t": 100.0, "converter.Q": 0.07},
    )
    w_t = op["converter.w_t"]
    # turbine drive at rest in the steady state: 0 = k i - d w - τ_t
    i_t = (turbine_torque + params["turbine_dyno.d"] * w_t) / params["turbine_dyno.k"]
    return {"w_p": op["converter.w_p"], "w_t": w_t, "Q": op["converter.Q"], "i_turbine": i_t}


def converter_dynamometer(
    *,
    pump_torque: float = 120.0,
    pump_torque_final: float = -180.0,
    pump_ramp: float = 3.0,
    turbine_torque: float = -200.0,
    load_delay: float = 0.1,
    load_ramp: float = 0.5,
    turbine_speed: float = 350.0,
    speed_ramp: float = 2.0,
    t_switch: float = 10.0,
    t_final: float = 20.0,
    params: Mapping[str, float] | None = None,
) -> DynamometerExample:
    """Forward to reverse flow on the converter dynamometer bench (thesis Figs. 3.9–3.12).

    From rest, the pump dynamometer holds the pump shaft torque at ``pump_torque`` and the
    turbine dynamometer loads the turbine with ``turbine_torque``, reached by a ramp over
    ``load_ramp`` after ``load_delay`` (a load applied while the fluid is still at rest
    would turn the turbine backwards). The pump races ahead, the stator frees for a moment
    and the bench settles in torque multiplication (stator locked, speed ratio ≈ 0.42). At
    ``t_switch`` the turbine dynamometer changes to speed control and drives the turbine
    from its speed there to ``turbine_speed`` (ramp over ``speed_ramp``), while the pump
    torque reference ramps from ``pump_torque`` to ``pump_torque_final`` over
    ``pump_ramp``. With the defaults the flow reverses about 1.1 s after the switch and the
    bench settles at a speed ratio of about 1.7 with the turbine driving the pump
    (``τ_t ≈ −τ_p ≈ 180 N·m``, stator free).

    Parameters
    ----------
    pump_torque
        Pump shaft torque reference before ``t_switch`` [N·m].
    pump_torque_final
        Pump shaft torque reference at the end of the ramp [N·m] (< 0: the pump
        dynamometer brakes, the converter drives it).
    pump_ramp
        Duration of the pump torque ramp after ``t_switch`` [s].
    turbine_torque
        Turbine shaft torque in the torque-control phase [N·m] (< 0: loaded).
    load_delay
        Time the turbine load stays at zero after ``t = 0`` while the fluid gets going [s].
    load_ramp
        Rise time of the turbine load from zero to ``turbine_torque`` [s].
    turbine_speed
        Final turbine speed reference of the speed-control phase [rad/s].
    speed_ramp
        Duration of the turbine speed ramp after ``t_switch`` [s].
    t_switch
        Hand-over from torque to speed control [s].
    t_final
        End time [s].
    params
        Parameter overrides by path, merged over :data:`DEFAULT_PARAMS` and the component
        defaults (also used for the hand-over trim).

    Returns
    -------
    DynamometerExample
        Plant, parameters, reference tables, the initial integrator preset of the speed
        controller, the ``mode_schedule`` of the hand-over and the trimmed hand-over point.

    Raises
    ------
    ptctrl.errors.OperatingPointError
        If the converter has no torque-multiplication steady state for the given torques
        (the load exceeds what the converter delivers at stall).
    """
    if not 0.0 < t_switch < t_final:
        raise ValueError(f"t_switch ({t_switch}) must lie in (0, t_final = {t_final})")
    if min(pump_ramp, load_ramp, speed_ramp) <= 0.0 or load_delay < 0.0:
        raise ValueError("ramp durations must be positive and load_delay >= 0")
    if load_delay + load_ramp >= t_switch:
        raise ValueError("the turbine load must be established before t_switch")
    merged = {**DEFAULT_PARAMS, **dict(params or {})}
    plant = build_bench()
    hand = _handover(merged, pump_torque, turbine_torque)
    hand["t_switch"] = t_switch

    inputs = {
        PUMP_TORQUE_REF: (
            [0.0, t_switch, t_switch + pump_ramp, max(t_final, t_switch + pump_ramp) + 1.0],
            [pump_torque, pump_torque, pump_torque_final, pump_torque_final],
        ),
        TURBINE_TORQUE_REF: (
            [0.0, load_delay, load_delay + load_ramp, t_final + load_delay + load_ramp],
            [0.0, 0.0, turbine_torque, turbine_torque],
        ),
        TURBINE_SPEED_REF: (
            [0.0, t_switch, t_switch + speed_ramp, max(t_final, t_switch + speed_ramp) + 1.0],
            [hand["w_t"], hand["w_t"], turbine_speed, turbine_speed],
        ),
    }
    ki = merged["speed_pid.ki"]
    x0 = {"speed_pid.integral": hand["i_turbine"] / ki} if ki != 0.0 else {}
    schedule = (
        (
            t_switch,
            {
                "turbine_switch.select": "b",
                "speed_pid.state": "active",
                "torque_pid.state": "frozen",
            },
        ),
    )
    return DynamometerExample(
        title=(
            f"Converter dynamometer: τ_p {pump_torque:g} → {pump_torque_final:g} N·m, "
            f"τ_t {turbine_torque:g} N·m, then w_t → {turbine_speed:g} rad/s at "
            f"t = {t_switch:g} s"
        ),
        plant=plant,
        params=merged,
        inputs=inputs,
        t_final=t_final,
        x0=x0,
        plot_signals=(
            "pump_torque.tau",
            "turbine_torque.tau",
            "converter.w_p",
            "converter.w_t",
            "converter.w_s",
            "converter.Q",
        ),
        mode_schedule=schedule,
        handover=hand,
    )
