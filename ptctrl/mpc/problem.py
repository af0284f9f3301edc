"""The throttle-MPC optimal control problem as plain, frozen settings.

Everything that defines the optimisation (horizon, sample time, weights, bounds, rate
limits, soft constraints) lives here, separate from how it is transcribed
(:mod:`ptctrl.mpc.transcription`) and solved (:mod:`ptctrl.mpc.solvers`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace
from typing import Any

__all__ = ["Bounds", "MpcProblem", "SoftConstraints", "Weights"]


@dataclass(frozen=True)
class Weights:
    """Cost weights; every term is summed over the horizon's stages.

    Attributes
    ----------
    speed
        Per (m/s)² of speed error ``v_k − v_ref,k`` at every stage end.
    terminal_speed
        Per (m/s)² of speed error at the horizon's end (added to ``speed``).
    fuel
        Per gram of fuel burnt over a stage.
    jerk
        Per (m/s³)² of the predicted jerk ``(v_{k+1} − 2v_k + v_{k−1})/Δt²``.
    throttle_rate
        Per (1/s)² of throttle rate ``Δu/Δt``.
    brake_rate
        Per (1/s)² of brake-pedal rate.
    brake
        Per unit of brake pedal (linear: braking wastes the kinetic energy the engine
        paid for, so the MPC prefers coasting when it suffices).
    regularisation
        Per squared input (throttle and brake) [1]: keeps the QP strictly convex.
    """

    speed: float = 4.0
    terminal_speed: float = 4.0
    fuel: float = 2.0
    jerk: float = 0.02
    throttle_rate: float = 0.05
    brake_rate: float = 0.05
    brake: float = 0.2
    regularisation: float = 1e-3


@dataclass(frozen=True)
class Bounds:
    """Hard bounds and rate limits of the inputs.

    Attributes
    ----------
    throttle, brake
        ``(lower, upper)`` pedal positions [1].
    throttle_rate, brake_rate
        Largest pedal change per second [1/s] (hard, linear constraints).
    """

    throttle: tuple[float, float] = (0.0, 1.0)
    brake: tuple[float, float] = (0.0, 1.0)
    throttle_rate: float = 2.0
    brake_rate: float = 4.0


@dataclass(frozen=True)
class SoftConstraints:
    """Constraints relaxed by slack variables (penalised linearly and quadratically).

    Attributes
    ----------
    engine_speed_max
        Engine speed ceiling [rad/s] (below the rev limiter).
    speed_band
        Largest speed error [m/s] tolerated before the slack is charged.
    slack_linear, slack_quadratic
        Penalty per unit and per squared unit of slack (in the constraint's unit).
    """

    engine_speed_max: float = 5500 * 3.141592653589793 / 30
    speed_band: float = 1.0
    slack_linear: float = 50.0
    slack_quadratic: float = 500.0


@dataclass(frozen=True)
class MpcProblem:
    """Throttle-MPC problem: settings of the horizon, the cost and the constraints.

    Attributes
    ----------
    horizon
        Number of stages ``N``.
    sample_time
        Stage length Δt [s]; the controller is meant to run at this period.
    substeps
        Integration steps per stage of the discrete model (linearly implicit Euler for
        the stiff states, RK4 for the others).
    weights, bounds, soft
        :class:`Weights`, :class:`Bounds`, :class:`SoftConstraints`.
    solver
        Solver name of :data:`ptctrl.mpc.solvers.SOLVERS` (``"rti-hpipm"``, ``"ipopt"``…).
    step_damping
        Levenberg–Marquardt weight [1/unit²] added to the Gauss–Newton Hessian on the inputs
        of the SQP/RTI step, ``½ μ‖ΔU‖²``. The fuel and brake costs are linear, so
        without it the Hessian has no curvature along them and a full step jumps between
        plans: at a hill start the real-time iteration alternated every sample, with
        throttle and brake applied together. The term vanishes at a converged solution,
        so the optimum is unchanged.
    max_iter
        Iteration limit of the iterative NLP solvers (``0``/``1`` force failures in tests).
    tolerance
        Convergence tolerance of the NLP solvers.
    solver_options
        Extra options passed to the CasADi plug-in.
    """

    horizon: int = 20
    sample_time: float = 0.1
    substeps: int = 3
    weights: Weights = field(default_factory=Weights)
    bounds: Bounds = field(default_factory=Bounds)
    soft: SoftConstraints = field(default_factory=SoftConstraints)
    solver: str = "rti-hpipm"
    step_damping: float = 0.1
    max_iter: int = 50
    tolerance: float = 1e-6
    solver_options: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)

    def with_weights(self, **changes: float) -> MpcProblem:
        """A copy with some weights changed (``problem.with_weights(fuel=5.0)``)."""
        return replace(self, weights=replace(self.weights, **changes))

    def with_solver(self, solver: str, **changes: Any) -> MpcProblem:
        """A copy using ``solver`` (and other top-level changes)."""
        return replace(self, solver=solver, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (for JSON)."""
        return asdict(self)
