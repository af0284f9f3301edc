"""Batched steady states of the torque converter between two torque sources.

The converter's steady characteristic (pump and turbine torque at held pump and turbine
speeds, the one-way clutch choosing the stator mode) belongs with the converter: the
quasi-static powertrain model of the MPC tabulates it from here
(:func:`ptctrl.mpc.quasi_static.converter_map`), and the characteristic and sensitivity
analyses (:mod:`ptctrl.analysis.converter_characteristic`) are built on it.

One CasADi ``map`` call of a Newton rootfinder per stator mode solves every column
(speed ratio, pump speed, parameter vector) at once; closed-form initial guesses, batched
retries seeded from converged neighbours, and the batched coupling-point refinement.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from ptctrl.errors import OperatingPointError
from ptctrl.linearize.operating_point import TrimProblem
from ptctrl.plant.converter.benches import (
    PUMP_TORQUE,
    TURBINE_TORQUE,
    converter_between_torque_sources,
)
from ptctrl.plant.converter.hydrodynamics import forward_branch, reverse_branch

if TYPE_CHECKING:
    from ptctrl.plant.plant import Plant


#: Component name of the converter in the test plant.
CONVERTER = "converter"
PUMP_SPEED = "converter.w_p"
TURBINE_SPEED = "converter.w_t"
STATOR_MODE = "converter.stator"
STATOR_MODES = ("locked", "free")

# signals read from the plant at every solution: short name -> signal path
_SIGNALS = {
    "w_p": PUMP_SPEED,
    "w_t": TURBINE_SPEED,
    "w_s": "converter.w_s",
    "Q": "converter.Q",
    "tau_s": "converter.tau_s",
    "P_loss": "converter.P_loss",
    "tau_p": PUMP_TORQUE,
    "tau_t": TURBINE_TORQUE,
}

_W_REF = 100.0  # rad/s: pump speed at which tolerances are stated (they scale with w_p)
_COUPLING_XTOL = 1e-10  # speed-ratio tolerance of the coupling-point refinement
_COUPLING_MAX_ITER = 60
_NEWTON_ABSTOL = 1e-12


@dataclass(frozen=True, eq=False)
class ModeSolution:
    """Batched steady states of one stator mode.

    Attributes
    ----------
    mode
        ``"locked"`` or ``"free"``.
    converged
        (N,) residual below tolerance, on the flow branch of the speed ratio.
    residual
        (N,) largest absolute steady-state residual (``inf`` where never solved).
    values
        Signals by short name (``w_p, w_t, w_s, Q, tau_s, P_loss, tau_p, tau_t``), (N,).
    admissible_roots
        (N,) number of closed-form flow roots on the branch's side with ``w_s >= 0``
        (free mode; 2 flags a fold: the free steady state is not unique).
    """

    mode: str
    converged: np.ndarray
    residual: np.ndarray
    values: dict[str, np.ndarray]
    admissible_roots: np.ndarray


@dataclass(frozen=True, eq=False)
class SteadyStates:
    """Batched steady states with the stator mode chosen by the one-way clutch.

    Attributes
    ----------
    speed_ratio, w_p
        (N,) speed ratio and pump speed [rad/s] of each column.
    mode
        (N,) ``"locked"``, ``"free"`` or ``""`` (no valid steady state).
    status
        (N,) ``"ok"``, ``"no steady state"`` or ``"not unique"``.
    values
        Signals of the chosen mode by short name, (N,): NaN where ``mode == ""``; where
        the point is ``"not unique"``, the solution on the branch continued from lower
        speed ratios (the largest flow).
    locked, free
        The per-mode solutions.
    """

    speed_ratio: np.ndarray
    w_p: np.ndarray
    mode: np.ndarray
    status: np.ndarray
    values: dict[str, np.ndarray]
    locked: ModeSolution
    free: ModeSolution

    @property
    def ok(self) -> np.ndarray:
        """(N,) True where a unique valid steady state was found."""
        return self.status == "ok"


class ConverterTrimBatch:
    """Batched steady states of the converter between two torque sources.

    Compiles, per stator mode, one CasADi function ``(guess, held, p) -> (w, residual,
    signals)`` around a Newton rootfinder on the plant's
    :class:`~ptctrl.linearize.operating_point.TrimProblem` (``fix = [converter.w_p,
    converter.w_t]``, ``free = [pump_torque.tau, turbine_torque.tau]``) and maps it over
    columns. Instances are cached by :func:`trim_batch`; build one directly to measure the
    one-time set-up.

    Parameters
    ----------
    friction, reverse_angles
        Options of the :class:`~ptctrl.plant.converter.TorqueConverter`.
    max_iter
        Newton iterations per point.

    Attributes
    ----------
    plant
        The assembled plant.
    problems
        The :class:`TrimProblem` of each stator mode.
    batched_calls
        Number of mapped solver calls made so far.
    solved_points
        Number of steady states (columns × modes) solved so far.
    """

    def __init__(
        self, *, friction: str = "deur", reverse_angles: str = "physical", max_iter: int = 50
    ) -> None:
        if int(max_iter) < 1:
            raise OperatingPointError(f"max_iter must be at least 1, not {max_iter}")
        self.plant: Plant = converter_between_torque_sources(
            friction=friction, reverse_angles=reverse_angles
        )
        self.max_iter = int(max_iter)
        self.problems = {
            mode: TrimProblem(
                self.plant,
                modes={STATOR_MODE: mode},
                fix=[PUMP_SPEED, TURBINE_SPEED],
                free=[PUMP_TORQUE, TURBINE_TORQUE],
            )
            for mode in STATOR_MODES
        }
        for problem in self.problems.values():
            held = (*problem.x_fix, *problem.u_fix)
            if held != (PUMP_SPEED, TURBINE_SPEED):  # pragma: no cover - plant invariant
                raise OperatingPointError(f"unexpected held variables {held}")
        self.p_names: tuple[str, ...] = self.problems["locked"].dae.p_names
        self._steady = {mode: self._compose(mode) for mode in STATOR_MODES}
        self._guess_fn, self._fluid_fn = self._closed_form_functions()
        self._maps: dict[tuple[str, int], ca.Function] = {}
        self.batched_calls = 0
        self.solved_points = 0

    # -- set-up ------------------------------------------------------------------------------
    def _compose(self, mode: str) -> ca.Function:
        problem = self.problems[mode]
        dae = problem.dae
        solver = ca.rootfinder(
            f"converter_trim_{mode}",
            "newton",
            problem.residual,
            {
                "error_on_fail": False,
                "abstol": _NEWTON_ABSTOL,
                "abstolStep": 1e-14,
                "max_iter": self.max_iter,
                # diverging Newton runs on hopeless cases are reported by the residual
                "show_eval_warnings": False,
            },
        )
        w0 = ca.MX.sym("w0", problem.w.numel())
        q = ca.MX.sym("q", problem.q.numel())
        p = ca.MX.sym("p", dae.p.numel())
        w = solver(w0, q, p)
        residual = ca.norm_inf(problem.residual(w, q, p))
        x, z, u = problem.unpack(w, q)
        signals = dae.signals(x, z, u, p)
        idx = [dae.signal_names.index(name) for name in _SIGNALS.values()]
        return ca.Function(
            f"converter_steady_{mode}",
            [w0, q, p],
            [w, residual, signals[idx]],
            ["guess", "held", "p"],
            ["w", "residual", "signals"],
        )

    def _closed_form_functions(self) -> tuple[ca.Function, ca.Function]:
        """Quadratic flow-equation coefficients and fluid torques of both branches.

        For held ``w_p, w_t`` and each branch, ``H(Q) = c0 + c1 Q + c2 Q²`` with the stator
        locked (``w_s = 0``) and free (``w_s = a + b Q`` from ``T_s = 0``). Coefficients
        are Taylor coefficients at ``Q = 0`` of the component's own formulas.
        """
        geometry = self.plant.components[CONVERTER].geometry()  # type: ignore[attr-defined]
        p = self.problems["locked"].dae.p
        w_p, w_t, w_s, Q = (ca.SX.sym(n) for n in ("w_p", "w_t", "w_s", "Q"))
        zero = ca.SX(0.0)

        def taylor(expr: ca.SX) -> list[ca.SX]:
            d1 = ca.jacobian(expr, Q)
            d2 = ca.jacobian(d1, Q)
            return [ca.substitute(e, Q, zero) for e in (expr, d1, 0.5 * d2)]

        guess_out: list[ca.SX] = []
        fluid_out: list[ca.SX] = []
        for branch in (forward_branch, reverse_branch):
            fb = branch(geometry, w_p, w_t, w_s, Q)
            guess_out += taylor(ca.substitute(fb.H, w_s, zero))
            # T_s = Q·(m0 + m1 w_s + n Q): the free stator's speed is affine in Q
            dTs = ca.jacobian(fb.T_s, Q)
            m0 = ca.substitute(ca.substitute(dTs, Q, zero), w_s, zero)
            m1 = ca.substitute(ca.jacobian(dTs, w_s), Q, zero)
            n = 0.5 * ca.substitute(ca.jacobian(dTs, Q), Q, zero)
            a, b = -m0 / m1, -n / m1
            guess_out += taylor(ca.substitute(fb.H, w_s, a + b * Q))
            guess_out += [a, b]
            fluid_out += [fb.T_p, fb.T_t]
        guess = ca.Function("converter_flow_quadratic", [w_p, w_t, p], guess_out)
        fluid = ca.Function("converter_fluid_torques", [w_p, w_t, w_s, Q, p], fluid_out)
        return guess, fluid

    def _mapped(self, key: str, fn: ca.Function, n: int) -> ca.Function:
        if (key, n) not in self._maps:
            self._maps[(key, n)] = fn.map(n)
        return self._maps[(key, n)]

    # -- parameters --------------------------------------------------------------------------
    def parameter_vector(self, params: Mapping[str, float] | None = None) -> np.ndarray:
        """The plant's parameter vector; :class:`ParameterError` naming a bad parameter."""
        return self.plant.parameter_vector(params)

    def converter_values(self, p: np.ndarray) -> dict[str, float]:
        """The converter's entries of a parameter vector ``p``, by path [SI]."""
        prefix = f"{CONVERTER}."
        return {n: float(v) for n, v in zip(self.p_names, p, strict=True) if n.startswith(prefix)}

    # -- closed-form guess -------------------------------------------------------------------
    def closed_form_guess(
        self, mode: str, speed_ratio: np.ndarray, w_p: np.ndarray, p: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Initial guesses for the unknowns of ``mode`` at each column.

        Parameters
        ----------
        mode
            ``"locked"`` or ``"free"``.
        speed_ratio, w_p
            (N,) speed ratios and pump speeds [rad/s].
        p
            (n_p, N) parameter vectors.

        Returns
        -------
        (guess, admissible)
            (n_unknown, N) guesses in :attr:`TrimProblem.unknown_names` order (NaN where
            the branch's quadratic has no root of the right sign) and (N,) the number of
            roots of the right sign with ``w_s >= 0``.
        """
        n = speed_ratio.size
        w_t = speed_ratio * w_p
        out = [
            np.asarray(c).ravel()
            for c in self._mapped("guess", self._guess_fn, n)(w_p[None, :], w_t[None, :], p)
        ]
        forward = speed_ratio < 1.0
        offset = 0 if mode == "locked" else 3
        c0, c1, c2 = (np.where(forward, out[offset + k], out[8 + offset + k]) for k in range(3))
        a = np.where(forward, out[6], out[14])
        b = np.where(forward, out[7], out[15])
        side = np.where(forward, 1.0, -1.0)
        with np.errstate(all="ignore"):
            disc = c1**2 - 4.0 * c2 * c0
            sq = np.sqrt(np.where(disc >= 0.0, disc, np.nan))
            quad = np.abs(c2) > 1e-300
            r1 = np.where(quad, (-c1 - sq) / (2.0 * c2), -c0 / c1)
            r2 = np.where(quad, (-c1 + sq) / (2.0 * c2), np.nan)
            roots = np.vstack([r1, r2])
            on_side = np.isfinite(roots) & (side * roots > 0.0)
            if mode == "free":
                stator_ok = a + b * roots >= 0.0
            else:
                stator_ok = np.ones_like(on_side)
            admissible = np.sum(on_side & stator_ok, axis=0)
            score = np.where(on_side, side * roots, -np.inf)
            pick = np.argmax(score, axis=0)
            Q = np.where(np.any(on_side, axis=0), roots[pick, np.arange(n)], np.nan)
            w_s = np.zeros(n) if mode == "locked" else a + b * Q
            fluid = [
                np.asarray(c).ravel()
                for c in self._mapped("fluid", self._fluid_fn, n)(
                    w_p[None, :],
                    w_t[None, :],
                    np.nan_to_num(w_s)[None, :],
                    np.nan_to_num(Q)[None, :],
                    p,
                )
            ]
        T_p = np.where(forward, fluid[0], fluid[2])
        T_t = np.where(forward, fluid[1], fluid[3])
        known = {"converter.Q": Q, "converter.w_s": w_s, PUMP_TORQUE: T_p, TURBINE_TORQUE: T_t}
        names = self.problems[mode].unknown_names
        guess = np.vstack([np.where(np.isfinite(Q), known[name], np.nan) for name in names])
        return guess, admissible

    # -- solving -----------------------------------------------------------------------------
    def _run(
        self, mode: str, guess: np.ndarray, held: np.ndarray, p: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = held.shape[1]
        w, res, sig = self._mapped(mode, self._steady[mode], n)(guess, held, p)
        self.batched_calls += 1
        self.solved_points += n
        return np.array(w), np.array(res).ravel(), np.array(sig)

    def solve_mode(
        self,
        mode: str,
        speed_ratio: np.ndarray,
        w_p: np.ndarray,
        p: np.ndarray,
        *,
        group: np.ndarray | None = None,
        tol: float = 1e-9,
        retries: int = 2,
    ) -> ModeSolution:
        """Steady states of one stator mode at every column, batched.

        Parameters
        ----------
        mode
            ``"locked"`` or ``"free"``.
        speed_ratio, w_p
            (N,) speed ratios and pump speeds [rad/s].
        p
            (n_p, N) parameter vectors.
        group
            (N,) case label of each column; retries seed only from converged columns of
            the same case (default: one case).
        tol
            Largest admissible absolute residual at ``w_p = 100 rad/s``; scaled by
            ``(w_p/100)²`` (the model is homogeneous of degree two).
        retries
            Extra batched passes for non-converged columns, seeded from converged
            neighbours (nearest speed ratio on the same flow branch, scaled to the pump
            speed: ``Q, w_s ∝ w_p``, ``τ ∝ w_p²``).

        Returns
        -------
        ModeSolution
        """
        problem = self.problems[mode]
        n = speed_ratio.size
        group = np.zeros(n, dtype=int) if group is None else np.asarray(group)
        held = np.vstack([w_p, speed_ratio * w_p])
        side = np.where(speed_ratio < 1.0, 1.0, -1.0)
        tol_col = tol * np.maximum(1.0, (w_p / _W_REF) ** 2)
        guess, admissible = self.closed_form_guess(mode, speed_ratio, w_p, p)
        n_unknown = len(problem.unknown_names)
        w = np.full((n_unknown, n), np.nan)
        residual = np.full(n, np.inf)
        signals = np.full((len(_SIGNALS), n), np.nan)
        q_row = list(_SIGNALS).index("Q")
        converged = np.zeros(n, dtype=bool)

        def attempt(cols: np.ndarray, seeds: np.ndarray) -> None:
            if cols.size == 0:
                return
            w_new, res_new, sig_new = self._run(mode, seeds, held[:, cols], p[:, cols])
            ok = (
                np.isfinite(res_new)
                & (res_new <= tol_col[cols])
                & (side[cols] * sig_new[q_row] > 0.0)
                & np.all(np.isfinite(sig_new), axis=0)
            )
            better = ok | (res_new < residual[cols])
            take = cols[better]
            w[:, take] = w_new[:, better]
            residual[take] = res_new[better]
            signals[:, take] = sig_new[:, better]
            converged[cols[ok]] = True

        first = np.flatnonzero(np.all(np.isfinite(guess), axis=0))
        attempt(first, guess[:, first])
        exponents = np.array(
            [
                2.0 if name in (PUMP_TORQUE, TURBINE_TORQUE) else 1.0
                for name in problem.unknown_names
            ]
        )
        for _ in range(max(0, int(retries))):
            todo = np.flatnonzero(~converged)
            if todo.size == 0:
                break
            cols, seeds = [], []
            for j in todo:
                donors = np.flatnonzero(converged & (group == group[j]) & (side == side[j]))
                if donors.size == 0:
                    continue
                k = donors[np.argmin(np.abs(speed_ratio[donors] - speed_ratio[j]))]
                cols.append(j)
                seeds.append(w[:, k] * (w_p[j] / w_p[k]) ** exponents)
            if not cols:
                break
            attempt(np.array(cols), np.array(seeds).T)
        values = {name: signals[i] for i, name in enumerate(_SIGNALS)}
        return ModeSolution(mode, converged, residual, values, admissible)

    def solve(
        self,
        speed_ratio: np.ndarray,
        w_p: np.ndarray,
        p: np.ndarray,
        *,
        group: np.ndarray | None = None,
        tol: float = 1e-9,
        retries: int = 2,
    ) -> SteadyStates:
        """Steady states of both modes and the one-way clutch's choice, batched.

        The locked solution is valid where its reaction ``tau_s >= 0``, the free one where
        ``w_s >= 0``. Where both are valid and differ, or the free mode has two admissible
        flow roots, the point is ``"not unique"``. Arguments as in :meth:`solve_mode`.
        """
        speed_ratio = np.asarray(speed_ratio, dtype=float)
        w_p = np.broadcast_to(np.asarray(w_p, dtype=float), speed_ratio.shape).copy()
        locked = self.solve_mode(
            "locked", speed_ratio, w_p, p, group=group, tol=tol, retries=retries
        )
        free = self.solve_mode("free", speed_ratio, w_p, p, group=group, tol=tol, retries=retries)
        tau_scale = 1e-9 * np.maximum(1.0, (w_p / _W_REF) ** 2)
        speed_scale = 1e-9 * np.maximum(1.0, w_p / _W_REF)
        with np.errstate(invalid="ignore"):
            locked_ok = locked.converged & (locked.values["tau_s"] >= -tau_scale)
            free_ok = free.converged & (free.values["w_s"] >= -speed_scale)
            differ = np.abs(locked.values["Q"] - free.values["Q"]) > 1e-6 * np.abs(
                locked.values["Q"]
            )
        ambiguous = (locked_ok & free_ok & differ) | (
            free_ok & ~locked_ok & (free.admissible_roots > 1)
        )
        mode = np.where(locked_ok, "locked", np.where(free_ok, "free", ""))
        status = np.where(mode == "", "no steady state", "ok")
        status = np.where(ambiguous, "not unique", status)
        chosen = {
            name: np.where(
                mode != "",
                np.where(mode == "locked", locked.values[name], free.values[name]),
                np.nan,
            )
            for name in _SIGNALS
        }
        return SteadyStates(speed_ratio, w_p, mode, status, chosen, locked, free)

    def coupling_points(
        self,
        lower: np.ndarray,
        upper: np.ndarray,
        f_lower: np.ndarray,
        f_upper: np.ndarray,
        w_p: np.ndarray,
        p: np.ndarray,
        *,
        tol: float = 1e-9,
    ) -> np.ndarray:
        """Speed ratios where the locked stator's reaction crosses zero, batched.

        Illinois (modified regula falsi) iterations on brackets ``[lower, upper]`` with
        ``f_lower >= 0 > f_upper`` (the locked ``tau_s``); every iteration is one batched
        locked-mode solve of all unfinished cases.

        Parameters
        ----------
        lower, upper, f_lower, f_upper
            (M,) brackets and the locked ``tau_s`` [N·m] at their ends.
        w_p
            (M,) pump speeds [rad/s].
        p
            (n_p, M) parameter vectors.
        tol
            Residual tolerance of the trims (see :meth:`solve_mode`).

        Returns
        -------
        numpy.ndarray
            (M,) coupling speed ratios, to ``1e-10`` in SR (NaN where a trim failed).
        """
        a, b = np.array(lower, dtype=float), np.array(upper, dtype=float)
        fa, fb = np.array(f_lower, dtype=float), np.array(f_upper, dtype=float)
        result = np.full(a.size, np.nan)
        active = np.isfinite(a) & np.isfinite(b) & np.isfinite(fa) & np.isfinite(fb)
        for _ in range(_COUPLING_MAX_ITER):
            idx = np.flatnonzero(active)
            if idx.size == 0:
                break
            with np.errstate(all="ignore"):
                x = (a[idx] * fb[idx] - b[idx] * fa[idx]) / (fb[idx] - fa[idx])
            lo, hi = np.minimum(a[idx], b[idx]), np.maximum(a[idx], b[idx])
            inside = np.isfinite(x) & (x > lo) & (x < hi)
            x = np.where(inside, x, 0.5 * (lo + hi))
            sol = self.solve_mode("locked", x, w_p[idx], p[:, idx], tol=tol, retries=0)
            fx = sol.values["tau_s"]
            failed = ~sol.converged
            result[idx[failed]] = np.nan
            active[idx[failed]] = False
            good = ~failed
            i, x, fx = idx[good], x[good], fx[good]
            flip = fx * fb[i] < 0.0  # the root lies between the newest two points
            a[i] = np.where(flip, b[i], a[i])
            fa[i] = np.where(flip, fb[i], 0.5 * fa[i])
            b[i], fb[i] = x, fx
            done = (np.abs(b[i] - a[i]) < _COUPLING_XTOL) | (fx == 0.0)
            result[i[done]] = x[done]
            active[i[done]] = False
        return result


@functools.lru_cache(maxsize=8)
def _cached_trim_batch(friction: str, reverse_angles: str, max_iter: int) -> ConverterTrimBatch:
    return ConverterTrimBatch(friction=friction, reverse_angles=reverse_angles, max_iter=max_iter)


def trim_batch(
    friction: str = "deur", reverse_angles: str = "physical", max_iter: int = 50
) -> ConverterTrimBatch:
    """The shared :class:`ConverterTrimBatch` for these options (set up once per process)."""
    return _cached_trim_batch(str(friction), str(reverse_angles), int(max_iter))


def clear_trim_cache() -> None:
    """Forget the shared :class:`ConverterTrimBatch` instances (the next call sets up anew)."""
    _cached_trim_batch.cache_clear()
