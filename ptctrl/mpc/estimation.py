"""State estimation for the MPC: plant measurements → control-model state.

:class:`FullStateFeedback` (the default) reads every model state from the plant signal of
the same path — exact for the mean-value plant, whose state contains the model's.
:class:`ExtendedKalmanFilter` is for plants whose state is richer than the model's (the
multi-cycle engine, whose manifold pressure and speed pulsate within a cycle): it runs the
control model's discrete step as the process model and corrects it with a few measured
signals, with CasADi Jacobians of both.

The road grade and the vehicle mass behind a sensor set are estimated by
:mod:`ptctrl.mpc.road_estimation`; a controller run on sensors is wrapped by
:mod:`ptctrl.mpc.sensor_feedback`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import casadi as ca
import numpy as np

from ptctrl.mpc.control_model import ControlModel

__all__ = ["ExtendedKalmanFilter", "FullStateFeedback", "StateEstimator"]


class StateEstimator(Protocol):
    """Maps measurements to the model state, sample by sample."""

    @property
    def measurements(self) -> tuple[str, ...]:
        """Plant signals read."""
        ...

    def reset(self) -> None:
        """Forget the past (start of a run)."""
        ...

    def estimate(self, y: Mapping[str, float]) -> np.ndarray:
        """Model state ``x`` from the measurements of this sample."""
        ...

    def predict(self, u: np.ndarray, q: np.ndarray) -> None:
        """Account for the input ``u`` applied until the next sample (stage parameters ``q``)."""
        ...


@dataclass
class FullStateFeedback:
    """``x`` read from the plant signals named like the model states."""

    model: ControlModel

    @property
    def measurements(self) -> tuple[str, ...]:
        return self.model.x_names

    def reset(self) -> None:
        return None

    def estimate(self, y: Mapping[str, float]) -> np.ndarray:
        return self.model.state_from_measurements(y)

    def predict(self, u: np.ndarray, q: np.ndarray) -> None:
        return None


@dataclass
class ExtendedKalmanFilter:
    """Discrete EKF on the control model.

    Parameters
    ----------
    model
        Control model (process model: its discrete step over ``dt``).
    dt
        Sample period [s].
    outputs
        Measured signals, each a model state name (``"vehicle.v"``, ``"engine.w"``,
        ``"engine.p_m"``) — the measurement model is the selection of those states.
    process_std
        Standard deviation of the process noise per sample, per state (default 2 % of the
        state's nominal magnitude).
    measurement_std
        Standard deviation of each measurement noise (default 1 % of its nominal magnitude).
    """

    model: ControlModel
    dt: float
    outputs: Sequence[str] = ("vehicle.v", "engine.w", "engine.p_m")
    process_std: np.ndarray | None = None
    measurement_std: np.ndarray | None = None
    x: np.ndarray | None = field(default=None, init=False)
    P: np.ndarray | None = field(default=None, init=False)

    def __post_init__(self) -> None:
        m = self.model
        F = m.discrete(self.dt, 3)
        xs, us, qs = ca.SX.sym("x", m.nx), ca.SX.sym("u", 2), ca.SX.sym("q", len(m.q_names))
        xn = F(xs, us, qs)[0]
        self._step = ca.Function("ekf_step", [xs, us, qs], [xn, ca.jacobian(xn, xs)])
        self._C = np.zeros((len(self.outputs), m.nx))
        for i, name in enumerate(self.outputs):
            self._C[i, m.x_names.index(name)] = 1.0
        scale = m.x_scale
        qstd = self.process_std if self.process_std is not None else 0.02 * scale
        rstd = (
            self.measurement_std if self.measurement_std is not None else 0.01 * (self._C @ scale)
        )
        self._Q = np.diag(np.asarray(qstd, float) ** 2)
        self._R = np.diag(np.asarray(rstd, float) ** 2)

    @property
    def measurements(self) -> tuple[str, ...]:
        return tuple(self.outputs)

    def reset(self) -> None:
        self.x, self.P = None, None

    def initialise(self, x0: np.ndarray, P0: np.ndarray | None = None) -> None:
        """Start from ``x0`` (e.g. a trim) with covariance ``P0`` (default ``Q``)."""
        self.x = np.asarray(x0, float).copy()
        self.P = self._Q.copy() if P0 is None else np.asarray(P0, float)

    def estimate(self, y: Mapping[str, float]) -> np.ndarray:
        """Measurement update with the signals :attr:`outputs` of ``y``."""
        if self.x is None or self.P is None:
            # unobserved states start at their nominal magnitudes, measured ones as read
            x0 = self.model.x_scale.copy()
            for name in self.outputs:
                x0[self.model.x_names.index(name)] = float(y[name])
            self.initialise(x0, np.diag((0.5 * self.model.x_scale) ** 2))
        assert self.x is not None
        assert self.P is not None
        z = np.array([float(y[n]) for n in self.outputs])
        C = self._C
        S = C @ self.P @ C.T + self._R
        K = np.linalg.solve(S, C @ self.P).T
        self.x = self.x + K @ (z - C @ self.x)
        self.P = (np.eye(len(self.x)) - K @ C) @ self.P
        return self.x.copy()

    def predict(self, u: np.ndarray, q: np.ndarray) -> None:
        """Time update over one sample with input ``u`` and stage parameters ``q``."""
        if self.x is None or self.P is None:
            return
        xn, A = self._step(self.x, np.asarray(u, float)[:2], q)
        A = np.array(A)
        self.x = np.array(xn).ravel()
        self.P = A @ self.P @ A.T + self._Q
