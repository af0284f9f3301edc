"""Road grade and vehicle mass, estimated online behind a sensor set.

:class:`RoadGradeMassEkf` is an EKF on the control model augmented with the grade and
the mass factor as random walks, tuned by :class:`RoadEkfTuning`; what a controller run on
sensors reads comes from it (:mod:`ptctrl.mpc.sensor_feedback`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["ROAD_STATES", "RoadEkfTuning", "RoadGradeMassEkf"]


#: Model states the ECU knows exactly (its own idle controller's integrator): set from
#: its reading after every update, with no uncertainty (a measurement with a tiny noise
#: would let any model error in its dynamics pull the other states, the grade too).
_ECU_STATES = ("engine.idle_integral",)
#: The states the EKF appends to the control model's, in this order.
ROAD_STATES = ("road.grade", "vehicle.mass_factor")
_GRADE, _MASS = -2, -1


@dataclass(frozen=True)
class RoadEkfTuning:
    """Covariances of :class:`RoadGradeMassEkf` (standard deviations; why, in the fields).

    Attributes
    ----------
    grade_walk
        Random walk of the grade per √m travelled [rad/√m]: the grade changes with the
        distance, not the time (at rest it cannot change under the car). A road ramps
        from 0 to 6 % over ~100 m (6e-4 rad/m); 5e-3 rad/√m follows such a ramp with a lag
        of ~1 s at 10 m/s.
    mass_walk
        Random walk of the mass factor per √s [1/√s]: the mass is a constant over a trip
        (payload, fuel burnt: < 3 % of it); 1e-4/√s (±1 % over 10⁴ s) only keeps the
        filter from locking. A faster walk lets the mass take up the grade's error
        wherever the grade is not followed (it ramped while the car braked or stood).
    mass_initial
        Standard deviation of the initial mass factor [1]: ±20 % (driver alone to a full
        car and luggage on a 1400 kg sedan).
    grade_initial
        Standard deviation of the initial grade [rad]: ±3 %, so ±6 % at two sigmas
        (the design limit of main roads, AASHTO and RAL: 4–6 %). The prior sets how a
        launch's missing force splits between grade and mass before the acceleration's
        variation tells them apart: at ±6 % the grade took 80 % of it and the mass
        stood 8 % off at 30 s of UDDS.
    state_walk
        Process noise of the model states per √s, as a fraction of each state's nominal
        magnitude: covers the control model's error against the plant (drive shaft,
        tire slip, converter reductions).
    speed_walk
        Process noise of the vehicle speed per √s [m/s/√s]: the force balance's error
        as a white acceleration noise (drive-shaft wind-up, tire slip, gusts),
        0.05 m/s/√s ≈ 0.16 m/s² over a 0.1 s sample. The speed's share of
        :attr:`state_walk` was 0.2 m/s/√s (0.02 of 10 m/s): so loose a force balance
        weighs every sample's acceleration little, and one launch told the mass only
        to 8 %; what the walk leaves of the force error is learnt as grade, so a smaller
        one follows faster and passes the model's errors into the grade.
    brake_gain
        Relative uncertainty of the friction brake's torque for a command [1]: the pad's
        friction coefficient moves ±10–20 % with temperature, speed and wear (Breuer &
        Bill, *Brake Technology Handbook*). It enters the speed's process noise in
        proportion to the brake's deceleration, so that braking lowers the weight of
        the force balance on the grade (still learnt) instead of stopping it.
    speed_floor, engine_speed_floor, pressure_floor
        Least measurement standard deviations [m/s, rad/s, Pa]: the control model's
        output error, which exceeds the sensors' noise (speed: the missing drive-shaft
        wind-up; engine speed: the converter reductions; pressure: the manifold model).
    """

    grade_walk: float = 5e-3
    mass_walk: float = 1e-4
    mass_initial: float = 0.2
    grade_initial: float = 0.03
    state_walk: float = 0.02
    speed_walk: float = 0.05
    brake_gain: float = 0.15
    speed_floor: float = 0.02
    engine_speed_floor: float = 2.0
    pressure_floor: float = 1500.0


class RoadGradeMassEkf:
    """EKF on the control model augmented with the road grade and the vehicle mass.

    The state is the control model's ``x`` (either variant, :func:`build_control_model`)
    and two road states: the grade ``θ`` [rad], a random walk along the distance
    travelled, and the mass factor ``μ = Δm/m`` [1], a random constant (the true mass
    is ``(1 + μ)`` times the model's). The process model is the model's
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
            names = (*m.x_names, *ROAD_STATES)
            aug = replace(
                m,
                x_names=names,
                f=ca.Function("f", [xa, u, q], [fa]),
                y=ca.Function("y", [xa, u, q], [m.y(x, u, qg)]),
            )
            xs = ca.SX.sym("xa", aug.nx)
            xn = aug.discrete(self.dt, 2)(xs, u, q)[0]
            # the brake's share of the deceleration [m/s²] (linear in its command)
            brake = ca.jacobian(aug.f(xs, u, q)[iv], u[1]) * u[1]
            step = ca.Function("step", [xs, u, q], [xn, ca.jacobian(xn, xs), brake])
            yv = aug.y(xs, u, q)
            h = ca.vertcat(xs[iv], yv[1], xs[m.x_names.index("engine.p_m")])
            meas = ca.Function("h", [xs, u, q], [h, ca.jacobian(h, xs), yv])
            self._funcs[variant] = (step, meas, names)
        return self._funcs[variant]

    def _process_cov(
        self, names: tuple[str, ...], speed: float, brake_accel: float = 0.0
    ) -> np.ndarray:
        from ptctrl.mpc.control_model import SCALES

        tn, sq = self.tuning, np.sqrt(self.dt)
        std = [tn.state_walk * SCALES.get(n, 1.0) * sq for n in names[: -len(ROAD_STATES)]]
        grade = tn.grade_walk * np.sqrt(abs(speed) * self.dt)  # per distance travelled
        Q = np.diag(np.array([*std, grade, tn.mass_walk * sq]) ** 2)
        iv = names.index("vehicle.v")
        Q[iv, iv] = tn.speed_walk**2 * self.dt + (tn.brake_gain * brake_accel * self.dt) ** 2
        return Q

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
        x[_GRADE:] = 0.0
        P = np.diag([(0.5 * SCALES.get(k, 1.0)) ** 2 for k in names])
        P[_GRADE, _GRADE] = self.tuning.grade_initial**2
        P[_MASS, _MASS] = self.tuning.mass_initial**2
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
            K[_GRADE:] = 0.0
        elif not adapt_mass:
            K[_MASS] = 0.0
        self.x = self.x + K @ nu
        self.x[_GRADE] = min(max(self.x[_GRADE], -0.3), 0.3)  # no road is steeper than 30 %
        I_KH = np.eye(len(self.x)) - K @ H
        self.P = I_KH @ self.P @ I_KH.T + K @ R @ K.T  # Joseph form: stays symmetric
        for k in _ECU_STATES:
            i = self.names.index(k)
            self.x[i] = float(y[k])
            self.P[i, :] = 0.0
            self.P[:, i] = 0.0
        self.x[_MASS] = max(self.x[_MASS], -0.5)  # a car is never half its empty mass
        self.outputs = np.array(meas(self.x, u, q)[2]).ravel()
        return self.x.copy()

    def predict(self, u: np.ndarray, q: np.ndarray) -> None:
        """Time update over one sample with the pedals ``u`` applied and parameters ``q``.

        The grade's walk is added whether or not the grade is learnt at the next update
        (the road changes under the car with the distance it travels, seen or not); its
        uncertainty after a stretch where it was not learnt is what lets the next
        updates move the grade rather than the mass."""
        if self.x is None or self.P is None or self.variant is None:
            return
        step, _, names = self._functions(self.variant)
        xn, A, brake = step(self.x, np.asarray(u, float)[:2], q)
        A = np.array(A)
        speed = float(self.x[names.index("vehicle.v")])
        self.x = np.array(xn).ravel()
        Q = self._process_cov(names, speed, float(brake))
        self.P = A @ self.P @ A.T + Q

    @property
    def grade(self) -> float:
        """Estimated road grade [rad]."""
        return float(self.x[_GRADE]) if self.x is not None else 0.0

    @property
    def mass_factor(self) -> float:
        """Estimated mass over the model's [1]."""
        return 1.0 + float(self.x[_MASS]) if self.x is not None else 1.0

    @property
    def std(self) -> tuple[float, float]:
        """Standard deviations of ``(grade [rad], mass factor [1])``."""
        if self.P is None:
            return math.nan, math.nan
        return float(np.sqrt(self.P[_GRADE, _GRADE])), float(np.sqrt(self.P[_MASS, _MASS]))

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
