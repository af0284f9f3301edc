"""A small dense primal-dual interior-point QP solver: the reference of the exported C.

Solves ::

    min_x  ½ xᵀH x + gᵀx    s.t.  lba ≤ A x ≤ uba,   lbx ≤ x ≤ ubx

(``H`` symmetric positive definite; bounds beyond ``±1e20`` are absent) by Mehrotra's
predictor–corrector on the slack form: every finite side of a row or bound is an
inequality ``s = ±(c_iᵀx − b_i) ≥ 0`` with a multiplier ``z ≥ 0``; each iteration
factorises the normal matrix ``K = H + Aᵀdiag(W_a)A + diag(W_x)`` (``W = z/s`` of both
sides summed) once by Cholesky and solves it twice (predictor, corrector). One step
length for primal and dual, fraction to the boundary 0.995, a cold start (``x = 0``,
``s = max(residual, 1)``, ``z = 1``), a fixed iteration cap.

This is, line for line, the algorithm of ``templates/ptctrl_qp.c``, which
:mod:`ptctrl.export.mpc_c` ships with the exported MPC, and operation for operation its
arithmetic: every sum is accumulated in the C's order (the products with ``A`` and
``H``, the normal matrix row by row, the right-looking Cholesky factorisation and its
solves), so the two round alike. The C skips the structural zeros of ``A`` and of the
factor, which here are exact zeros added. That is what makes the exported step checkable
to 1e-6 on every output: on steps whose condensed QP's curvature spans 1e14 a different
order of summation (BLAS, LAPACK) moved the solution by up to 1e-5. It costs speed: about
60 ms per QP of the throttle MPC (80 variables, 100 rows), against 10 ms with NumPy's
BLAS products. :data:`MAX_ITER`, :data:`TOL` and :data:`TOL_MU` are written into the
exported header, so the two solvers stop by the same rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["INF", "MAX_ITER", "TOL", "TOL_MU", "DenseQpResult", "solve_dense_qp"]

#: Bounds at or beyond this magnitude are absent.
INF = 1e20
#: Iteration cap (the C returns nonzero when it is reached unconverged).
MAX_ITER = 50
#: Convergence, relative to the gradient's scale ``G = max(max |g|, TOL)``: max |dual
#: residual| at most ``TOL · max(G, D)`` with ``D`` the size of the terms it sums
#: (``max_j (|H||x| + |C|ᵀ|λ| + |g|)_j``, its rounding floor), max |primal residual| at most
#: ``TOL · (1 + max |finite bound|)``, mean complementarity ``sᵀz / n_c`` at most
#: ``TOL_MU · G``. Relative to ``G`` because the MPC's QP can be ill-conditioned (smallest
#: curvature 1e-10 of the largest) with a small gradient, where absolute tolerances left
#: the step 2.6e-3 off rti-hpipm's; the complementarity is the tight one (weakly active
#: rows carry tiny multipliers, and a row's distance ``s ≈ μ / z`` limits the accuracy).
#: ``D`` keeps the dual test achievable: on steps with a tiny gradient (``max |g|`` ~1e-8,
#: curvature down to 1e-14 of the largest) ``TOL · G`` was below the rounding of the
#: residual, and the iterates wandered along a flat direction until :data:`MAX_ITER`
#: (5 of 1034 recorded UDDS steps; with ``D`` all converge, in at most 23 iterations).
TOL = 1e-12
#: Convergence: mean complementarity, relative to ``G`` (see :data:`TOL`).
TOL_MU = 1e-13
#: Fraction to the boundary of the step length.
TAU = 0.995


@dataclass(frozen=True)
class DenseQpResult:
    """Solution of :func:`solve_dense_qp`.

    Attributes
    ----------
    x
        Primal solution.
    lam_a, lam_x
        Multipliers of the rows and of the bounds, CasADi's sign convention (positive at
        an active upper side, negative at an active lower side).
    iterations
        Iterations taken.
    converged
        Whether :data:`TOL` was met within :data:`MAX_ITER`.
    """

    x: np.ndarray
    lam_a: np.ndarray
    lam_x: np.ndarray
    iterations: int
    converged: bool


# The products, sums and factorisation below run in the C's order of operations (each
# entry's terms accumulated one by one, in the C's loop order, from 0), so that NumPy and
# the C round identically: the condensed QP's curvature can span 1e14, and there any
# other order (BLAS's blocked sums, LAPACK's Cholesky) moved the solution by up to 1e-5.
# Terms the C skips as structural zeros are exact zeros here (adding them changes nothing).


def _seq_sum(terms: np.ndarray) -> float:
    """``((0 + t_0) + t_1) + …``: a sum in order (the C's accumulation loop)."""
    return float(np.cumsum(terms)[-1]) if terms.size else 0.0


def _mul_C(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``[A x; x]``, each row's products summed in column order (the C's ``mul_C``)."""
    v = np.zeros(A.shape[0])
    for j in range(A.shape[1]):
        v = v + A[:, j] * x[j]
    return np.concatenate([v, x])


def _mul_Ct(A: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``Aᵀ y[:m] + y[m:]``, starting from ``y[m:]``, rows added in order (``mul_Ct``)."""
    m = A.shape[0]
    out = y[m:].copy()
    for i in range(m):
        out = out + A[i] * y[i]
    return out


def _cholesky(K: np.ndarray) -> np.ndarray:
    """Lower Cholesky factor by the C's right-looking elimination (column by column, the
    trailing lower block updated by ``L_ik L_jk``); only ``K``'s lower triangle is read."""
    L = np.tril(K)
    n = L.shape[0]
    for k in range(n):
        d = L[k, k]
        if not d > 0.0:
            raise np.linalg.LinAlgError("normal matrix not positive definite")
        d = np.sqrt(d)
        L[k, k] = d
        c = L[k + 1 :, k] / d
        L[k + 1 :, k] = c
        L[k + 1 :, k + 1 :] -= np.outer(c, c)
    return np.tril(L)


def _chol_solve(L: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(L Lᵀ)⁻¹ b``: forward by columns, backward by rows summed in order (``chol_solve``)."""
    b = b.copy()
    n = b.size
    for k in range(n):
        y = b[k] / L[k, k]
        b[k] = y
        b[k + 1 :] = b[k + 1 :] - L[k + 1 :, k] * y
    for k in range(n - 1, -1, -1):
        acc = np.subtract.accumulate(np.concatenate([[b[k]], L[k + 1 :, k] * b[k + 1 :]]))
        b[k] = acc[-1] / L[k, k]
    return b


@dataclass(frozen=True)
class _Iterate:
    """One iteration's data: the Newton direction and the step to the boundary."""

    A: np.ndarray
    Lc: np.ndarray
    rd: np.ndarray
    rp_l: np.ndarray
    rp_u: np.ndarray
    s_l: np.ndarray
    s_u: np.ndarray
    z_l: np.ndarray
    z_u: np.ndarray
    has_lo: np.ndarray
    has_hi: np.ndarray

    def direction(self, rc_l: np.ndarray, rc_u: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(dx, ds_l, ds_u, dz_l, dz_u)`` for complementarity right-hand sides."""
        q = (rc_l + self.z_l * self.rp_l) / self.s_l - (rc_u + self.z_u * self.rp_u) / self.s_u
        rhs = -self.rd - _mul_Ct(self.A, q)
        dx = _chol_solve(self.Lc, rhs)
        dv = _mul_C(self.A, dx)
        ds_l = np.where(self.has_lo, dv + self.rp_l, 0.0)
        ds_u = np.where(self.has_hi, -dv + self.rp_u, 0.0)
        dz_l = np.where(self.has_lo, -(rc_l + self.z_l * ds_l) / self.s_l, 0.0)
        dz_u = np.where(self.has_hi, -(rc_u + self.z_u * ds_u) / self.s_u, 0.0)
        return dx, ds_l, ds_u, dz_l, dz_u

    def max_step(self, d: tuple[np.ndarray, ...]) -> float:
        """Largest ``α ≤ 1`` keeping ``s + α ds ≥ 0`` and ``z + α dz ≥ 0``."""
        alpha = 1.0
        for val, dval in zip((self.s_l, self.s_u, self.z_l, self.z_u), d[1:], strict=True):
            neg = dval < 0.0
            if np.any(neg):
                alpha = min(alpha, float(np.min(-val[neg] / dval[neg])))
        return alpha


def solve_dense_qp(
    H: np.ndarray,
    g: np.ndarray,
    A: np.ndarray,
    lba: np.ndarray,
    uba: np.ndarray,
    lbx: np.ndarray,
    ubx: np.ndarray,
    *,
    max_iter: int = MAX_ITER,
    tol: float = TOL,
    tol_mu: float = TOL_MU,
) -> DenseQpResult:
    """Solve the dense QP (see the module); arrays as NumPy, ``A`` of shape ``(m, n)``."""
    H = np.asarray(H, float)
    g = np.asarray(g, float).ravel()
    A = np.asarray(A, float).reshape(-1, g.size)
    n, m = g.size, A.shape[0]
    lo = np.concatenate([np.asarray(lba, float).ravel(), np.asarray(lbx, float).ravel()])
    hi = np.concatenate([np.asarray(uba, float).ravel(), np.asarray(ubx, float).ravel()])
    has_lo = lo > -INF
    has_hi = hi < INF
    nc = int(has_lo.sum() + has_hi.sum())
    lo_f = np.where(has_lo, lo, 0.0)
    hi_f = np.where(has_hi, hi, 0.0)
    # tolerances relative to the data, the dual and complementarity ones to |g| alone
    # (see TOL)
    g_scale = max(float(np.max(np.abs(g), initial=0.0)), tol)
    tol_d = tol * g_scale
    tol_c = tol_mu * g_scale
    tol_p = tol * (1.0 + float(max(np.max(np.abs(lo_f)), np.max(np.abs(hi_f)))))
    A_abs = np.abs(A)

    x = np.zeros(n)
    v = _mul_C(A, x)
    s_l = np.where(has_lo, np.maximum(v - lo_f, 1.0), 1.0)
    s_u = np.where(has_hi, np.maximum(hi_f - v, 1.0), 1.0)
    z_l = np.where(has_lo, 1.0, 0.0)
    z_u = np.where(has_hi, 1.0, 0.0)
    converged = False
    it = 0
    for it in range(max_iter + 1):
        v = _mul_C(A, x)
        Hx = np.zeros(n)
        H_abs_x = np.zeros(n)
        for k in range(n):  # the C's row-j loop over k (H symmetric: H[k, j] = H[j, k])
            t = H[k] * x[k]
            Hx = Hx + t
            H_abs_x = H_abs_x + np.abs(t)
        lam_v = z_l - z_u
        Clam = _mul_Ct(A, lam_v)
        rd = Hx + g - Clam
        rp_l = np.where(has_lo, v - lo_f - s_l, 0.0)
        rp_u = np.where(has_hi, hi_f - v - s_u, 0.0)
        mu = _seq_sum(s_l * z_l + s_u * z_u) / nc if nc else 0.0
        err_d = float(np.max(np.abs(rd), initial=0.0))
        err_p = max(
            float(np.max(np.abs(rp_l), initial=0.0)), float(np.max(np.abs(rp_u), initial=0.0))
        )
        # the dual residual relative to its rounding floor too: the size of the terms it
        # sums, per entry |H||x| + |C|ᵀ|z_l − z_u| + |g| (its computed value is exact
        # only to about n·eps of that; max |Hx| alone is smaller where the terms cancel,
        # and on a step with a tiny gradient left the tolerance below rounding, so the
        # iterates wandered in a flat direction until the cap)
        size_d = float(np.max(H_abs_x + _mul_Ct(A_abs, np.abs(lam_v)) + np.abs(g), initial=0.0))
        if err_d <= max(tol_d, tol * size_d) and err_p <= tol_p and mu <= tol_c:
            converged = True
            break
        if it == max_iter:
            break
        W = z_l / s_l + z_u / s_u
        K = H.copy()
        for r in range(m):  # the rows' terms in order, then the bounds' (the C's order)
            K += np.outer(A[r], W[r] * A[r])
        K[np.diag_indices(n)] += W[m:]
        Lc = _cholesky(K)

        it_state = _Iterate(A, Lc, rd, rp_l, rp_u, s_l, s_u, z_l, z_u, has_lo, has_hi)
        direction = it_state.direction
        max_step = it_state.max_step

        aff = direction(s_l * z_l, s_u * z_u)
        a_aff = max_step(aff)
        mu_aff = (
            _seq_sum(
                (s_l + a_aff * aff[1]) * (z_l + a_aff * aff[3])
                + (s_u + a_aff * aff[2]) * (z_u + a_aff * aff[4])
            )
            / nc
            if nc
            else 0.0
        )
        # Python floats: ** is the C library's pow, as in the C
        sigma = float(mu_aff / mu) ** 3 if mu > 0.0 else 0.0
        cor = direction(
            np.where(has_lo, s_l * z_l + aff[1] * aff[3] - sigma * mu, 0.0),
            np.where(has_hi, s_u * z_u + aff[2] * aff[4] - sigma * mu, 0.0),
        )
        alpha = min(1.0, TAU * max_step(cor))
        x = x + alpha * cor[0]
        s_l = s_l + alpha * cor[1]
        s_u = s_u + alpha * cor[2]
        z_l = z_l + alpha * cor[3]
        z_u = z_u + alpha * cor[4]
    lam = z_u - z_l
    return DenseQpResult(x, lam[:m], lam[m:], it, converged)
