"""State estimation for the MPC: plant measurements → control-model state.

:class:`FullStateFeedback` (the default) reads every model state from the plant signal of
the same path — exact for the mean-value plant, whose state contains the model's.
:class:`ExtendedKalmanFilter` is for plants whose state is richer than the model's (the
multi-cycle engine, whose manifold pressure and speed pulsate within a cycle): it runs the
control model's discrete step as the process model and corrects it with a few measured
signals, with CasADi Jacobians of both.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import casadi as ca
import numpy as np

from ptctrl.errors import PtctrlError
from ptctrl.mpc.control_model import ControlModel

__all__ = [
    "ExtendedKalmanFilter",
    "FullStateFeedback",
    "GradeEstimateInput",
    "RoadEkfTuning",
    "RoadGradeMassEkf",
    "SensorFeedback",
    "StateEstimator",
    "announce_grade",
]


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


# -- road grade and vehicle mass: the EKF behind the sensors ----------------------------

#: Model states the ECU knows exactly (its own idle controller's integrator): set from
#: its reading after every update, with no uncertainty (a measurement with a tiny noise
#: would let any model error in its dynamics pull the other states, the grade too).
_ECU_STATES = ("engine.idle_integral",)


@dataclass(frozen=True)
class RoadEkfTuning:
    """Covariances of :class:`RoadGradeMassEkf` (standard deviations; why, in the fields).

    Attributes
    ----------
    grade_walk
        Random walk of the grade per √m travelled [rad/√m]: the grade changes with the
        distance, not the time (at rest it cannot change under the car). A road ramps
        from 0 to 6 % over ~100 m (6e-4 rad/m); 5e-3 rad/√m follows such a ramp with a lag
        of ~1 s at 10 m/s (measured: 2.5 s lag at 1e-2 rad/√s per time, ≈ 3e-3 per √m at
        10 m/s).
    mass_walk
        Random walk of the mass factor per √s [1/√s]: the mass is constant over a trip
        (a slow walk keeps the filter from locking); 1e-3/√s: ±1 % over 100 s.
    mass_initial
        Standard deviation of the initial mass factor [1]: ±20 % (driver alone to a full
        car and luggage on a 1400 kg sedan).
    grade_initial
        Standard deviation of the initial grade [rad] (±6 %).
    state_walk
        Process noise of the model states per √s, as a fraction of each state's nominal
        magnitude: covers the control model's error against the plant (drive shaft,
        tire slip, converter reductions).
    speed_floor, engine_speed_floor, pressure_floor
        Least measurement standard deviations [m/s, rad/s, Pa]: the control model's
        output error, which exceeds the sensors' noise (speed: the missing drive-shaft
        wind-up; engine speed: the converter reductions; pressure: the manifold model).
    """

    grade_walk: float = 5e-3
    mass_walk: float = 1e-3
    mass_initial: float = 0.2
    grade_initial: float = 0.06
    state_walk: float = 0.02
    speed_floor: float = 0.02
    engine_speed_floor: float = 2.0
    pressure_floor: float = 1500.0


class RoadGradeMassEkf:
    """EKF on the control model augmented with the road grade and the vehicle mass.

    The state is the control model's ``x`` (either variant, :func:`build_control_model`)
    and two random walks: the grade ``θ`` [rad] and the mass factor ``μ = Δm/m`` [1]
    (the true mass is ``(1 + μ)`` times the model's). The process model is the model's
    discrete step with ``θ`` as its grade and the vehicle equation corrected for ``μ``:
    with ``r = m_eff/m`` (the model's effective inertia over its mass, exactly
    ``−(∂a_road/∂θ)/(∂v̇/∂θ)`` of the model's own equations) and ``a_road`` the grade and
    rolling forces per unit mass, ``v̇ = (r·v̇_model − μ·a_road)/(r + μ)``. Measured:
    vehicle speed, engine speed (the model's output, so the locked variant's is the
    gear's) and manifold pressure; the idle integrator is the ECU's own, set as read.

    Grade and mass are jointly observable only when the acceleration varies: at a
    constant acceleration ``a`` the tractive force fixes only ``m·(a + g·sinθ + …)``,
    one equation for two unknowns. The mass's walk is therefore slow
    (:class:`RoadEkfTuning`): it learns from the accelerations and the grade follows the
    road.

    Parameters
    ----------
    params
        Parameter values of the control models (the controller's, not the plant's).
    dt
        Sample period [s].
    measurement_std
        Sensor standard deviations by path (``SensorSet.measurement_std``); floored by
        the tuning's model-error floors.
    tuning
        :class:`RoadEkfTuning`.
    """

    OUTPUTS = ("vehicle.v", "engine.w", "engine.p_m")
    #: Innovations beyond this many standard deviations are down-weighted.
    GATE = 4.0

    def __init__(
        self,
        params: Mapping[str, float],
        dt: float,
        measurement_std: Mapping[str, float] | None = None,
        tuning: RoadEkfTuning | None = None,
    ) -> None:
        from ptctrl.plant.driveline import RoadLoad

        self.params, self.dt = dict(params), float(dt)
        self.tuning = tuning or RoadEkfTuning()
        self.road = RoadLoad.from_parameters(self.params)
        std = dict(measurement_std or {})
        tn = self.tuning
        floors = {
            "vehicle.v": tn.speed_floor,
            "engine.w": tn.engine_speed_floor,
            "engine.p_m": tn.pressure_floor,
        }
        self._R = np.diag([max(std.get(n, 0.0), floors[n]) ** 2 for n in self.OUTPUTS])
        self._funcs: dict[str, tuple[ca.Function, ca.Function, tuple[str, ...]]] = {}
        self.reset()

    # -- model --------------------------------------------------------------------------
    def _functions(self, variant: str) -> tuple[ca.Function, ca.Function, tuple[str, ...]]:
        if variant not in self._funcs:
            from dataclasses import replace

            from ptctrl.mpc.control_model import build_control_model

            m = build_control_model(self.params, variant)
            x, th, mu = ca.SX.sym("x", m.nx), ca.SX.sym("theta"), ca.SX.sym("mu")
            u, q = ca.SX.sym("u", 2), ca.SX.sym("q", len(m.q_names))
            qg = ca.vertcat(q[0], q[1], th, q[3])
            f = m.f(x, u, qg)
            iv = m.speed_index
            v = x[iv]
            a_road = (self.road.rolling(v, th) + self.road.gravity(th)) / self.road.m
            r = -ca.jacobian(a_road, th) / ca.jacobian(f[iv], th)
            fv = (r * f[iv] - mu * a_road) / (r + mu)
            fa = ca.vertcat(f[:iv], fv, f[iv + 1 :], 0.0, 0.0)
            xa = ca.vertcat(x, th, mu)
            names = (*m.x_names, "road.grade", "vehicle.mass_factor")
            aug = replace(
                m,
                x_names=names,
                f=ca.Function("f", [xa, u, q], [fa]),
                y=ca.Function("y", [xa, u, q], [m.y(x, u, qg)]),
            )
            xs = ca.SX.sym("xa", aug.nx)
            xn = aug.discrete(self.dt, 2)(xs, u, q)[0]
            step = ca.Function("step", [xs, u, q], [xn, ca.jacobian(xn, xs)])
            yv = aug.y(xs, u, q)
            h = ca.vertcat(xs[iv], yv[1], xs[m.x_names.index("engine.p_m")])
            meas = ca.Function("h", [xs, u, q], [h, ca.jacobian(h, xs), yv])
            self._funcs[variant] = (step, meas, names)
        return self._funcs[variant]

    def _process_cov(self, names: tuple[str, ...], speed: float) -> np.ndarray:
        from ptctrl.mpc.control_model import SCALES

        tn, sq = self.tuning, np.sqrt(self.dt)
        std = [tn.state_walk * SCALES.get(n, 1.0) * sq for n in names[:-2]]
        grade = tn.grade_walk * np.sqrt(abs(speed) * self.dt)  # per distance travelled
        return np.diag(np.array([*std, grade, tn.mass_walk * sq]) ** 2)

    # -- filter -------------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the estimate (start of a run)."""
        self.variant: str | None = None
        self.x: np.ndarray | None = None
        self.P: np.ndarray | None = None
        self.names: tuple[str, ...] = ()
        self.outputs: np.ndarray = np.zeros(0)

    def _switch(self, variant: str, y: Mapping[str, float]) -> None:
        """Move the estimate to ``variant``'s state (shared states and their covariances
        kept, the others from the measurements or their nominal values, uncertain)."""
        from ptctrl.mpc.control_model import SCALES

        _, _, names = self._functions(variant)
        n = len(names)
        x = np.array([SCALES.get(k, 0.0) for k in names], float)
        x[-2:] = 0.0
        P = np.diag([(0.5 * SCALES.get(k, 1.0)) ** 2 for k in names])
        P[-2, -2] = self.tuning.grade_initial**2
        P[-1, -1] = self.tuning.mass_initial**2
        for k in ("vehicle.v", "engine.w", "engine.p_m", *_ECU_STATES):
            if k in names:
                x[names.index(k)] = float(y[k])
        if "converter.w_s" in names:
            x[names.index("converter.w_s")] = 0.0
        if self.x is not None and self.P is not None:
            old = [self.names.index(k) if k in self.names else -1 for k in names]
            keep = [i for i in range(n) if old[i] >= 0]
            src = [old[i] for i in keep]
            x[keep] = self.x[src]
            P[np.ix_(keep, keep)] = self.P[np.ix_(src, src)]
        self.variant, self.names, self.x, self.P = variant, names, x, P

    def update(
        self,
        variant: str,
        y: Mapping[str, float],
        u: np.ndarray,
        q: np.ndarray,
        *,
        adapt: bool = True,
        adapt_mass: bool = True,
    ) -> np.ndarray:
        """Measurement update with the readings ``y`` (by path) in ``variant``.

        ``u`` (pedals) and ``q`` (stage parameters) evaluate the measurement model.
        With ``adapt`` false the grade and the mass are held (their gains set to zero, a
        Schmidt "consider" update; the Joseph form keeps the covariance right for any
        gain): where the model's force balance is not to be trusted (held at rest,
        braking, shifting), the model states are still corrected but the road is not
        learnt from it; with ``adapt_mass`` false the mass alone is held (no excitation
        to tell it from the grade). Returns the augmented estimate (:attr:`names` order).
        """
        if variant != self.variant:
            self._switch(variant, y)
        assert self.x is not None
        assert self.P is not None
        _, meas, _ = self._functions(variant)
        h, H, _ = meas(self.x, u, q)
        H = np.array(H)
        z = np.array([float(y[k]) for k in self.OUTPUTS])
        nu = z - np.array(h).ravel()
        R = self._R.copy()
        S = H @ self.P @ H.T + R
        # robust: an innovation beyond GATE standard deviations (the wheel slipping
        # under the brake, a shift's speed transient) counts with its noise inflated to
        # make it GATE deviations (Huber-like), not as a fact
        ratio = nu**2 / (self.GATE**2 * np.diag(S))
        if np.any(ratio > 1.0):
            R[np.diag_indices_from(R)] += (np.maximum(ratio, 1.0) - 1.0) * np.diag(S)
            S = H @ self.P @ H.T + R
        K = np.linalg.solve(S, H @ self.P).T
        if not adapt:
            K[-2:] = 0.0
        elif not adapt_mass:
            K[-1] = 0.0
        self.x = self.x + K @ nu
        self.x[-2] = min(max(self.x[-2], -0.3), 0.3)  # no road is steeper than 30 %
        I_KH = np.eye(len(self.x)) - K @ H
        self.P = I_KH @ self.P @ I_KH.T + K @ R @ K.T  # Joseph form: stays symmetric
        for k in _ECU_STATES:
            i = self.names.index(k)
            self.x[i] = float(y[k])
            self.P[i, :] = 0.0
            self.P[:, i] = 0.0
        self.x[-1] = max(self.x[-1], -0.5)  # a car is never half its empty mass
        self.outputs = np.array(meas(self.x, u, q)[2]).ravel()
        return self.x.copy()

    def predict(
        self, u: np.ndarray, q: np.ndarray, *, adapt: bool = True, adapt_mass: bool = True
    ) -> None:
        """Time update over one sample with the pedals ``u`` applied and parameters ``q``
        (``adapt`` false: the grade's and the mass's walks are not added;
        ``adapt_mass`` false: the mass's)."""
        if self.x is None or self.P is None or self.variant is None:
            return
        step, _, names = self._functions(self.variant)
        xn, A = step(self.x, np.asarray(u, float)[:2], q)
        A = np.array(A)
        speed = float(self.x[names.index("vehicle.v")])
        self.x = np.array(xn).ravel()
        Q = self._process_cov(names, speed)
        if not adapt:
            Q[-2:, -2:] = 0.0
        elif not adapt_mass:
            Q[-1, -1] = 0.0
        self.P = A @ self.P @ A.T + Q

    @property
    def grade(self) -> float:
        """Estimated road grade [rad]."""
        return float(self.x[-2]) if self.x is not None else 0.0

    @property
    def mass_factor(self) -> float:
        """Estimated mass over the model's [1]."""
        return 1.0 + float(self.x[-1]) if self.x is not None else 1.0

    @property
    def std(self) -> tuple[float, float]:
        """Standard deviations of ``(grade [rad], mass factor [1])``."""
        if self.P is None:
            return math.nan, math.nan
        return float(np.sqrt(self.P[-2, -2])), float(np.sqrt(self.P[-1, -1]))

    def state_std(self, name: str) -> float:
        """Standard deviation of the estimate of state ``name`` (NaN before the first)."""
        if self.P is None:
            return math.nan
        i = self.names.index(name)
        return float(np.sqrt(self.P[i, i]))

    def equivalent_grade(self) -> float:
        """The grade [rad] at which the model's car (its mass) meets the estimated car's
        grade and rolling forces: what an MPC whose model keeps its mass must preview
        (``m·(sinθ' + c_r cosθ') = (1 + μ) m (sinθ + c_r cosθ)``, solved for small
        ``θ'``). The mass's share in accelerating the car it cannot represent."""
        th, k = self.grade, self.mass_factor
        cr = float(self.road.c_r)
        s = k * (math.sin(th) + cr * math.cos(th)) - cr
        return math.asin(min(max(s, -0.5), 0.5))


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
    (mass folded in, :meth:`RoadGradeMassEkf.equivalent_grade`), is announced to it
    (:func:`announce_grade`) when ``announce`` is set. The variant follows the lock-up
    clutch: locked when the last lock-up mode commanded is not ``open`` (the clutch
    slips or holds) and the sensed slip is below 3 rad/s. The grade and the mass are
    learnt only in traction (as the recursive estimators of Vahidi et al. 2005 do): not
    below
    :attr:`ADAPT_SPEED` (held at rest the brake carries the car, and the model fades the
    brake out there), not while braking (the brake's gain is the least known force), not
    within :attr:`ADAPT_AFTER_SHIFT` of a gear command (the model's gear is ideal, the
    plant's shift takes its time). The mass is learnt only under excitation: with the
    throttle open (at a closed throttle the engine's drag, the least known torque of
    the model, pulls the car) and a sensed acceleration over the last second of at
    least :attr:`MASS_EXCITATION` — at a steady speed only ``m·(g·sinθ + …)`` is
    observed, one equation for two unknowns, and the grade's walk explains it.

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

    def _q(self, y: Mapping[str, float]) -> np.ndarray:
        ratio, eff = self._gears[self.gear]
        return np.array([ratio, eff, 0.0, float(y["engine.T_m"])])

    def step(self, t: float, y: Mapping[str, float]) -> Any:
        from ptctrl.sim.closed_loop import Action

        ekf = self.ekf
        if self._last is not None:
            ekf.predict(*self._last, adapt=self._adapt, adapt_mass=self._adapt_mass)
        slip = abs(float(y["engine.w"]) - float(y["converter.w_t"]))
        variant = "locked" if self.lockup != "open" and slip < 3.0 else "open"
        u = np.array([float(y["engine.throttle"]), float(y["brake.command"])])
        q = self._q(y)
        self._adapt = (
            float(y["vehicle.v"]) >= self.ADAPT_SPEED
            and u[1] <= 0.01
            and t - self._t_shift >= self.ADAPT_AFTER_SHIFT
        )
        speeds = self._speeds
        speeds.append(float(y["vehicle.v"]))
        accel = (speeds[-1] - speeds[0]) / max(self.ekf.dt * (len(speeds) - 1), 1e-9)
        self._adapt_mass = (
            self._adapt
            and len(speeds) == speeds.maxlen
            and abs(accel) >= self.MASS_EXCITATION
            and u[0] >= self.MASS_THROTTLE
        )
        x = ekf.update(variant, y, u, q, adapt=self._adapt, adapt_mass=self._adapt_mass)
        # the other variant's states keep their last estimates (read, not used, by an
        # MPC solving this variant)
        est = self._states
        est.update(y)
        est.update(zip(ekf.names[:-2], map(float, x[:-2]), strict=True))
        est["engine.torque_brake"] = float(ekf.outputs[3])
        est["engine.w"] = float(y["engine.w"]) if variant == "locked" else est["engine.w"]
        missing = [n for n in self.controller.measurements if n not in est]
        if missing:
            raise PtctrlError(f"sensor feedback: no sensor or estimate provides {missing}")
        if self.announce:
            announce_grade(self.controller, ekf.equivalent_grade())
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
            "equivalent_grade": ekf.equivalent_grade(),
            "variant": variant,
            "adapt": self._adapt,
            "adapt_mass": self._adapt_mass,
            "vehicle.v": est["vehicle.v"],
            "vehicle.v_std": ekf.state_std("vehicle.v"),
        }
        return Action(action.inputs, action.modes, info)
