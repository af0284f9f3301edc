"""Lock-up clutch commands shared by every controller: a slip-controlled engagement (the
capacity that closes the slip at a chosen rate, from the converter's steady pump torque
when a characteristic is given) and a ramped release, so that the transmitted torque
neither steps in (exciting the driveline's shuffle mode) nor drops out.

The converter characteristic is anything with ``torques(w_p, w_t) -> (pump, turbine)``
(:class:`ConverterTorques`); the MPC layer passes its quasi-static model's map
(:class:`ptctrl.mpc.quasi_static.ConverterMap`), the baselines run without one."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

__all__ = ["ConverterTorques", "LockupCommand"]


class ConverterTorques(Protocol):
    """A steady converter characteristic: pump and turbine torque [N·m] at pump and
    turbine speed [rad/s]."""

    def torques(self, w_p: Any, w_t: Any) -> tuple[Any, Any]: ...


@dataclass
class LockupCommand:
    """Lock-up clutch commands: slip-controlled engagement, ramped release.

    Engaging, the clutch capacity is set so that the slip ``s = w_e − w_t`` closes at the
    rate ``r = |s|/slip_time_s + slip_rate_min``: with the engine-side balance
    ``J ẇ_e = T_e − τ_p − σ·C`` (``σ = sign s``, ``τ_p`` the pump torque of the fluid
    path, ``C`` the clutch capacity) and ``ṡ = ẇ_e − ẇ_t = −σ r``, the capacity is
    ``C = σ (T_e − τ_p − J ẇ_t) + J r``. ``τ_p`` comes from the steady converter
    characteristic (``converter``; without one it is taken as zero and the turbine
    acceleration is ignored, which closes the slip much faster than ``r``) and ``ẇ_t``
    from the measured turbine speed. The clutch thus locks with the engine's deceleration
    relative to the turbine near ``J·slip_rate_min``, so the lock-in is no torque step
    (a step would excite the driveline's shuffle mode). Once locked, the capacity
    rises to ``capacity``. Releasing, the capacity ramps to zero over ``release_s`` before
    the clutch is commanded open, so the transmitted torque fades instead of dropping.

    Attributes
    ----------
    capacity
        Holding capacity [N·m].
    inertia
        Engine-side inertia (crank + pump) [kg·m²].
    slip_time_s
        Time constant of the slip decay during engagement [s].
    slip_rate_min, slip_rate_max
        Least and largest slip closing rate [rad/s²] (the least: the slip reaches zero in
        finite time).
    near_slip, hold_margin
        Without ``converter``: within ``near_slip`` [rad/s] (plus two samples of the
        measured slip rate) of locking, the capacity is at least the engine torque plus
        the engine-side inertia torque at the turbine's acceleration plus
        ``hold_margin`` [N·m], so that the clutch holds when it locks.
    engage_rate
        Largest rise of the capacity after the engagement command [N·m/s] (fades the
        clutch torque in).
    lock_ramp_s
        Time to raise the capacity to ``capacity`` once locked [s].
    release_s
        Time to ramp the capacity to zero before opening [s].
    converter
        Steady converter characteristic for the pump torque and the turbine acceleration
        in the slip control (``None``: neither, the original feed-forward).
    model_near_slip, model_hold_margin
        With ``converter``: within ``model_near_slip`` [rad/s] plus one sample of the
        measured slip rate of locking, the capacity is at least what the locked clutch
        carries, ``|T_e − J ẇ_t|``, plus ``model_hold_margin`` [N·m]; within half a
        sample of the planned slip change, the full ``capacity``. The margin sets the
        torque step at the lock-in (20 N·m is about 0.25 m/s² at the car in 2nd) and
        keeps the capacity clear of the torque the locked clutch carries, which the
        engine torque and the measured turbine acceleration only estimate: a capacity
        right at that torque makes the clutch chatter between stuck and slipping.
    """

    capacity: float = 400.0
    inertia: float = 0.512
    slip_time_s: float = 0.25
    slip_rate_min: float = 10.0
    slip_rate_max: float = 150.0
    near_slip: float = 6.0
    engage_rate: float = 400.0
    hold_margin: float = 25.0
    lock_ramp_s: float = 0.0
    release_s: float = 0.0
    converter: ConverterTorques | None = None
    model_hold_margin: float = 20.0
    model_near_slip: float = 2.0
    state: str = "open"
    _t: float = -1e9
    _cap: float = 0.0
    _mode: str | None = None
    _lock_from: float = 0.0
    _release_from: float = 0.0
    _last: tuple[float, float, float] = (-1e9, 0.0, 0.0)
    _hold: float = 0.0
    _near: bool = False
    _closing: bool = False
    _speeds: tuple[float, float, float] = (0.0, 0.0, 0.0)

    #: Signals read (engine speed and torque, turbine speed).
    measurements = ("engine.w", "engine.torque_brake", "converter.w_t")

    def reset(self) -> None:
        self.state, self._t, self._cap, self._mode = "open", -1e9, 0.0, None
        self._last = (-1e9, 0.0, 0.0)

    @property
    def engaged(self) -> bool:
        """The clutch carries torque (engaging, locked or releasing)."""
        return self.state != "open"

    @property
    def releasing(self) -> bool:
        return self.state == "releasing"

    def command(
        self, t: float, engage: bool, y: Mapping[str, float], modes: dict[str, str]
    ) -> float:
        """Advance the engagement state for the request ``engage`` at ``t`` [s] from the
        measurements ``y``, writing mode commands into ``modes``; returns the capacity
        input [N·m].

        An engagement waits (at most ``1.5 s``) until the slip and the engine torque agree
        in sign (engine driving and faster, or dragged and slower): a clutch closing
        against the engine's own torque would have to lock at zero capacity.
        """
        w_t = float(y["converter.w_t"])
        slip, torque = float(y["engine.w"]) - w_t, float(y["engine.torque_brake"])
        h = min(max(t - self._last[0], 0.02), 0.5)
        rates = ((slip - self._last[1]) / h, (w_t - self._last[2]) / h) if h < 0.5 else (0, 0)
        self._last = (t, slip, w_t)
        self._speeds = (float(y["engine.w"]), w_t, float(rates[1]))
        # torque the clutch must hold once locked, and whether it may lock before the
        # next sample (the slip could cross zero within two sample periods)
        if self.converter is None:
            self._hold = abs(torque) + self.inertia * abs(rates[1]) + self.hold_margin
            self._near = abs(slip) < self.near_slip + 2.0 * abs(rates[0]) * h
            self._closing = slip * rates[0] < 0 and abs(slip) < 1.2 * abs(rates[0]) * h
        else:  # the slip follows its planned decay: hold what the locked clutch carries
            self._hold = abs(torque - self.inertia * rates[1]) + self.model_hold_margin
            step = self._slip_rate(slip) * h  # planned slip change over one sample
            self._near = abs(slip) < self.model_near_slip + step
            self._closing = abs(slip) < 0.5 * step  # crosses zero before the next sample
        if engage and self.state in ("open", "releasing"):
            self._mode = None if self.state == "open" else "held"
            self.state, self._t = "engaging", t
        elif not engage and self.state in ("engaging", "locked"):
            if self.state == "engaging" and self._mode is None:
                self.state = "open"  # never closed: nothing to release
            else:
                self.state, self._t, self._release_from = "releasing", t, self._cap
        if self.state == "engaging":
            self._engage(t, slip, torque, modes)
        if self.state == "locked":
            frac = min(1.0, (t - self._t) / self.lock_ramp_s) if self.lock_ramp_s > 0 else 1.0
            self._cap = self._lock_from + frac * (self.capacity - self._lock_from)
        elif self.state == "releasing":
            frac = min(1.0, (t - self._t) / self.release_s) if self.release_s > 0 else 1.0
            self._cap = (1.0 - frac) * self._release_from
            if frac >= 1.0:
                self.state = "open"
                modes["converter.lockup"] = "open"
        if self.state == "open":
            self._cap = 0.0
        return self._cap

    def _slip_rate(self, slip: float) -> float:
        """Planned slip closing rate [rad/s²] at slip ``slip`` [rad/s]."""
        return min(abs(slip) / self.slip_time_s, self.slip_rate_max) + self.slip_rate_min

    def _engage(self, t: float, slip: float, torque: float, modes: dict[str, str]) -> None:
        if self._mode is None:
            near = abs(slip) < 0.2
            agree = (slip > 0 and torque >= 0) or (slip < 0 and torque <= 0)
            if not (near or agree or t - self._t > 1.5):
                self._cap = 0.0
                return
            self._mode = "slip_forward" if slip >= 0 else "slip_backward"
            modes["converter.lockup"] = self._mode
            self._t = t
        if abs(slip) < 0.2 or t - self._t > 3.0:
            self.state, self._t = "locked", t
            self._lock_from = min(max(self._cap, self._hold), self.capacity)
            return
        rate = self._slip_rate(slip)
        sigma = 1.0 if slip > 0 else -1.0
        drive = sigma * torque
        if self.converter is not None:
            w_e, w_t, dw_t = self._speeds
            tau_p = float(self.converter.torques(max(w_e, 1.0), w_t)[0])
            drive -= sigma * (tau_p + self.inertia * dw_t)
        cap = drive + self.inertia * rate
        if self._closing:  # locks before the next sample: hold whatever the fluid does
            cap = self.capacity
        elif self._near:  # about to lock: enough capacity to hold the engine
            cap = max(cap, self._hold)
        else:  # far from locking: fade the clutch torque in
            cap = min(cap, 2.0 + self.engage_rate * (t - self._t))
        self._cap = float(np.clip(cap, 2.0, self.capacity))
