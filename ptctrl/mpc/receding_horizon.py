"""The receding-horizon solve of the throttle-MPC problem, shared by the throttle and shift MPCs.

Both controllers solve the problem of :mod:`ptctrl.mpc.transcription` sample after
sample on one of two control models, the converter open or locked
(:func:`~ptctrl.mpc.control_model.build_control_model`), with stage parameters of their
own (the gears each expects over the horizon). What they share lives here:

- one :class:`Variant` per control model: its transcription, solver and state estimator,
  compiled once;
- the augmented initial state (the estimate, the previous input and speed);
- the warm start: the previous plan's controls shifted by one sample and its multipliers,
  or after a cold start (no plan on this variant) the last input held; the states are
  always simulated from the measured state, so the linearisation point is a model
  trajectory;
- after a cold start, :data:`COLD_START_SOLVES` solves in a row, each from the model
  trajectory of the last controls;
- the check of a solution and the fallbacks: a failed, non-finite or out-of-bounds plan
  is replaced by the previous plan shifted by the samples since it was made, and when
  none is left by the baseline driver's pedals; both are counted in
  :attr:`RecedingHorizon.fallbacks`;
- clean actuation: the pedals applied are never throttle and brake together
  (:func:`exclusive_pedals`; the optimiser may plan a little of both, the throttle to
  hold the manifold and the brake to trim the speed, which no driver does).

Every solve goes through :meth:`RecedingHorizon.solve_instance`, which first tells the
:attr:`RecedingHorizon.observers` what is solved (benchmarks record problem instances
that way).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ptctrl.mpc.control_model import ControlModel, build_control_model
from ptctrl.mpc.estimation import FullStateFeedback, StateEstimator
from ptctrl.mpc.problem import MpcProblem
from ptctrl.mpc.solvers import MpcSolver, SolveResult, make_solver
from ptctrl.mpc.transcription import Transcription, transcribe

__all__ = [
    "COLD_START_SOLVES",
    "Plan",
    "RecedingHorizon",
    "SolveObserver",
    "Variant",
    "exclusive_pedals",
]

#: Solves in a row after a cold start: from the held input the first iterate is far from
#: the optimum, and a real-time iteration takes a few steps to reach it.
COLD_START_SOLVES = 3

#: Bound tolerance of the first controls of an accepted plan.
_BOUND_TOLERANCE = 1e-6

#: Called before every solve with ``(variant, w0, p, lam_g0)``: the variant's name and the
#: solver's arguments (warm start, parameters, multipliers or ``None``).
SolveObserver = Callable[[str, np.ndarray, np.ndarray, np.ndarray | None], None]


def exclusive_pedals(throttle: float, brake: float) -> tuple[float, float]:
    """``(throttle, brake)`` [1] with at most one pedal applied: where both are, the
    smaller is released (the larger one says which way the plan pushes the car; the
    smaller only trims it, and the next solve re-plans from what was applied)."""
    throttle, brake = float(throttle), float(brake)
    if throttle > 0.0 and brake > 0.0:
        return (throttle, 0.0) if throttle >= brake else (0.0, brake)
    return throttle, brake


@dataclass
class Variant:
    """The throttle-MPC problem on one control model.

    Attributes
    ----------
    model
        Control model (:attr:`~ptctrl.mpc.control_model.ControlModel.variant` names it).
    tr
        Its transcription.
    solver
        Solver of ``tr`` (:func:`~ptctrl.mpc.solvers.make_solver`).
    estimator
        State estimator on ``model``.
    """

    model: ControlModel
    tr: Transcription
    solver: MpcSolver
    estimator: StateEstimator


@dataclass(frozen=True)
class Plan:
    """An accepted solution: the variant solved, decision vector, multipliers, time [s]."""

    variant: str
    w: np.ndarray
    lam_g: np.ndarray | None
    t: float


class RecedingHorizon:
    """The throttle-MPC problem solved sample after sample (module docstring).

    Parameters
    ----------
    params
        Parameter values by path of the control models.
    problem
        :class:`~ptctrl.mpc.problem.MpcProblem` (horizon, weights, solver).
    estimator
        ``model -> StateEstimator`` (default full-state feedback).

    Attributes
    ----------
    variants
        The variants built so far, by name (``"open"``, ``"locked"``).
    plan
        The last accepted :class:`Plan` (``None``: the next solve is a cold start).
    u_prev, v_prev
        Pedals applied and speed measured at the previous sample (:meth:`remember`).
    fallbacks
        Fallbacks since :meth:`reset`: ``plan`` (previous plan shifted) and ``driver``.
    observers
        :data:`SolveObserver` callbacks, each called before every solve.
    """

    def __init__(
        self,
        params: Mapping[str, float],
        problem: MpcProblem,
        estimator: Callable[[ControlModel], StateEstimator] = FullStateFeedback,
    ) -> None:
        self.params = params
        self.problem = problem
        self.estimator = estimator
        self.variants: dict[str, Variant] = {}
        self.observers: list[SolveObserver] = []
        self.reset()

    def variant(self, name: str) -> Variant:
        """The variant ``name``, built (and its functions compiled) on first use."""
        if name not in self.variants:
            model = build_control_model(self.params, name)
            tr = transcribe(model, self.problem)
            self.variants[name] = Variant(model, tr, make_solver(tr), self.estimator(model))
        return self.variants[name]

    def reset(self) -> None:
        """Forget the plan, the previous input and the fallback counts; reset the estimators."""
        for v in self.variants.values():
            v.estimator.reset()
        self.plan: Plan | None = None
        self.u_prev = np.zeros(2)
        self.v_prev: float | None = None
        self.fallbacks = {"plan": 0, "driver": 0}

    def remember(self, u: np.ndarray, v: float) -> None:
        """Store the pedals ``u`` applied and the speed ``v`` [m/s] measured at this sample
        (the next sample's augmented state and cold-start guess)."""
        self.u_prev, self.v_prev = u, v

    def initial_state(self, name: str, y: Mapping[str, float]) -> np.ndarray:
        """Augmented (scaled) initial state of variant ``name`` from the measurements ``y``."""
        var = self.variant(name)
        x = var.estimator.estimate(y)
        v_prev = float(y["vehicle.v"]) if self.v_prev is None else self.v_prev
        return var.tr.augment(x, self.u_prev, v_prev)

    def is_cold(self, name: str) -> bool:
        """Whether a solve of variant ``name`` starts cold (no plan of it to shift)."""
        return self.plan is None or self.plan.variant != name

    def initial_guess(
        self, name: str, X0: np.ndarray, P: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """``(w0, lam_g0)``: shifted previous controls (or the last input held), states
        simulated from ``X0`` with the stage parameters ``P``: the linearisation point is
        always a model trajectory."""
        tr = self.variant(name).tr
        if self.plan is not None and self.plan.variant == name:
            _, U = tr.unpack(self.plan.w)
            U = np.vstack([U[1:], U[-1:]])
            lam = self.plan.lam_g
            if lam is not None:
                lam = np.concatenate([lam[tr.nX + tr.nh :], lam[-(tr.nX + tr.nh) :]])
        else:
            U = np.tile(np.concatenate([self.u_prev, [0.0, 0.0]]), (tr.N, 1))
            lam = None
        return tr.pack(tr.rollout(X0, U, P), U), lam

    def solve_instance(
        self, name: str, w0: np.ndarray, p: np.ndarray, lam_g0: np.ndarray | None
    ) -> SolveResult:
        """One solve of variant ``name`` from ``w0`` (the observers are told first)."""
        for observer in self.observers:
            observer(name, w0, p, lam_g0)
        return self.variant(name).solver.solve(w0, p, lam_g0)

    def solve(
        self, name: str, X0: np.ndarray, P: np.ndarray, *, repeats: int | None = None
    ) -> SolveResult:
        """Solve variant ``name`` from ``X0`` with stage parameters ``P``, warm-started.

        Parameters
        ----------
        name
            Variant.
        X0, P
            Augmented initial state (:meth:`initial_state`) and ``(N + 1, nP)`` stage
            parameters.
        repeats
            Solves in a row, each from the model trajectory of the last controls
            (stopping at a failure); default :data:`COLD_START_SOLVES` after a cold start,
            else one.

        Returns
        -------
        SolveResult
            The last solve's, with the wall time of all of them.
        """
        tr = self.variant(name).tr
        p = tr.parameters(X0, P)
        if repeats is None:
            repeats = COLD_START_SOLVES if self.is_cold(name) else 1
        w0, lam0 = self.initial_guess(name, X0, P)
        res = self.solve_instance(name, w0, p, lam0)
        elapsed = res.solve_time_s
        for _ in range(repeats - 1):
            if not res.success:
                break
            _, U = tr.unpack(res.w)
            res = self.solve_instance(name, tr.pack(tr.rollout(X0, U, P), U), p, res.lam_g)
            elapsed += res.solve_time_s
        return SolveResult(
            res.w, res.cost, res.success, res.status, res.iterations, elapsed, res.lam_g
        )

    def apply(
        self,
        t: float,
        name: str,
        res: SolveResult,
        P: np.ndarray,
        driver_pedals: tuple[float, float],
        info: dict[str, Any],
    ) -> tuple[float, float]:
        """The pedals ``(throttle, brake)`` at time ``t`` from the solve ``res`` of variant
        ``name``, or from a fallback.

        An accepted solution (successful, finite, first controls within their bounds)
        becomes the :attr:`plan` and its prediction goes to ``info["prediction"]``;
        otherwise the previous plan of the same variant, shifted by the samples since it
        was made, or the driver's ``driver_pedals``. ``info["fallback"]`` says which
        (``None``, ``"plan"``, ``"driver"``). The pedals are made exclusive
        (:func:`exclusive_pedals`); the estimator is told the pedals applied and the first
        stage's model parameters ``P[0, :4]``.
        """
        var = self.variant(name)
        tr = var.tr
        X, U = tr.unpack(res.w)
        lb, ub = tr.lbU[:2], tr.ubU[:2]
        ok = bool(res.success and np.all(np.isfinite(res.w)))
        ok = ok and bool(
            np.all(U[0, :2] >= lb - _BOUND_TOLERANCE) and np.all(U[0, :2] <= ub + _BOUND_TOLERANCE)
        )
        if ok:
            self.plan = Plan(name, res.w, res.lam_g, t)
            info["fallback"] = None
            u0 = np.array(exclusive_pedals(*np.clip(U[0, :2], lb, ub)))
            dt = self.problem.sample_time
            info["prediction"] = {
                "t": (t + dt * np.arange(tr.N + 1)).tolist(),
                "v": X[:, var.model.speed_index].tolist(),
                "throttle": U[:, 0].tolist(),
                "brake": U[:, 1].tolist(),
            }
            var.estimator.predict(u0, P[0, :4])
            return float(u0[0]), float(u0[1])
        # fallback 1: the previous plan, shifted by the samples since it was made
        if self.plan is not None and self.plan.variant == name:
            k = round((t - self.plan.t) / self.problem.sample_time)
            if 0 < k < tr.N:
                _, U_prev = tr.unpack(self.plan.w)
                self.fallbacks["plan"] += 1
                info["fallback"] = "plan"
                u0 = np.array(exclusive_pedals(*np.clip(U_prev[k, :2], lb, ub)))
                var.estimator.predict(u0, P[0, :4])
                return float(u0[0]), float(u0[1])
        # fallback 2: the baseline driver
        self.plan = None
        self.fallbacks["driver"] += 1
        info["fallback"] = "driver"
        pedals = exclusive_pedals(*driver_pedals)
        var.estimator.predict(np.array(pedals), P[0, :4])
        return pedals
