"""A controller run on sensor readings, with the ECU's estimator in front of it.

:class:`SensorFeedback` wraps any controller: every sample it moves the
:class:`~ptctrl.mpc.road_estimation.RoadGradeMassEkf` on and corrects it with the
readings, hands the controller the estimate under the signal paths it measures, and
announces the estimated grade to controllers that preview one
(:class:`GradeEstimateInput`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ptctrl.errors import PtctrlError
from ptctrl.mpc.road_estimation import ROAD_STATES, RoadGradeMassEkf

__all__ = ["GradeEstimateInput", "SensorFeedback", "announce_grade"]


@runtime_checkable
class GradeEstimateInput(Protocol):
    """A controller that previews the road grade and takes an estimate of it."""

    def set_grade_estimate(self, grade: float) -> None:
        """Road grade [rad] to preview from now on."""
        ...


def announce_grade(controller: object, grade: float) -> None:
    """Give ``controller`` the grade [rad] to preview from now on, if it previews one
    (:class:`GradeEstimateInput`: the throttle and shift MPCs); a controller that does
    not (the baselines react to the speed error alone) is left as it is."""
    if isinstance(controller, GradeEstimateInput):
        controller.set_grade_estimate(float(grade))


class SensorFeedback:
    """A controller run on sensor readings: the ECU's estimator in front of it.

    Every sample the :class:`RoadGradeMassEkf` is first moved over the last sample with
    the pedals applied (time update), then corrected by the readings (measurement
    update); the wrapped controller then reads, under the signal paths it measures, the
    estimate: the control model's states, the brake torque the model gives, the speeds
    and the temperature as sensed (the lock-up slip controller needs the sensed turbine
    speed), and the ECU's own signals. The estimated grade, as the model's equivalent
    (mass folded in, :meth:`RoadGradeMassEkf.equivalent_grade`) and followed along the
    road over :attr:`ANNOUNCE_LENGTH`, is announced to it (:func:`announce_grade`) when
    ``announce`` is set. The variant follows the lock-up clutch: locked when the last
    lock-up mode commanded is not ``open`` (the clutch slips or holds) and the sensed
    slip is below 3 rad/s. The grade is learnt whenever the car rolls under a known
    gear: not below :attr:`ADAPT_SPEED` (held at rest the brake carries the car, and the
    model fades the brake out there), not within :attr:`ADAPT_AFTER_SHIFT` of a gear
    command (the model's gear is ideal, the plant's shift takes its time); under the
    brake it is learnt with the brake's uncertainty in the force balance
    (:attr:`RoadEkfTuning.brake_gain`), since a road ramping while the car brakes to a
    stop would otherwise be found only at the next launch, by the mass. The mass is
    learnt only in traction and under excitation (as the recursive estimators of Vahidi
    et al. 2005): with the brake released over the last second, the throttle open (at a
    closed throttle the engine's drag, the least known torque of the model, pulls the
    car) and the car accelerated by it, a sensed acceleration over the last second of
    at least :attr:`MASS_EXCITATION` (a deceleration with the throttle just open is a
    pedal change-over, where the brake's and the engine's transients dominate the
    force balance and pushed the mass by 3 % on a stop of UDDS) — at a steady
    speed only ``m·(g·sinθ + …)`` is observed, one equation for two unknowns, and the
    grade's walk explains it.

    Parameters
    ----------
    controller
        The controller (reads full-state paths, e.g. an MPC).
    ekf
        The estimator.
    provides
        Paths the sensors provide (``SensorSet.provides``).
    initial_gear
        Gear the plant starts in.
    announce
        Announce the estimated grade to ``controller``.

    Notes
    -----
    ``Action.info["estimate"]`` logs the grade, the mass factor, their standard
    deviations and the equivalent grade of every sample.
    """

    #: Least speed [m/s] at which the road is learnt.
    ADAPT_SPEED = 1.0
    #: Time [s] after a gear command during which it is not.
    ADAPT_AFTER_SHIFT = 1.5
    #: Least acceleration [m/s²] over the last second at which the mass is learnt.
    MASS_EXCITATION = 0.3
    #: Least throttle [1] at which the mass is learnt.
    MASS_THROTTLE = 0.02
    #: Distance [m] over which the announced grade follows the estimate (first order
    #: along the road): the MPCs preview the grade over their horizon (hundreds of
    #: metres at speed), to which the estimate's sample-to-sample wander is noise that
    #: would reach the pedals and the gear plan. 60 m lags a 6 %-in-150 m ramp by 2.4 %
    #: at most, which the speed feedback takes up (measured on UDDS: speed RMS
    #: +0.04 km/h against the true grade, jerk +7 %, against +11 % at 20 m).
    ANNOUNCE_LENGTH = 60.0

    def __init__(
        self,
        controller: Any,
        ekf: RoadGradeMassEkf,
        provides: Sequence[str],
        *,
        initial_gear: int = 1,
        announce: bool = True,
    ) -> None:
        from ptctrl.mpc.control_model import gear_parameters

        self.controller, self.ekf = controller, ekf
        self.provides = tuple(provides)
        self.initial_gear, self.announce = int(initial_gear), bool(announce)
        self._gears = {g: gear_parameters(ekf.params, g) for g in range(1, 5)}
        self.reset(0.0)

    @property
    def measurements(self) -> tuple[str, ...]:
        return self.provides

    def reset(self, t0: float) -> None:
        self.controller.reset(t0)
        self.ekf.reset()
        self.gear, self.lockup = self.initial_gear, "open"
        self._last: tuple[np.ndarray, np.ndarray] | None = None
        self._t_shift = -np.inf
        self._adapt = False
        self._states: dict[str, float] = {}
        self._adapt_mass = False
        self._speeds: deque[float] = deque(maxlen=11)
        self._brakes: deque[float] = deque(maxlen=11)
        self._announced: float | None = None

    def _q(self, y: Mapping[str, float]) -> np.ndarray:
        ratio, eff = self._gears[self.gear]
        return np.array([ratio, eff, 0.0, float(y["engine.T_m"])])

    def step(self, t: float, y: Mapping[str, float]) -> Any:
        from ptctrl.sim.closed_loop import Action

        ekf = self.ekf
        if self._last is not None:
            ekf.predict(*self._last)
        slip = abs(float(y["engine.w"]) - float(y["converter.w_t"]))
        variant = "locked" if self.lockup != "open" and slip < 3.0 else "open"
        u = np.array([float(y["engine.throttle"]), float(y["brake.command"])])
        q = self._q(y)
        self._adapt = (
            float(y["vehicle.v"]) >= self.ADAPT_SPEED
            and t - self._t_shift >= self.ADAPT_AFTER_SHIFT
        )
        speeds = self._speeds
        speeds.append(float(y["vehicle.v"]))
        self._brakes.append(u[1])
        accel = (speeds[-1] - speeds[0]) / max(self.ekf.dt * (len(speeds) - 1), 1e-9)
        self._adapt_mass = (
            self._adapt
            and max(self._brakes) <= 0.01
            and len(speeds) == speeds.maxlen
            and accel >= self.MASS_EXCITATION
            and u[0] >= self.MASS_THROTTLE
        )
        x = ekf.update(variant, y, u, q, adapt=self._adapt, adapt_mass=self._adapt_mass)
        # the other variant's states keep their last estimates (read, not used, by an
        # MPC solving this variant)
        est = self._states
        est.update(y)
        n = len(ekf.names) - len(ROAD_STATES)
        est.update(zip(ekf.names[:n], map(float, x[:n]), strict=True))
        est["engine.torque_brake"] = float(ekf.outputs[3])
        est["engine.w"] = float(y["engine.w"]) if variant == "locked" else est["engine.w"]
        missing = [n for n in self.controller.measurements if n not in est]
        if missing:
            raise PtctrlError(f"sensor feedback: no sensor or estimate provides {missing}")
        equivalent = ekf.equivalent_grade()
        if self._announced is None:
            self._announced = equivalent
        else:
            travelled = abs(float(est["vehicle.v"])) * ekf.dt
            self._announced += -np.expm1(-travelled / self.ANNOUNCE_LENGTH) * (
                equivalent - self._announced
            )
        if self.announce:
            announce_grade(self.controller, self._announced)
        action = self.controller.step(t, {n: est[n] for n in self.controller.measurements})
        gear = action.modes.get("gearbox.gear")
        if gear is not None:
            self.gear, self._t_shift = int(gear), t
        self.lockup = action.modes.get("converter.lockup", self.lockup)
        u_applied = np.array(
            [
                float(action.inputs.get("engine.throttle", u[0])),
                float(action.inputs.get("brake.command", u[1])),
            ]
        )
        self._last = (u_applied, self._q(y))
        s_grade, s_mass = ekf.std
        info = dict(action.info)
        info["estimate"] = {
            "grade": ekf.grade,
            "mass_factor": ekf.mass_factor,
            "grade_std": s_grade,
            "mass_factor_std": s_mass,
            "equivalent_grade": equivalent,
            "announced_grade": self._announced,
            "variant": variant,
            "adapt": self._adapt,
            "adapt_mass": self._adapt_mass,
            "vehicle.v": est["vehicle.v"],
            "vehicle.v_std": ekf.state_std("vehicle.v"),
        }
        return Action(action.inputs, action.modes, info)
