"""How well a run on sensors knew its road: the estimator's errors against the plant's truth.

A controller on sensors (:class:`ptctrl.mpc.sensor_feedback.SensorFeedback`) logs the
road-grade and mass EKF's estimate in every action's ``info["estimate"]``. This module
compares those estimates with what the plant really had: its road grade (the logged
``vehicle.grade`` input, announced or not) and its vehicle mass over the controller's
model's (the payload the controller was not told about).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ptctrl.errors import PtctrlError
from ptctrl.sim import ClosedLoopResult
from ptctrl.units import m_s_to_kmh

__all__ = ["DEFAULT_SETTLE_S", "EstimationErrors", "estimation_errors", "logged_estimates"]

#: Time after the start the estimator is given to converge before its errors count [s]
#: (issue 17's acceptance: mass error "after 30 s").
DEFAULT_SETTLE_S = 30.0


@dataclass(frozen=True)
class EstimationErrors:
    """The estimator's errors over a run, counted from ``settle_s`` on.

    Attributes
    ----------
    settle_s
        Time from the start before the errors count [s].
    grade_rms_error_percent
        RMS of estimated minus true road grade [% grade, rise over run].
    grade_max_error_percent
        Largest absolute grade error [% grade].
    mass_max_error_percent
        Largest absolute error of the estimated mass factor relative to the true one [%].
    mass_final_error_percent
        Signed mass error at the end of the run [%].
    speed_rms_error_kmh
        RMS of the estimated minus the true vehicle speed [km/h].
    """

    settle_s: float
    grade_rms_error_percent: float
    grade_max_error_percent: float
    mass_max_error_percent: float
    mass_final_error_percent: float
    speed_rms_error_kmh: float

    def to_dict(self) -> dict[str, float]:
        """The figures by attribute name (for JSON)."""
        return asdict(self)


def logged_estimates(run: ClosedLoopResult) -> dict[str, np.ndarray]:
    """The estimator's numeric log of a run on sensors, one array per key (``grade``
    [rad], ``grade_std`` [rad], ``mass_factor`` [1], ``mass_factor_std`` [1],
    ``vehicle.v`` [m/s], ``vehicle.v_std`` [m/s], ...), one entry per sample.

    Raises
    ------
    PtctrlError
        The run was not on sensors (no estimate logged).
    """
    est = [a.info.get("estimate") for a in run.actions]
    if not est or any(e is None for e in est):
        raise PtctrlError(
            f"run on {run.feedback}: no estimates to plot or compare (run with sensors=...)"
        )
    # the numeric entries (the log also names the model variant in use)
    first: dict = est[0]  # type: ignore[assignment]
    keys = [k for k, v in first.items() if isinstance(v, (int, float, np.floating))]
    return {k: np.array([float(e[k]) for e in est]) for k in keys}  # type: ignore[index]


def estimation_errors(
    run: ClosedLoopResult, mass_factor: float = 1.0, settle_s: float | None = None
) -> EstimationErrors:
    """The estimator's errors over ``run`` from ``settle_s`` on.

    Parameters
    ----------
    run
        A closed-loop run on sensors.
    mass_factor
        The plant's vehicle mass over the controller model's [1] (the truth the
        estimated mass factor is compared with).
    settle_s
        Time from the start before errors count [s]; must leave samples. ``None``:
        :data:`DEFAULT_SETTLE_S`, or every sample for a run that ends before it.

    Raises
    ------
    PtctrlError
        No estimates logged, or ``settle_s`` at or after the end of the run.
    """
    est = logged_estimates(run)
    t = run.t
    if settle_s is None:
        settle_s = DEFAULT_SETTLE_S if t[-1] > DEFAULT_SETTLE_S else 0.0
    sel = t >= settle_s
    if not np.any(sel):
        raise PtctrlError(
            f"settle_s {settle_s:g} s: the run ends at {t[-1]:g} s, no sample left to count"
        )
    grade_err = 100 * (np.tan(est["grade"][sel]) - np.tan(run.result["vehicle.grade"][sel]))
    mass_err = 100 * (est["mass_factor"][sel] / mass_factor - 1)
    speed_err = est["vehicle.v"][sel] - run.result["vehicle.v"][sel]
    return EstimationErrors(
        settle_s=float(settle_s),
        grade_rms_error_percent=float(np.sqrt(np.mean(grade_err**2))),
        grade_max_error_percent=float(np.max(np.abs(grade_err))),
        mass_max_error_percent=float(np.max(np.abs(mass_err))),
        mass_final_error_percent=float(mass_err[-1]),
        speed_rms_error_kmh=float(m_s_to_kmh(np.sqrt(np.mean(speed_err**2)))),
    )
