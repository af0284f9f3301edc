/* ptctrl_qp.c: a small dense primal-dual interior-point QP solver (C99, no allocation).
 *
 *   min_x 1/2 x'Hx + g'x   s.t.  lba <= A x <= uba,  lbx <= x <= ubx
 *
 * H symmetric positive definite (n x n, column-major, both triangles), A (m x n,
 * column-major); a bound at or beyond +-PTCTRL_QP_INF is absent. Mehrotra's
 * predictor-corrector on the slack form: each finite side of a row or bound is an
 * inequality s = +-(c_i'x - b_i) >= 0 with multiplier z >= 0. Per iteration the normal
 * matrix K = H + A' diag(W_a) A + diag(W_x) (W = z/s of both sides) is factorised once
 * by Cholesky and solved twice. One step length for primal and dual, fraction to the
 * boundary PTCTRL_QP_TAU, cold start (x = 0, s = max(residual, 1), z = 1), at most
 * PTCTRL_QP_MAX_ITER iterations, converged when, with G = max(max|g|, PTCTRL_QP_TOL),
 * the largest dual residual is <= PTCTRL_QP_TOL max(G, D) (D = max_j (|H||x| +
 * |C|'|lam| + |g|)_j, the size of the terms it sums: its rounding floor), the largest
 * primal one <= PTCTRL_QP_TOL (1 + max|finite bound|) and the mean complementarity
 * <= PTCTRL_QP_TOL_MU G.
 *
 * The algorithm is that of ptctrl/export/dense_qp.py (the Python reference the exported
 * step is tested against). What the C adds is only economy: the products with A and the
 * Cholesky factorisation and solves skip structural zeros (the MPC's condensed QP has
 * many: soft-constraint slacks touch one row each, rate limits two inputs), which is the
 * same arithmetic on the nonzero entries.
 *
 * Written for ptctrl; part of ptctrl, same licence. */
#include <math.h>
#include "ptctrl_qp.h"

/* work layout (doubles): K n*n | Ar m*n (A row-major, compressed per row) | n-sized: rd,
 * rhs, dx | M-sized (M = m + n): v, lo, hi, s_l, s_u, z_l, z_u, W, q, dv, ds_l, ds_u,
 * dz_l, dz_u, as_l, as_u, rp_l, rp_u (PTCTRL_QP_WORK_DOUBLES); ints: row nonzero counts m,
 * their columns m*n, Cholesky column counts n, their rows n*n (PTCTRL_QP_WORK_INTS) */

static void mul_C(int n, int m, const double* Ar, const int* rnz, const int* rcol,
                  const double* x, double* v) {
  /* v = [A x; x], A by its nonzeros per row */
  for (int i = 0; i < m; ++i) {
    double acc = 0.0;
    const double* a = Ar + (long)i * n;
    const int* c = rcol + (long)i * n;
    for (int k = 0; k < rnz[i]; ++k) acc += a[k] * x[c[k]];
    v[i] = acc;
  }
  for (int j = 0; j < n; ++j) v[m + j] = x[j];
}

static void mul_Ct(int n, int m, const double* Ar, const int* rnz, const int* rcol,
                   const double* y, double* out, int absolute) {
  /* out = A' y[:m] + y[m:], or |A|' y[:m] + y[m:] when absolute */
  for (int j = 0; j < n; ++j) out[j] = y[m + j];
  for (int i = 0; i < m; ++i) {
    const double* a = Ar + (long)i * n;
    const int* c = rcol + (long)i * n;
    if (absolute)
      for (int k = 0; k < rnz[i]; ++k) out[c[k]] += fabs(a[k]) * y[i];
    else
      for (int k = 0; k < rnz[i]; ++k) out[c[k]] += a[k] * y[i];
  }
}

static int cholesky(int n, double* K, int* cnz, int* cidx) {
  /* in place, lower, right-looking; column k's nonzeros below the diagonal listed */
  for (int k = 0; k < n; ++k) {
    double* col = K + (long)k * n;
    double d = col[k];
    if (!(d > 0.0)) return -1;
    d = sqrt(d);
    col[k] = d;
    int* idx = cidx + (long)k * n;
    int cnt = 0;
    for (int i = k + 1; i < n; ++i)
      if (col[i] != 0.0) {
        col[i] /= d;
        idx[cnt++] = i;
      }
    cnz[k] = cnt;
    for (int jj = 0; jj < cnt; ++jj) {
      int j = idx[jj];
      double ljk = col[j];
      double* cj = K + (long)j * n;
      for (int ii = jj; ii < cnt; ++ii) cj[idx[ii]] -= col[idx[ii]] * ljk;
    }
  }
  return 0;
}

static void chol_solve(int n, const double* L, const int* cnz, const int* cidx, double* b) {
  for (int k = 0; k < n; ++k) { /* L y = b */
    const double* col = L + (long)k * n;
    const int* idx = cidx + (long)k * n;
    double y = b[k] / col[k];
    b[k] = y;
    for (int ii = 0; ii < cnz[k]; ++ii) b[idx[ii]] -= col[idx[ii]] * y;
  }
  for (int k = n - 1; k >= 0; --k) { /* L' x = y */
    const double* col = L + (long)k * n;
    const int* idx = cidx + (long)k * n;
    double acc = b[k];
    for (int ii = 0; ii < cnz[k]; ++ii) acc -= col[idx[ii]] * b[idx[ii]];
    b[k] = acc / col[k];
  }
}

typedef struct {
  int n, m, M;
  const double *H, *g, *Ar;
  const int *rnz, *rcol, *cnz, *cidx;
  double *K, *rd, *rhs, *dx;
  const double *lo, *hi, *s_l, *s_u, *z_l, *z_u, *rp_l, *rp_u;
  double *q, *dv;
} qp_ctx;

/* the Newton direction for complementarity right-hand sides rc_l, rc_u */
static void direction(const qp_ctx* c, const double* rc_l, const double* rc_u, double* ds_l,
                      double* ds_u, double* dz_l, double* dz_u) {
  int n = c->n, m = c->m, M = c->M;
  for (int i = 0; i < M; ++i)
    c->q[i] = (rc_l[i] + c->z_l[i] * c->rp_l[i]) / c->s_l[i] -
              (rc_u[i] + c->z_u[i] * c->rp_u[i]) / c->s_u[i];
  mul_Ct(n, m, c->Ar, c->rnz, c->rcol, c->q, c->rhs, 0);
  for (int j = 0; j < n; ++j) c->dx[j] = -c->rd[j] - c->rhs[j];
  chol_solve(n, c->K, c->cnz, c->cidx, c->dx);
  mul_C(n, m, c->Ar, c->rnz, c->rcol, c->dx, c->dv);
  for (int i = 0; i < M; ++i) {
    int has_lo = c->lo[i] > -PTCTRL_QP_INF, has_hi = c->hi[i] < PTCTRL_QP_INF;
    ds_l[i] = has_lo ? c->dv[i] + c->rp_l[i] : 0.0;
    ds_u[i] = has_hi ? -c->dv[i] + c->rp_u[i] : 0.0;
    dz_l[i] = has_lo ? -(rc_l[i] + c->z_l[i] * ds_l[i]) / c->s_l[i] : 0.0;
    dz_u[i] = has_hi ? -(rc_u[i] + c->z_u[i] * ds_u[i]) / c->s_u[i] : 0.0;
  }
}

static double max_step(int M, const double* const val[4], const double* const dval[4]) {
  double alpha = 1.0;
  for (int a = 0; a < 4; ++a)
    for (int i = 0; i < M; ++i)
      if (dval[a][i] < 0.0) {
        double t = -val[a][i] / dval[a][i];
        if (t < alpha) alpha = t;
      }
  return alpha;
}

int ptctrl_qp_solve(int n, int m, const double* H, const double* g, const double* A,
                    const double* lba, const double* uba, const double* lbx,
                    const double* ubx, double* x, double* lam_a, double* lam_x,
                    int* iterations, double* work, int* iwork) {
  int M = m + n;
  double* K = work;
  double* Ar = K + (long)n * n;
  double* rd = Ar + (long)m * n;
  double* rhs = rd + n;
  double* dx = rhs + n;
  double* v = dx + n;
  double *lo = v + M, *hi = lo + M, *s_l = hi + M, *s_u = s_l + M, *z_l = s_u + M;
  double *z_u = z_l + M, *W = z_u + M, *q = W + M, *dv = q + M, *ds_l = dv + M;
  double *ds_u = ds_l + M, *dz_l = ds_u + M, *dz_u = dz_l + M, *as_l = dz_u + M;
  double *as_u = as_l + M, *rp_l = as_u + M;
  double* rp_u = rp_l + M;
  int* rnz = iwork;
  int* rcol = rnz + m;
  int* cnz = rcol + (long)m * n;
  int* cidx = cnz + n;
  /* A compressed by rows (its zeros are structural in the MPC's QP) */
  for (int i = 0; i < m; ++i) {
    int cnt = 0;
    for (int j = 0; j < n; ++j) {
      double a = A[i + (long)j * m];
      if (a != 0.0) {
        Ar[(long)i * n + cnt] = a;
        rcol[(long)i * n + cnt] = j;
        ++cnt;
      }
    }
    rnz[i] = cnt;
  }
  int nc = 0;
  double bmax = 0.0, gmax = 0.0;
  for (int i = 0; i < M; ++i) {
    lo[i] = i < m ? lba[i] : lbx[i - m];
    hi[i] = i < m ? uba[i] : ubx[i - m];
    nc += (lo[i] > -PTCTRL_QP_INF) + (hi[i] < PTCTRL_QP_INF);
    if (lo[i] > -PTCTRL_QP_INF) bmax = fmax(bmax, fabs(lo[i]));
    if (hi[i] < PTCTRL_QP_INF) bmax = fmax(bmax, fabs(hi[i]));
  }
  for (int j = 0; j < n; ++j) gmax = fmax(gmax, fabs(g[j]));
  /* tolerances relative to the data, the dual and complementarity ones to |g| alone:
   * the MPC's QP can be ill-conditioned (smallest curvature 1e-10 of the largest) with
   * a small gradient, where absolute ones leave the solution far off */
  const double g_scale = fmax(gmax, PTCTRL_QP_TOL);
  const double tol_d = PTCTRL_QP_TOL * g_scale, tol_c = PTCTRL_QP_TOL_MU * g_scale;
  const double tol_p = PTCTRL_QP_TOL * (1.0 + bmax);
  for (int j = 0; j < n; ++j) x[j] = 0.0;
  mul_C(n, m, Ar, rnz, rcol, x, v);
  for (int i = 0; i < M; ++i) {
    int has_lo = lo[i] > -PTCTRL_QP_INF, has_hi = hi[i] < PTCTRL_QP_INF;
    s_l[i] = has_lo ? fmax(v[i] - lo[i], 1.0) : 1.0;
    s_u[i] = has_hi ? fmax(hi[i] - v[i], 1.0) : 1.0;
    z_l[i] = has_lo ? 1.0 : 0.0;
    z_u[i] = has_hi ? 1.0 : 0.0;
  }
  qp_ctx c = {n, m, M, H, g, Ar, rnz, rcol, cnz, cidx, K, rd, rhs, dx,
              lo, hi, s_l, s_u, z_l, z_u, rp_l, rp_u, q, dv};
  int converged = 0, it;
  for (it = 0; it <= PTCTRL_QP_MAX_ITER; ++it) {
    mul_C(n, m, Ar, rnz, rcol, x, v);
    for (int i = 0; i < M; ++i) {
      W[i] = z_l[i] - z_u[i];
      q[i] = fabs(W[i]);
    }
    mul_Ct(n, m, Ar, rnz, rcol, W, rd, 0);
    mul_Ct(n, m, Ar, rnz, rcol, q, rhs, 1);
    /* the dual residual's rounding floor: the size of the terms it sums, per entry
     * |H||x| + |C|'|z_l - z_u| + |g| (max|Hx| alone is smaller where they cancel, and
     * left the tolerance below rounding on steps with a tiny gradient) */
    double size_d = 0.0;
    for (int j = 0; j < n; ++j) { /* H is symmetric: row j = column j */
      double hx = 0.0, habs = 0.0;
      const double* Hj = H + (long)j * n;
      for (int k = 0; k < n; ++k) {
        double t = Hj[k] * x[k];
        hx += t;
        habs += fabs(t);
      }
      size_d = fmax(size_d, habs + rhs[j] + fabs(g[j]));
      rd[j] = hx + g[j] - rd[j];
    }
    double mu = 0.0, err_p = 0.0, err_d = 0.0;
    for (int i = 0; i < M; ++i) {
      int has_lo = lo[i] > -PTCTRL_QP_INF, has_hi = hi[i] < PTCTRL_QP_INF;
      rp_l[i] = has_lo ? v[i] - lo[i] - s_l[i] : 0.0;
      rp_u[i] = has_hi ? hi[i] - v[i] - s_u[i] : 0.0;
      mu += s_l[i] * z_l[i] + s_u[i] * z_u[i];
      err_p = fmax(err_p, fmax(fabs(rp_l[i]), fabs(rp_u[i])));
    }
    mu = nc ? mu / nc : 0.0;
    for (int j = 0; j < n; ++j) err_d = fmax(err_d, fabs(rd[j]));
    if (err_d <= fmax(tol_d, PTCTRL_QP_TOL * size_d) && err_p <= tol_p && mu <= tol_c) {
      converged = 1;
      break;
    }
    if (it == PTCTRL_QP_MAX_ITER) break;
    for (int i = 0; i < M; ++i) W[i] = z_l[i] / s_l[i] + z_u[i] / s_u[i];
    /* K = H + A' diag(W_a) A + diag(W_x), lower part */
    for (int j = 0; j < n; ++j)
      for (int i = j; i < n; ++i) K[i + (long)j * n] = H[i + (long)j * n];
    for (int r = 0; r < m; ++r) {
      const double* a = Ar + (long)r * n;
      const int* cl = rcol + (long)r * n;
      for (int kk = 0; kk < rnz[r]; ++kk) {
        double wa = W[r] * a[kk];
        double* Kc = K + (long)cl[kk] * n;
        for (int ii = kk; ii < rnz[r]; ++ii) Kc[cl[ii]] += wa * a[ii];
      }
    }
    for (int j = 0; j < n; ++j) K[j + (long)j * n] += W[m + j];
    if (cholesky(n, K, cnz, cidx)) return -1;
    /* predictor (affine scaling): rc = s z */
    for (int i = 0; i < M; ++i) {
      as_l[i] = s_l[i] * z_l[i];
      as_u[i] = s_u[i] * z_u[i];
    }
    direction(&c, as_l, as_u, ds_l, ds_u, dz_l, dz_u);
    {
      const double* val[4] = {s_l, s_u, z_l, z_u};
      const double* dval[4] = {ds_l, ds_u, dz_l, dz_u};
      double a_aff = max_step(M, val, dval);
      double mu_aff = 0.0;
      for (int i = 0; i < M; ++i)
        mu_aff += (s_l[i] + a_aff * ds_l[i]) * (z_l[i] + a_aff * dz_l[i]) +
                  (s_u[i] + a_aff * ds_u[i]) * (z_u[i] + a_aff * dz_u[i]);
      mu_aff = nc ? mu_aff / nc : 0.0;
      double sigma = mu > 0.0 ? pow(mu_aff / mu, 3) : 0.0;
      /* corrector right-hand sides, then its direction over the affine one */
      for (int i = 0; i < M; ++i) {
        int has_lo = lo[i] > -PTCTRL_QP_INF, has_hi = hi[i] < PTCTRL_QP_INF;
        as_l[i] = has_lo ? s_l[i] * z_l[i] + ds_l[i] * dz_l[i] - sigma * mu : 0.0;
        as_u[i] = has_hi ? s_u[i] * z_u[i] + ds_u[i] * dz_u[i] - sigma * mu : 0.0;
      }
      direction(&c, as_l, as_u, ds_l, ds_u, dz_l, dz_u);
      double alpha = PTCTRL_QP_TAU * max_step(M, val, dval);
      if (alpha > 1.0) alpha = 1.0;
      for (int j = 0; j < n; ++j) x[j] += alpha * dx[j];
      for (int i = 0; i < M; ++i) {
        s_l[i] += alpha * ds_l[i];
        s_u[i] += alpha * ds_u[i];
        z_l[i] += alpha * dz_l[i];
        z_u[i] += alpha * dz_u[i];
      }
    }
  }
  for (int i = 0; i < m; ++i) lam_a[i] = z_u[i] - z_l[i];
  for (int j = 0; j < n; ++j) lam_x[j] = z_u[m + j] - z_l[m + j];
  *iterations = it;
  return converged ? 0 : 1;
}
