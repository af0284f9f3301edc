"""Multiple-shooting transcription of the throttle-MPC problem, stage by stage.

The control model's discrete step (RK4 with quasi-static refinement) is augmented with
the previous input and the previous speed, so that every cost term and constraint is
*stage-local* — a function of one stage's state ``X_k`` and controls ``U_k`` only:

``X = [x, u_prev (2), v_prev]``, ``U = [throttle, brake, s_engine, s_speed]``

with two slacks of the soft constraints.

The stage cost is a least-squares part ``½‖r_k‖²`` (speed error, jerk, pedal rates,
regularisation, quadratic slack) plus ``c_k`` (fuel, brake, linear slack). Decision
vector order ``[X_0, U_0, X_1, U_1, …, X_N]`` and constraints ``[F(X_0, U_0) − X_1; h_0;
F(X_1, U_1) − X_2; h_1; …]`` (gap, then path constraints, per stage) are the OCP structure
that FATROP and HPIPM detect; the initial state is fixed through the bounds of ``X_0``.
:class:`Transcription` keeps both the stage functions (for the real-time iteration) and
the whole NLP (for IPOPT, SQP, FATROP); nothing is rebuilt between samples.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ptctrl.mpc.control_model import ControlModel
from ptctrl.mpc.problem import MpcProblem

__all__ = ["Transcription", "transcribe"]

#: Controls per stage: throttle, brake, slack of the engine-speed ceiling, slack of the
#: speed band.
N_CONTROLS = 4
#: Stage parameters beyond the model's: the reference speed at the stage's node [m/s].
N_REFERENCE = 1


@dataclass(frozen=True)
class Transcription:
    """The transcribed OCP: stage functions, the NLP and the packing of its vectors.

    Attributes
    ----------
    model, problem
        What was transcribed.
    nX, nU, nP, nh
        Sizes of the augmented (scaled) state, the stage controls, the stage parameters
        (``[q (4), v_ref]``) and the path constraints.
    stage
        ``(X, U, P) -> (X_next, h, r, c)``: scaled successor state, path constraints
        (bounds :attr:`lbh`, :attr:`ubh`), least-squares residual and the other cost.
    stage_jac
        ``(X, U, P) -> (X_next, h, r, c, J_F, J_h, J_r, J_c)`` with the Jacobians with
        respect to ``[X; U]`` (one function: common subexpressions evaluated once).
    terminal, terminal_jac
        Terminal residual ``r_N(X, P)`` and ``(r_N, J_rN)``.
    outputs
        ``y(X, U, P)``: model outputs at the stage's start and the stage's fuel [kg].
    nlp
        ``{"x", "p", "f", "g"}`` of the whole horizon (MX); ``p = [X̂_0; vec(P)]``.
    """

    model: ControlModel
    problem: MpcProblem
    nX: int
    nU: int
    nP: int
    nh: int
    stage: ca.Function = field(repr=False)
    stage_jac: ca.Function = field(repr=False)
    terminal: ca.Function = field(repr=False)
    terminal_jac: ca.Function = field(repr=False)
    outputs: ca.Function = field(repr=False)
    lbh: np.ndarray = field(repr=False)
    ubh: np.ndarray = field(repr=False)
    lbU: np.ndarray = field(repr=False)
    ubU: np.ndarray = field(repr=False)
    nlp: dict[str, ca.MX] = field(repr=False)
    lbg: np.ndarray = field(repr=False)
    ubg: np.ndarray = field(repr=False)
    scale: np.ndarray = field(repr=False)

    @property
    def N(self) -> int:
        return self.problem.horizon

    @property
    def n_w(self) -> int:
        """Length of the decision vector."""
        return self.N * (self.nX + self.nU) + self.nX

    def x_slice(self, k: int) -> slice:
        """Position of ``X_k`` in the decision vector."""
        start = k * (self.nX + self.nU)
        return slice(start, start + self.nX)

    def u_slice(self, k: int) -> slice:
        """Position of ``U_k`` in the decision vector."""
        start = k * (self.nX + self.nU) + self.nX
        return slice(start, start + self.nU)

    def bounds(self, p: np.ndarray, *, ranges: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """``(lbw, ubw)``: input bounds, state ranges, ``X_0`` fixed at ``p[:nX]``.

        ``ranges=False`` leaves the states free: the real-time iteration's QP uses that,
        since hard state bounds on a linearised prediction can make it infeasible.
        """
        lo, hi = self.model.x_range
        if not ranges:
            lo, hi = np.full_like(lo, -np.inf), np.full_like(hi, np.inf)
        lbX = np.concatenate([lo, [-0.5, -0.5, -1.0]]) / self.scale
        ubX = np.concatenate([hi, [1.5, 1.5, 70.0]]) / self.scale
        lb = np.tile(np.concatenate([lbX, self.lbU]), self.N + 1)[: self.n_w]
        ub = np.tile(np.concatenate([ubX, self.ubU]), self.N + 1)[: self.n_w]
        x0 = np.asarray(p, float)[: self.nX]
        lb[self.x_slice(0)], ub[self.x_slice(0)] = x0, x0
        return lb, ub

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(X (N+1, nX), U (N, nU))`` in physical units from a (scaled) decision vector."""
        w = np.asarray(w, dtype=float).ravel()
        X = np.array([w[self.x_slice(k)] * self.scale for k in range(self.N + 1)])
        U = np.array([w[self.u_slice(k)] for k in range(self.N)])
        return X, U

    def pack(self, X: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Scaled decision vector from ``X (N+1, nX)`` and ``U (N, nU)`` (physical)."""
        w = np.empty(self.n_w)
        for k in range(self.N):
            w[self.x_slice(k)] = X[k] / self.scale
            w[self.u_slice(k)] = U[k]
        w[self.x_slice(self.N)] = X[self.N] / self.scale
        return w

    def parameters(self, X0: np.ndarray, P: np.ndarray) -> np.ndarray:
        """NLP parameter vector from the initial augmented state (physical) and
        ``P (N+1, nP)``."""
        X0 = np.asarray(X0, float).ravel() / self.scale
        return np.concatenate([X0, np.asarray(P, float).ravel()])

    def stage_parameters(self, p: np.ndarray) -> np.ndarray:
        """``P (N+1, nP)`` back from an NLP parameter vector."""
        return np.asarray(p, float)[self.nX :].reshape(self.N + 1, self.nP)

    def augment(self, x: np.ndarray, u_prev: np.ndarray, v_prev: float) -> np.ndarray:
        """Augmented state ``X`` from the model state and the memory of the last sample."""
        return np.concatenate([x, np.asarray(u_prev, float)[:2], [v_prev]])

    def rollout(self, X0: np.ndarray, U: np.ndarray, P: np.ndarray) -> np.ndarray:
        """States ``X (N+1, nX)`` (physical) of the model under ``U`` from ``X0``
        (one call of the compiled, accumulated stage map)."""
        if "_rollout" not in self.__dict__:
            from ptctrl.buffered import BufferedFunction
            from ptctrl.cache import shared_library_function

            Xs, Us, Ps = (
                ca.SX.sym(n, k) for n, k in (("X", self.nX), ("U", self.nU), ("P", self.nP))
            )
            step = ca.Function("dynamics", [Xs, Us, Ps], [self.stage(Xs, Us, Ps)[0]])
            # on numpy memory (no DM conversions): called for every warm start
            self.__dict__["_rollout"] = BufferedFunction(
                shared_library_function(step).mapaccum(self.N)
            )
        X0s = np.asarray(X0, float) / self.scale
        # column-major (CasADi's) flattening of the (n, N) arguments and the (nX, N) result
        (Xn,) = self.__dict__["_rollout"](
            X0s, np.asarray(U, float).ravel(), np.asarray(P[: self.N], float).ravel()
        )
        return np.vstack([X0s, Xn.reshape(self.N, self.nX)]) * self.scale


def augmented_scale(model: ControlModel) -> np.ndarray:
    """Nominal magnitudes of the augmented state ``[x, u_prev, v_prev]``."""
    return np.concatenate([model.x_scale, [1.0, 1.0], [10.0]])


def _stage_functions(model: ControlModel, problem: MpcProblem) -> dict[str, Any]:
    nx = model.nx
    nX, nU = nx + 3, N_CONTROLS
    nq = len(model.q_names)
    dt = problem.sample_time
    w, b, s = problem.weights, problem.bounds, problem.soft
    F = model.discrete(dt, problem.substeps)
    scale = augmented_scale(model)
    Xs = ca.SX.sym("X", nX)  # scaled: X = scale * Xs
    X = scale * Xs
    U = ca.SX.sym("U", nU)
    nP = nq + N_REFERENCE
    P = ca.SX.sym("P", nP)
    x = X[:nx]
    u_prev, v_prev = X[nx : nx + 2], X[nx + 2]
    u, slack = U[:2], U[2:]
    q, v_ref = P[:nq], P[nq]
    iv = model.speed_index
    x_next, fuel, _ = F(x, u, q)
    v, v_next = x[iv], x_next[iv]
    y0 = model.y(x, u, q)  # at the stage's start
    X_next = ca.vertcat(x_next, u, v) / scale
    jerk = (v_next - 2 * v + v_prev) / dt**2
    rate = (u - u_prev) / dt
    r = ca.vertcat(
        np.sqrt(w.speed) * (v - v_ref),
        np.sqrt(w.jerk) * jerk,
        np.sqrt(w.throttle_rate) * rate[0],
        np.sqrt(w.brake_rate) * rate[1],
        np.sqrt(w.regularisation) * u,
        np.sqrt(s.slack_quadratic) * slack,
    )
    c = w.fuel * 1e3 * fuel + w.brake * u[1] + s.slack_linear * ca.sum1(slack)
    h = ca.vertcat(
        rate,
        (y0[1] - s.engine_speed_max) / 100.0 - slack[0],
        v - v_ref - s.speed_band - slack[1],
        v_ref - v - s.speed_band - slack[1],
    )
    lbh = np.array([-b.throttle_rate, -b.brake_rate, -np.inf, -np.inf, -np.inf])
    ubh = np.array([b.throttle_rate, b.brake_rate, 0.0, 0.0, 0.0])
    r_N = ca.vertcat(np.sqrt(w.speed + w.terminal_speed) * (v - v_ref))
    V = ca.vertcat(Xs, U)
    outs = [X_next, h, r, c]
    jacs = [ca.jacobian(o, V) for o in outs]
    args, names = [Xs, U, P], ["X", "U", "P"]
    return {
        "nX": nX,
        "nU": nU,
        "nP": nP,
        "stage": ca.Function("stage", args, outs, names, ["X_next", "h", "r", "c"]),
        "stage_jac": ca.Function(
            "stage_jac",
            args,
            outs + jacs,
            names,
            ["X_next", "h", "r", "c", "J_F", "J_h", "J_r", "J_c"],
        ),
        "terminal": ca.Function("terminal", [Xs, P], [r_N], ["X", "P"], ["r"]),
        "terminal_jac": ca.Function(
            "terminal_jac", [Xs, P], [r_N, ca.jacobian(r_N, Xs)], ["X", "P"], ["r", "J_r"]
        ),
        "outputs": ca.Function("outputs", args, [ca.vertcat(y0, fuel)], names, ["y"]),
        "lbh": lbh,
        "ubh": ubh,
        "lbU": np.array([b.throttle[0], b.brake[0], 0.0, 0.0]),
        "ubU": np.array([b.throttle[1], b.brake[1], np.inf, np.inf]),
        "scale": scale,
    }


def transcribe(model: ControlModel, problem: MpcProblem) -> Transcription:
    """Transcribe ``problem`` on ``model`` by multiple shooting (built once)."""
    st = _stage_functions(model, problem)
    nX, nU, nP = st["nX"], st["nU"], st["nP"]
    N = problem.horizon
    Xs = [ca.MX.sym(f"X{k}", nX) for k in range(N + 1)]
    Us = [ca.MX.sym(f"U{k}", nU) for k in range(N)]
    X0 = ca.MX.sym("X0", nX)
    Ps = ca.MX.sym("P", nP, N + 1)
    stage = st["stage"]
    # the stage function evaluated for all stages at once (one mapped call)
    X_next, H, R, C = stage.map(N)(ca.horzcat(*Xs[:N]), ca.horzcat(*Us), Ps[:, :N])
    r_N = st["terminal"](Xs[N], Ps[:, N])
    f = 0.5 * ca.sumsqr(R) + ca.sum2(C) + 0.5 * ca.sumsqr(r_N)
    g: list[ca.MX] = []
    lbg: list[np.ndarray] = []
    ubg: list[np.ndarray] = []
    w: list[ca.MX] = []
    for k in range(N):
        w += [Xs[k], Us[k]]
        g += [X_next[:, k] - Xs[k + 1], H[:, k]]
        lbg += [np.zeros(nX), st["lbh"]]
        ubg += [np.zeros(nX), st["ubh"]]
    w.append(Xs[N])
    nlp = {"x": ca.vertcat(*w), "p": ca.vertcat(X0, ca.vec(Ps)), "f": f, "g": ca.vertcat(*g)}
    return Transcription(
        model=model,
        problem=problem,
        nX=nX,
        nU=nU,
        nP=nP,
        nh=len(st["lbh"]),
        stage=stage,
        stage_jac=st["stage_jac"],
        terminal=st["terminal"],
        terminal_jac=st["terminal_jac"],
        outputs=st["outputs"],
        lbh=st["lbh"],
        ubh=st["ubh"],
        lbU=st["lbU"],
        ubU=st["ubU"],
        nlp=nlp,
        lbg=np.concatenate(lbg),
        ubg=np.concatenate(ubg),
        scale=st["scale"],
    )
