"""Position feedback on the speed reference: the trace's distance is kept, not only its speed.

A fuel-weighted MPC follows a speed trace a little behind in every acceleration and never
gives the distance back, since the speed cost does not see it: over UDDS the shift MPC with
fuel weight 16 ran 0.44 % short of the trace's distance at a speed RMS error of only
0.47 km/h. A test driver on a chassis dynamometer does what this module does: he knows
how far behind the trace he is and drives a little faster until he has caught up.

:class:`DistanceTracking` integrates the distance error
``e = ∫ (v − v_ref) dt`` from the measured speed (trapezoidal, per controller sample) and
shifts the MPC's speed reference by ``−e / τ`` (clipped to ``± max_offset``) over the whole
preview, so the distance error decays with the time constant ``τ`` while the speed error
stays small. Where the trace stands (``v_ref`` below ``moving_speed``) the reference is left
alone: the car neither creeps at a stop nor stops short of one; the error is made up in the
next drive-away.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ptctrl.errors import PtctrlError

__all__ = ["DistanceTracking"]


@dataclass
class DistanceTracking:
    """Distance error of the trace following and the reference correction that removes it.

    Parameters
    ----------
    time_constant
        Time constant ``τ`` of the distance error's decay [s].
    max_offset
        Largest shift of the speed reference [m/s].
    moving_speed
        Reference speed below which the reference is not shifted [m/s].

    Attributes
    ----------
    error
        Distance error ``∫ (v − v_ref) dt`` since :meth:`reset` [m] (negative: behind).
    """

    time_constant: float = 10.0
    max_offset: float = 0.5
    moving_speed: float = 2.0
    error: float = field(default=0.0, init=False)
    _last: tuple[float, float, float] | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("time_constant", "max_offset", "moving_speed"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0.0:
                raise PtctrlError(f"distance tracking: {name} must be > 0, got {value}")

    def reset(self) -> None:
        """Forget the error (start of a run)."""
        self.error, self._last = 0.0, None

    def update(self, t: float, v: float, v_ref: float) -> float:
        """Integrate the error up to time ``t`` [s] with the measured speed ``v`` and the
        trace's ``v_ref`` there [m/s]; returns :attr:`error` [m]."""
        if self._last is not None:
            t0, v0, r0 = self._last
            self.error += 0.5 * (t - t0) * (v + v0 - v_ref - r0)
        self._last = (float(t), float(v), float(v_ref))
        return self.error

    @property
    def offset(self) -> float:
        """Shift of the speed reference that removes the present error [m/s]."""
        return float(np.clip(-self.error / self.time_constant, -self.max_offset, self.max_offset))

    def reference(self, v_ref: np.ndarray) -> np.ndarray:
        """``v_ref`` [m/s] shifted by :attr:`offset` where the trace moves."""
        v_ref = np.asarray(v_ref, float)
        return np.where(v_ref >= self.moving_speed, np.maximum(v_ref + self.offset, 0.0), v_ref)
