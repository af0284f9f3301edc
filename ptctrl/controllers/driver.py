"""Driver model: speed tracking by accelerator and brake pedals."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ptctrl.cycles import DriveCycle

__all__ = ["Driver", "DriverGains"]


@dataclass(frozen=True)
class DriverGains:
    """Driver tuning.

    Attributes
    ----------
    kp
        Pedal per speed error [1/(m/s)].
    ki
        Pedal per integrated speed error [1/m].
    preview_s
        How far ahead the driver reads the trace [s] (feed-forward of the coming
        acceleration; 0 disables the preview).
    ff_gain
        Pedal per required wheel force, as a fraction of ``force_full_pedal`` (1 = exact
        inverse of the nominal map).
    force_full_pedal
        Traction force [N] the driver expects at full throttle (a rough inverse of the
        powertrain: engine peak torque × overall first-gear ratio × converter torque ratio
        / wheel radius, derated).
    brake_force_full
        Braking force [N] at full brake pedal (brake capacity / wheel radius).
    coast_force
        Deceleration force [N] the driver expects from rolling, drag and engine braking
        with both pedals released: below it, the driver brakes.
    """

    kp: float = 0.35
    ki: float = 0.06
    preview_s: float = 0.5
    ff_gain: float = 0.9
    force_full_pedal: float = 7000.0
    brake_force_full: float = 9000.0
    coast_force: float = 250.0


class Driver:
    """PI speed tracker with feed-forward from the previewed trace acceleration.

    The required traction force ``F = m·a_ref(t + preview) + F_road(v_ref)`` is mapped to
    the accelerator (``F / force_full_pedal``) or, below the coast force, to the brake; a
    PI on the speed error corrects the rest. The integrator stops while a pedal saturates
    (conditional anti-windup). At a standstill reference the driver holds the brake.

    Parameters
    ----------
    cycle
        Reference speed trace.
    mass
        Vehicle mass [kg] for the feed-forward.
    road_load
        ``(f0, f2)``: road load ``f0 + f2 v²`` [N] at speed ``v`` [m/s].
    gains
        :class:`DriverGains`.
    """

    def __init__(
        self,
        cycle: DriveCycle,
        mass: float,
        road_load: tuple[float, float],
        gains: DriverGains | None = None,
    ) -> None:
        self.cycle, self.mass, self.road_load = cycle, mass, road_load
        self.gains = gains or DriverGains()
        self._integral = 0.0
        self._t_last: float | None = None
        self._preset: float | None = None

    def reset(self, pedal: float | None = None) -> None:
        """Forget the integral; with ``pedal`` (throttle ≥ 0, brake as its negative, [1])
        the first :meth:`pedals` call returns it, its integral set to match (a bumpless
        start from a trimmed state: without it, the mid-cycle start's first pedal is the
        feed-forward's rough inverse, not what holds the car on the trace)."""
        self._integral, self._t_last = 0.0, None
        self._preset = None if pedal is None else float(np.clip(pedal, -1.0, 1.0))

    def pedals(self, t: float, speed: float) -> tuple[float, float]:
        """``(throttle, brake)`` in [0, 1] at time ``t`` [s] and vehicle speed [m/s]."""
        g = self.gains
        dt = 0.0 if self._t_last is None else t - self._t_last
        self._t_last = t
        v_ref = float(self.cycle.speed_at(t))
        v_prev = float(self.cycle.speed_at(t + g.preview_s))
        a_ref = float(
            self.cycle.acceleration_at(t + 0.5 * g.preview_s, window=max(g.preview_s, 1.0))
        )
        if v_ref < 0.01 and v_prev < 0.01:
            self._integral = 0.0
            return 0.0, 0.6  # hold the car
        f0, f2 = self.road_load
        force = self.mass * a_ref + (f0 + f2 * v_ref**2)
        error = v_ref - speed
        demand = g.ff_gain * force / g.force_full_pedal
        if force < -g.coast_force:
            demand = (force + g.coast_force) / g.brake_force_full
        if self._preset is not None and g.ki > 0:
            # bumpless: the integral that makes this first command the preset pedal
            self._integral = (self._preset - demand - g.kp * error) / g.ki
            self._preset = None
        command = demand + g.kp * error + g.ki * self._integral
        saturated = command > 1.0 or command < -1.0
        if not saturated:
            self._integral += error * dt
        command = float(np.clip(command, -1.0, 1.0))
        return (command, 0.0) if command >= 0 else (0.0, -command)
