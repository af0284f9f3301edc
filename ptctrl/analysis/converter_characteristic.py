"""Steady-state characteristic and parameter sensitivity of the torque converter.

Everything here is computed from the *assembled plant*
(:func:`~ptctrl.plant.converter.benches.converter_between_torque_sources`): for each speed
ratio ``SR = w_t/w_p`` the pump and turbine speeds are held and the shaft torques
``pump_torque.tau`` and ``turbine_torque.tau`` are trimmed
(:class:`~ptctrl.linearize.operating_point.TrimProblem`), once with the stator locked and
once with it free. The one-way clutch then chooses: the locked solution holds if its
clutch reaction ``converter.tau_s >= 0``, otherwise the free one must have
``converter.w_s >= 0`` (thesis §3.1, eq. 3.5, with the clutch's ``w_s >= 0``).

All points of a study are solved together: one batched CasADi ``map`` call of a Newton
rootfinder per stator mode, with per-column parameter vectors, so a sensitivity study of
6 parameters × 6 levels × ~100 speed ratios costs two calls (plus small batched retries
and the coupling-point refinement).

Initial guesses are closed form. At held speeds the flow equation of each flow branch
(:func:`~ptctrl.plant.converter.hydrodynamics.forward_branch`,
:func:`~ptctrl.plant.converter.hydrodynamics.reverse_branch`) is a quadratic in ``Q``
(with the free stator's zero-torque speed, which is affine in ``Q``, substituted), whose
coefficients are taken symbolically from those functions; the root on the side of the
flow direction gives ``Q``, ``w_s`` and the torques. The guesses scale with ``w_p`` like
the model does (``Q ∝ w_p``, ``τ ∝ w_p²``). Points that still do not converge are seeded
from converged neighbours of the same case (scaled to their pump speed) in a second
batched pass.

Definitions (SI): torque ratio ``TR = −τ_t/τ_p``; capacity factor
``K = w_p/√|τ_p|`` [rad/s/√(N·m)] (``|τ_p|`` so that it is defined in overrun, where
``τ_p < 0``); efficiency = output/input power, i.e. ``η = TR·SR`` in drive (``SR < 1``)
and ``η = 1/(TR·SR)`` in overrun (``SR > 1``, the turbine drives the pump).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from ptctrl.errors import OperatingPointError, ParameterError
from ptctrl.linearize.operating_point import TrimProblem
from ptctrl.plant.converter.benches import (
    PUMP_TORQUE,
    TURBINE_TORQUE,
    converter_between_torque_sources,
)
from ptctrl.plant.converter.hydrodynamics import forward_branch, reverse_branch

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from ptctrl.plant.plant import Plant

__all__ = [
    "DEFAULT_FORWARD_SPEED_RATIOS",
    "DEFAULT_REVERSE_SPEED_RATIOS",
    "SENSITIVITY_LEVELS",
    "SENSITIVITY_PARAMETERS",
    "UNSOLVABLE_BAND",
    "ConverterCharacteristic",
    "ConverterTrimBatch",
    "ModeSolution",
    "SensitivityResult",
    "SteadyStates",
    "clear_trim_cache",
    "converter_characteristic",
    "converter_sensitivity",
    "trim_batch",
]

#: Component name of the converter in the test plant.
CONVERTER = "converter"
PUMP_SPEED = "converter.w_p"
TURBINE_SPEED = "converter.w_t"
STATOR_MODE = "converter.stator"
STATOR_MODES = ("locked", "free")

#: Speed ratios where the free-stator steady state is not unique (fold of the flow
#: equation and a band of zero-flow equilibria around SR = 1, Table 3.1 converter): no
#: characteristic point is computed there.
UNSOLVABLE_BAND = (0.975, 1.02)

#: Default drive-range speed ratios (96 points, 0..0.95).
DEFAULT_FORWARD_SPEED_RATIOS = np.round(np.linspace(0.0, 0.95, 96), 12)
#: Default overrun (reverse-flow) speed ratios (30 points, 1.05..2.5).
DEFAULT_REVERSE_SPEED_RATIOS = np.round(np.linspace(1.05, 2.5, 30), 12)

#: Parameters and relative levels of the thesis's sensitivity study (§3.2).
SENSITIVITY_PARAMETERS = ("A", "r_p", "r_t", "r_s", "alpha_t", "alpha_s")
SENSITIVITY_LEVELS = (-0.5, -0.2, -0.1, 0.1, 0.2, 0.5)

#: Labels of the sensitivity parameters for plots.
PARAMETER_LABELS = {
    "A": "flow area A",
    "r_p": "pump radius r_p",
    "r_t": "turbine radius r_t",
    "r_s": "stator radius r_s",
    "alpha_t": "turbine exit angle α_t",
    "alpha_s": "stator exit angle α_s",
}

#: Thesis figure numbers (efficiency, capacity factor) of each sensitivity parameter.
THESIS_FIGURES = {
    "A": (13, 14),
    "r_p": (15, 16),
    "r_t": (17, 18),
    "r_s": (19, 20),
    "alpha_t": (21, 22),
    "alpha_s": (23, 24),
}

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


# -- batched steady states ------------------------------------------------------------------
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


# -- derived quantities ----------------------------------------------------------------------
def _derived(values: Mapping[str, np.ndarray], speed_ratio: np.ndarray) -> dict[str, np.ndarray]:
    """Torque ratio, capacity factor and efficiency from the signals (NaN-safe)."""
    tau_p, tau_t, w_p = values["tau_p"], values["tau_t"], values["w_p"]
    with np.errstate(all="ignore"):
        tr = -tau_t / tau_p
        k = w_p / np.sqrt(np.abs(tau_p))
        eta = np.where(speed_ratio < 1.0, tr * speed_ratio, 1.0 / (tr * speed_ratio))
    return {"torque_ratio": tr, "capacity_factor": k, "efficiency": eta}


def _check_speed_ratios(speed_ratios: Sequence[float] | np.ndarray) -> np.ndarray:
    sr = np.atleast_1d(np.asarray(speed_ratios, dtype=float))
    if sr.ndim != 1 or sr.size == 0:
        raise OperatingPointError("speed_ratios must be a non-empty 1-D sequence")
    bad = sr[~np.isfinite(sr)]
    if bad.size:
        raise OperatingPointError(f"speed ratios must be finite, not {bad.tolist()}")
    negative = sr[sr < 0.0]
    if negative.size:
        raise OperatingPointError(
            f"speed ratio(s) {_fmt_list(negative)} below 0: the characteristic is defined for "
            "SR = w_t/w_p >= 0 (turbine not driven backwards)"
        )
    lo, hi = UNSOLVABLE_BAND
    band = sr[(sr >= lo) & (sr <= hi)]
    if band.size:
        raise OperatingPointError(
            f"speed ratio(s) {_fmt_list(band)} in the band {lo}..{hi} around SR = 1, where the "
            "free-stator steady state is not unique (fold and zero-flow equilibria): not "
            "solvable; use SR < 0.975 or SR > 1.02"
        )
    return sr


def _check_pump_speed(w_p: float) -> float:
    w = float(w_p)
    if not math.isfinite(w) or w <= 0.0:
        raise OperatingPointError(f"pump speed w_p must be a positive number [rad/s], not {w_p!r}")
    return w


def _fmt_list(values: np.ndarray, limit: int = 10) -> str:
    """``0.1, 0.2`` or, for many values, ``0, 0.01, ..., 2.5 (126 values)``."""
    v = np.atleast_1d(values)
    if v.size <= limit:
        return ", ".join(f"{x:.6g}" for x in v)
    head = ", ".join(f"{x:.6g}" for x in v[: limit - 2])
    return f"{head}, ..., {v[-1]:.6g} ({v.size} values)"


def _json_float(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _brackets(
    sr: np.ndarray, tau_s: np.ndarray, converged: np.ndarray
) -> tuple[float, float, float, float]:
    """First sign change ``tau_s >= 0 -> < 0`` of the locked reaction along increasing SR."""
    keep = converged & (sr < 1.0) & np.isfinite(tau_s)
    order = np.argsort(sr[keep], kind="stable")
    s, f = sr[keep][order], tau_s[keep][order]
    for i in range(s.size - 1):
        if f[i] >= 0.0 > f[i + 1]:
            return s[i], s[i + 1], f[i], f[i + 1]
    return (math.nan,) * 4


# -- the characteristic ---------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ConverterCharacteristic:
    """Steady-state characteristic of the converter at a fixed pump speed.

    Arrays have one entry per speed ratio (SI units throughout).

    Attributes
    ----------
    speed_ratio
        ``SR = w_t/w_p`` [-].
    pump_speed, turbine_speed
        ``w_p``, ``w_t`` [rad/s].
    torque_ratio
        ``TR = −τ_t/τ_p`` [-].
    capacity_factor
        ``K = w_p/√|τ_p|`` [rad/s/√(N·m)].
    efficiency
        Output/input power [-]: ``TR·SR`` for ``SR < 1``, ``1/(TR·SR)`` for ``SR > 1``.
    pump_torque, turbine_torque
        Shaft torques ``τ_p``, ``τ_t`` acting on the converter [N·m].
    stator_torque
        One-way clutch reaction ``τ_s`` on the stator [N·m] (0 when free).
    stator_speed
        ``w_s`` [rad/s] (0 when locked).
    flow
        Volumetric flow ``Q`` [m³/s] (< 0 in reverse flow).
    loss_power
        Power dissipated in the fluid, signal ``converter.P_loss`` [W].
    stator_mode
        ``"locked"`` or ``"free"``.
    coupling_point
        Speed ratio where the locked stator's reaction crosses zero (NaN if not below
        SR 0.975).
    stall_torque_ratio, stall_capacity_factor
        TR and K at SR = 0.
    peak_efficiency, peak_efficiency_speed_ratio
        Largest drive-range (SR < 1) efficiency of the grid and where it occurs.
    w_p
        Pump speed of the characteristic [rad/s].
    parameters
        Converter parameter values used, by path [SI].
    """

    speed_ratio: np.ndarray
    pump_speed: np.ndarray
    turbine_speed: np.ndarray
    torque_ratio: np.ndarray
    capacity_factor: np.ndarray
    efficiency: np.ndarray
    pump_torque: np.ndarray
    turbine_torque: np.ndarray
    stator_torque: np.ndarray
    stator_speed: np.ndarray
    flow: np.ndarray
    loss_power: np.ndarray
    stator_mode: np.ndarray
    coupling_point: float
    stall_torque_ratio: float
    stall_capacity_factor: float
    peak_efficiency: float
    peak_efficiency_speed_ratio: float
    w_p: float
    parameters: dict[str, float] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return int(self.speed_ratio.size)

    @property
    def reverse(self) -> np.ndarray:
        """(N,) True at overrun (reverse-flow) points, ``SR > 1``."""
        return self.speed_ratio > 1.0

    def to_dataframe(self) -> pd.DataFrame:
        """One row per speed ratio; columns named as the attributes (SI)."""
        import pandas as pd

        columns = (
            "speed_ratio",
            "torque_ratio",
            "capacity_factor",
            "efficiency",
            "pump_speed",
            "turbine_speed",
            "pump_torque",
            "turbine_torque",
            "stator_torque",
            "stator_speed",
            "flow",
            "loss_power",
            "stator_mode",
        )
        return pd.DataFrame({name: getattr(self, name) for name in columns})

    def to_json_dict(self) -> dict[str, Any]:
        """The characteristic as JSON-ready data (SI; NaN as ``null``)::

        {"speed_ratio": [...], "torque_ratio": [...], "capacity_factor": [...],
         "efficiency": [...], "stator_mode": [...], "coupling_point": x,
         "stall_torque_ratio": x, "stall_capacity_factor": x}
        """
        return {
            "speed_ratio": [_json_float(v) for v in self.speed_ratio],
            "torque_ratio": [_json_float(v) for v in self.torque_ratio],
            "capacity_factor": [_json_float(v) for v in self.capacity_factor],
            "efficiency": [_json_float(v) for v in self.efficiency],
            "stator_mode": [str(m) for m in self.stator_mode],
            "coupling_point": _json_float(self.coupling_point),
            "stall_torque_ratio": _json_float(self.stall_torque_ratio),
            "stall_capacity_factor": _json_float(self.stall_capacity_factor),
        }

    def summary(self) -> dict[str, float | None]:
        """Key figures: stall TR and K, coupling point, peak efficiency and where."""
        return {
            "w_p": self.w_p,
            "stall_torque_ratio": _json_float(self.stall_torque_ratio),
            "stall_capacity_factor": _json_float(self.stall_capacity_factor),
            "coupling_point": _json_float(self.coupling_point),
            "peak_efficiency": _json_float(self.peak_efficiency),
            "peak_efficiency_speed_ratio": _json_float(self.peak_efficiency_speed_ratio),
        }

    def plot(self) -> Figure:
        """Torque ratio, capacity factor, efficiency and stator state vs speed ratio.

        Thesis Figs. 3.4 (TR) and 3.5 (K), plus efficiency and Fig. 3.3's stator torque and
        speed. Drive points are drawn by stator mode, overrun points separately; the
        coupling point is marked. Uses the stored arrays only.
        """
        from matplotlib.figure import Figure

        fig = Figure(figsize=(10.0, 7.5), layout="constrained")
        axes = fig.subplots(2, 2, sharex=True)
        sr = self.speed_ratio
        drive = sr < 1.0
        panels = (
            (axes[0, 0], self.torque_ratio, "torque ratio TR = −τ_t/τ_p [-]"),
            (axes[0, 1], self.capacity_factor, "capacity factor K = w_p/√|τ_p| [rad/s/√(N·m)]"),
            (axes[1, 0], self.efficiency, "efficiency η [-]"),
        )
        styles = {"locked": ("C0", "stator locked"), "free": ("C1", "stator free")}
        for ax, y, label in panels:
            for segment in (drive, ~drive):
                if np.any(segment):
                    ax.plot(sr[segment], y[segment], color="0.6", lw=1.0, zorder=1)
            for mode, (color, name) in styles.items():
                sel = self.stator_mode == mode
                ax.plot(sr[sel & drive], y[sel & drive], ".", color=color, ms=4, label=name)
                if np.any(sel & ~drive):
                    ax.plot(
                        sr[sel & ~drive],
                        y[sel & ~drive],
                        "x",
                        color=color,
                        ms=4,
                        label=f"{name}, reverse flow",
                    )
            if math.isfinite(self.coupling_point):
                ax.axvline(self.coupling_point, color="k", ls=":", lw=1.0, label="coupling point")
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        axes[0, 0].legend(fontsize=8)
        ax = axes[1, 1]
        ax.plot(sr, self.stator_torque, ".-", color="C2", ms=3, label="stator torque τ_s [N·m]")
        ax.plot(sr, self.stator_speed, ".-", color="C3", ms=3, label="stator speed w_s [rad/s]")
        if math.isfinite(self.coupling_point):
            ax.axvline(self.coupling_point, color="k", ls=":", lw=1.0)
        ax.set_ylabel("stator")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        for ax in axes[1]:
            ax.set_xlabel("speed ratio SR = w_t/w_p [-]")
        cp = f"{self.coupling_point:.4f}" if math.isfinite(self.coupling_point) else "none"
        fig.suptitle(
            f"Converter characteristic at w_p = {self.w_p:g} rad/s: stall TR "
            f"{self.stall_torque_ratio:.3f}, stall K {self.stall_capacity_factor:.2f}, "
            f"coupling point SR {cp}, peak η {self.peak_efficiency:.3f}"
        )
        return fig


def _characteristic_from(
    states: SteadyStates,
    cols: np.ndarray,
    *,
    coupling_point: float,
    stall: Mapping[str, float],
    w_p: float,
    parameters: Mapping[str, float],
) -> ConverterCharacteristic:
    v = {name: arr[cols] for name, arr in states.values.items()}
    sr = states.speed_ratio[cols]
    d = _derived(v, sr)
    drive = np.flatnonzero((sr < 1.0) & np.isfinite(d["efficiency"]))
    if drive.size:
        i = drive[np.argmax(d["efficiency"][drive])]
        peak, peak_sr = float(d["efficiency"][i]), float(sr[i])
    else:
        peak = peak_sr = math.nan
    return ConverterCharacteristic(
        speed_ratio=sr,
        pump_speed=v["w_p"],
        turbine_speed=v["w_t"],
        torque_ratio=d["torque_ratio"],
        capacity_factor=d["capacity_factor"],
        efficiency=d["efficiency"],
        pump_torque=v["tau_p"],
        turbine_torque=v["tau_t"],
        stator_torque=v["tau_s"],
        stator_speed=v["w_s"],
        flow=v["Q"],
        loss_power=v["P_loss"],
        stator_mode=states.mode[cols].astype(str),
        coupling_point=float(coupling_point),
        stall_torque_ratio=float(stall["torque_ratio"]),
        stall_capacity_factor=float(stall["capacity_factor"]),
        peak_efficiency=peak,
        peak_efficiency_speed_ratio=peak_sr,
        w_p=float(w_p),
        parameters=dict(parameters),
    )


def _converter_values(batch: ConverterTrimBatch, p: np.ndarray) -> dict[str, float]:
    prefix = f"{CONVERTER}."
    return {n: float(v) for n, v in zip(batch.p_names, p, strict=True) if n.startswith(prefix)}


def converter_characteristic(
    params: Mapping[str, float] | None = None,
    speed_ratios: Sequence[float] | np.ndarray | None = None,
    *,
    w_p: float = 200.0,
    friction: str = "deur",
    reverse_angles: str = "physical",
    tol: float = 1e-9,
    max_iter: int = 50,
    retries: int = 2,
) -> ConverterCharacteristic:
    """Steady-state characteristic of the torque converter from the assembled plant.

    Parameters
    ----------
    params
        Parameter values by path (``{"converter.A": 0.0105}``, a
        :class:`~ptctrl.plant.parameters.ParameterSet`); defaults (Table 3.1) for the rest.
    speed_ratios
        Speed ratios ``w_t/w_p`` [-]; default :data:`DEFAULT_FORWARD_SPEED_RATIOS`
        (0..0.95) followed by :data:`DEFAULT_REVERSE_SPEED_RATIOS` (1.05..2.5).
    w_p
        Pump speed [rad/s] held at every point.
    friction, reverse_angles
        :class:`~ptctrl.plant.converter.TorqueConverter` options.
    tol
        Residual tolerance at ``w_p = 100 rad/s`` (scaled by ``(w_p/100)²``).
    max_iter
        Newton iterations per point.
    retries
        Batched retry passes seeded from converged neighbours.

    Returns
    -------
    ConverterCharacteristic

    Raises
    ------
    ParameterError
        A parameter that is unknown or out of its bounds (negative area, radius, inertia),
        named in the message.
    OperatingPointError
        A speed ratio below 0 or in :data:`UNSOLVABLE_BAND`, or points (named by their
        speed ratio) without a unique steady state after the retries.

    Examples
    --------
    >>> ch = converter_characteristic()
    >>> round(ch.stall_torque_ratio, 3), round(ch.coupling_point, 4)
    (2.021, 0.9091)
    """
    w_p = _check_pump_speed(w_p)
    if speed_ratios is None:
        speed_ratios = np.concatenate([DEFAULT_FORWARD_SPEED_RATIOS, DEFAULT_REVERSE_SPEED_RATIOS])
    sr = _check_speed_ratios(speed_ratios)
    batch = trim_batch(friction, reverse_angles, max_iter)
    p = batch.parameter_vector(params)
    # hidden columns: stall and the top of the drive range (brackets the coupling point)
    extra = np.array([0.0, UNSOLVABLE_BAND[0] - 1e-3])
    all_sr = np.concatenate([sr, extra])
    P = np.repeat(p[:, None], all_sr.size, axis=1)
    states = batch.solve(all_sr, np.full(all_sr.size, w_p), P, tol=tol, retries=retries)
    user = np.arange(sr.size)
    failed = user[~states.ok[user]]
    if failed.size:
        reasons = sorted({str(s) for s in states.status[failed]})
        raise OperatingPointError(
            f"no steady state at speed ratio(s) {_fmt_list(sr[failed])} "
            f"({', '.join(reasons)}; w_p = {w_p:g} rad/s, after {retries} retries)"
        )
    stall_col = sr.size
    if not states.ok[stall_col]:
        raise OperatingPointError(
            f"no steady state at stall (speed ratio 0, w_p = {w_p:g} rad/s): "
            f"{states.status[stall_col]}"
        )
    stall = {
        k: float(v[0])
        for k, v in _derived(
            {n: a[[stall_col]] for n, a in states.values.items()}, np.zeros(1)
        ).items()
    }
    lo, hi, f_lo, f_hi = _brackets(all_sr, states.locked.values["tau_s"], states.locked.converged)
    coupling = batch.coupling_points(
        np.array([lo]),
        np.array([hi]),
        np.array([f_lo]),
        np.array([f_hi]),
        np.array([w_p]),
        p[:, None],
        tol=tol,
    )[0]
    return _characteristic_from(
        states,
        user,
        coupling_point=coupling,
        stall=stall,
        w_p=w_p,
        parameters=_converter_values(batch, p),
    )


# -- sensitivity -----------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SensitivityResult:
    """Converter characteristics with one parameter scaled at a time (thesis §3.2).

    Arrays are indexed ``[parameter, level]`` or ``[parameter, level, speed ratio]``.

    Attributes
    ----------
    parameters
        Parameter names (``"r_p"``; path ``converter.r_p``).
    levels
        Relative changes: the case value is ``nominal · (1 + level)``.
    speed_ratio
        (n_sr,) drive-range speed ratios [-].
    values
        (n_par, n_lev) perturbed parameter values [SI].
    nominal_values
        (n_par,) nominal parameter values [SI].
    efficiency, capacity_factor, torque_ratio
        (n_par, n_lev, n_sr); NaN where the case has no steady state. Where the free
        stator's steady state is not unique (a fold of the flow equation, which some
        geometries move below SR 0.95) the larger-flow branch, continued from lower speed
        ratios, is given and :attr:`notes` says so.
    stator_mode
        (n_par, n_lev, n_sr) ``"locked"``, ``"free"`` or ``""``.
    coupling_point, stall_torque_ratio, stall_capacity_factor
        (n_par, n_lev); NaN where there is none (see :attr:`notes`).
    notes
        (n_par, n_lev) why a figure is missing (``""`` if nothing is).
    nominal
        Characteristic of the nominal converter on the same grid.
    w_p
        Pump speed [rad/s].
    solved_points, batched_calls
        Steady states solved (columns × modes, including retries and the coupling
        refinement) and the number of batched solver calls that solved them.
    """

    parameters: tuple[str, ...]
    levels: tuple[float, ...]
    speed_ratio: np.ndarray
    values: np.ndarray
    nominal_values: np.ndarray
    efficiency: np.ndarray
    capacity_factor: np.ndarray
    torque_ratio: np.ndarray
    stator_mode: np.ndarray
    coupling_point: np.ndarray
    stall_torque_ratio: np.ndarray
    stall_capacity_factor: np.ndarray
    notes: np.ndarray
    nominal: ConverterCharacteristic
    w_p: float
    solved_points: int = 0
    batched_calls: int = 0

    @property
    def coupling_shift(self) -> np.ndarray:
        """(n_par, n_lev) coupling point minus the nominal one [-]."""
        return self.coupling_point - self.nominal.coupling_point

    def _index(self, parameter: str) -> int:
        name = parameter.removeprefix(f"{CONVERTER}.")
        if name not in self.parameters:
            raise ParameterError(
                f"'{parameter}' is not a parameter of this sensitivity study; "
                f"studied: {', '.join(self.parameters)}"
            )
        return self.parameters.index(name)

    def to_dataframe(self) -> pd.DataFrame:
        """Long table: one row per parameter, level and speed ratio (SI)."""
        import pandas as pd

        n_par, n_lev, n_sr = self.efficiency.shape
        grid = np.indices((n_par, n_lev, n_sr)).reshape(3, -1)
        return pd.DataFrame(
            {
                "parameter": np.array(self.parameters)[grid[0]],
                "level": np.array(self.levels)[grid[1]],
                "value": self.values[grid[0], grid[1]],
                "speed_ratio": self.speed_ratio[grid[2]],
                "efficiency": self.efficiency.ravel(),
                "capacity_factor": self.capacity_factor.ravel(),
                "torque_ratio": self.torque_ratio.ravel(),
                "stator_mode": self.stator_mode.ravel(),
            }
        )

    def coupling_table(self) -> pd.DataFrame:
        """One row per parameter and level: value, coupling point and its shift, stall TR
        and K, and a note where a figure is missing (NaN)."""
        import pandas as pd

        rows = []
        for i, name in enumerate(self.parameters):
            for j, level in enumerate(self.levels):
                rows.append(
                    {
                        "parameter": name,
                        "level": level,
                        "nominal_value": self.nominal_values[i],
                        "value": self.values[i, j],
                        "coupling_point": self.coupling_point[i, j],
                        "coupling_shift": self.coupling_shift[i, j],
                        "stall_torque_ratio": self.stall_torque_ratio[i, j],
                        "stall_capacity_factor": self.stall_capacity_factor[i, j],
                        "note": self.notes[i, j],
                    }
                )
        return pd.DataFrame(rows)

    def plot(self, parameter: str, quantity: str | None = None) -> Figure:
        """Efficiency and capacity factor vs speed ratio, one line per level.

        Parameters
        ----------
        parameter
            A studied parameter (``"r_p"`` or ``"converter.r_p"``).
        quantity
            ``"efficiency"`` or ``"capacity_factor"`` for one panel (a thesis figure of
            Figs. 3.13–3.24); ``None`` for both side by side.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from matplotlib.figure import Figure

        i = self._index(parameter)
        name = self.parameters[i]
        quantities = ("efficiency", "capacity_factor") if quantity is None else (quantity,)
        for q in quantities:
            if q not in ("efficiency", "capacity_factor"):
                raise ParameterError(
                    f"quantity must be 'efficiency' or 'capacity_factor', not {q!r}"
                )
        fig = Figure(figsize=(5.5 * len(quantities), 4.2), layout="constrained")
        axes = np.atleast_1d(fig.subplots(1, len(quantities)))
        labels = {
            "efficiency": "efficiency η [-]",
            "capacity_factor": "capacity factor K [rad/s/√(N·m)]",
        }
        colors = _level_colors(len(self.levels))
        for ax, q in zip(axes, quantities, strict=True):
            data = getattr(self, q)[i]
            nominal = getattr(self.nominal, q)
            for j, level in enumerate(self.levels):
                label = f"{level:+.0%}"
                if str(self.notes[i, j]).startswith("invalid parameter"):
                    label += " (out of bounds)"
                elif not np.any(np.isfinite(data[j])):
                    label += " (no steady state)"
                ax.plot(self.speed_ratio, data[j], color=colors[j], lw=1.2, label=label)
            ax.plot(self.speed_ratio, nominal, color="k", lw=2.0, label="nominal")
            ax.set_xlabel("speed ratio SR = w_t/w_p [-]")
            ax.set_ylabel(labels[q])
            ax.grid(True, alpha=0.3)
            fig_no = THESIS_FIGURES.get(name, (None, None))[0 if q == "efficiency" else 1]
            where = f" (cf. thesis Fig. 3.{fig_no})" if fig_no else ""
            ax.set_title(f"{PARAMETER_LABELS.get(name, name)}{where}", fontsize=10)
        axes[0].legend(fontsize=8, title="change")
        return fig


def _level_colors(n: int) -> list[Any]:
    from matplotlib import colormaps

    cmap = colormaps["coolwarm"]
    return [cmap(x) for x in np.linspace(0.0, 1.0, n)] if n > 1 else [cmap(0.0)]


def converter_sensitivity(
    params: Mapping[str, float] | None = None,
    *,
    levels: Sequence[float] = SENSITIVITY_LEVELS,
    parameters: Sequence[str] = SENSITIVITY_PARAMETERS,
    speed_ratios: Sequence[float] | np.ndarray | None = None,
    w_p: float = 200.0,
    friction: str = "deur",
    reverse_angles: str = "physical",
    tol: float = 1e-9,
    max_iter: int = 50,
    retries: int = 2,
) -> SensitivityResult:
    """Sensitivity of efficiency, capacity factor and coupling point to the geometry.

    Each parameter in turn is scaled by ``1 + level`` with the others nominal (thesis §3.2:
    ±10 %, ±20 %, ±50 %). All cases and speed ratios are solved together: one batched call
    per stator mode with one parameter vector per column (then batched retries and the
    batched coupling-point refinement).

    Parameters
    ----------
    params
        Nominal parameter values by path (defaults: Table 3.1).
    levels
        Relative changes [-].
    parameters
        Converter parameter names (``"r_p"`` or ``"converter.r_p"``).
    speed_ratios
        Drive-range speed ratios in ``[0, 0.975)``; default
        :data:`DEFAULT_FORWARD_SPEED_RATIOS` (96 points, 0..0.95).
    w_p, friction, reverse_angles, tol, max_iter, retries
        As in :func:`converter_characteristic`.

    Returns
    -------
    SensitivityResult
        Cases without a steady state at some speed ratios, without a coupling point below
        SR 0.975, or whose perturbed value is out of the parameter's bounds have NaN there
        and a note; they do not raise.

    Raises
    ------
    ParameterError
        Unknown parameter names or invalid nominal values.
    OperatingPointError
        Invalid speed ratios, or no steady state for the *nominal* converter.
    """
    w_p = _check_pump_speed(w_p)
    sr = _check_speed_ratios(DEFAULT_FORWARD_SPEED_RATIOS if speed_ratios is None else speed_ratios)
    if np.any(sr > 1.0):
        raise OperatingPointError(
            f"sensitivity speed ratios must be in the drive range (< {UNSOLVABLE_BAND[0]}); "
            f"got {_fmt_list(sr[sr > 1.0])}"
        )
    batch = trim_batch(friction, reverse_angles, max_iter)
    p_nom = batch.parameter_vector(params)
    names = tuple(str(n).removeprefix(f"{CONVERTER}.") for n in parameters)
    levels = tuple(float(x) for x in levels)
    index = {n: i for i, n in enumerate(batch.p_names)}
    unknown = [n for n in names if f"{CONVERTER}.{n}" not in index]
    if unknown:
        known = ", ".join(n.split(".", 1)[1] for n in batch.p_names if n.startswith(CONVERTER))
        raise ParameterError(f"unknown converter parameter(s) {unknown}; known: {known}")
    base = {n: float(v) for n, v in zip(batch.p_names, p_nom, strict=True)}
    n_par, n_lev = len(names), len(levels)
    nominal_values = np.array([base[f"{CONVERTER}.{n}"] for n in names])
    values = nominal_values[:, None] * (1.0 + np.array(levels))[None, :]
    notes = np.full((n_par, n_lev), "", dtype=object)

    # case 0 is the nominal converter; cases 1.. the valid perturbations
    case_p = [p_nom]
    case_of: dict[tuple[int, int], int] = {}
    for i, name in enumerate(names):
        for j in range(n_lev):
            try:
                vec = batch.parameter_vector({**base, f"{CONVERTER}.{name}": values[i, j]})
            except ParameterError as exc:
                notes[i, j] = f"invalid parameter: {exc}"
                continue
            case_of[(i, j)] = len(case_p)
            case_p.append(vec)
    extra = np.array([0.0, UNSOLVABLE_BAND[0] - 1e-3])
    grid = np.concatenate([sr, extra])
    n_case, n_col = len(case_p), grid.size
    P = np.repeat(np.array(case_p).T, n_col, axis=1)
    all_sr = np.tile(grid, n_case)
    group = np.repeat(np.arange(n_case), n_col)
    calls0, points0 = batch.batched_calls, batch.solved_points
    states = batch.solve(
        all_sr, np.full(all_sr.size, w_p), P, group=group, tol=tol, retries=retries
    )

    # coupling points of all cases: one batched refinement
    brackets = np.array(
        [
            _brackets(
                grid,
                states.locked.values["tau_s"][group == c],
                states.locked.converged[group == c],
            )
            for c in range(n_case)
        ]
    )
    coupling = batch.coupling_points(
        brackets[:, 0],
        brackets[:, 1],
        brackets[:, 2],
        brackets[:, 3],
        np.full(n_case, w_p),
        np.array(case_p).T,
        tol=tol,
    )
    derived = _derived(states.values, all_sr)
    shape = (n_case, n_col)
    eff = derived["efficiency"].reshape(shape)
    cap = derived["capacity_factor"].reshape(shape)
    tr = derived["torque_ratio"].reshape(shape)
    modes = states.mode.reshape(shape)
    ok = states.ok.reshape(shape)
    n_sr = sr.size
    stall_col = n_sr

    if not np.all(ok[0, : n_sr + 1]):
        bad = grid[: n_sr + 1][~ok[0, : n_sr + 1]]
        raise OperatingPointError(
            f"no steady state of the nominal converter at speed ratio(s) {_fmt_list(bad)}"
        )
    nominal_cols = np.arange(n_sr)
    nominal = _characteristic_from(
        states,
        nominal_cols,
        coupling_point=coupling[0],
        stall={"torque_ratio": tr[0, stall_col], "capacity_factor": cap[0, stall_col]},
        w_p=w_p,
        parameters=_converter_values(batch, p_nom),
    )

    def spread(arr: np.ndarray) -> np.ndarray:
        fill: Any = "" if arr.dtype.kind in "OU" else np.nan
        out = np.full((n_par, n_lev, *arr.shape[1:]), fill, dtype=arr.dtype)
        for (i, j), c in case_of.items():
            out[i, j] = arr[c]
        return out

    has = modes != ""
    status = states.status.reshape(shape)
    efficiency = spread(np.where(has, eff, np.nan)[:, :n_sr])
    capacity = spread(np.where(has, cap, np.nan)[:, :n_sr])
    torque_ratio = spread(np.where(has, tr, np.nan)[:, :n_sr])
    stator_mode = spread(modes[:, :n_sr].astype(object))
    coupling_point = spread(coupling)
    stall_tr = spread(np.where(has[:, stall_col], tr[:, stall_col], np.nan))
    stall_k = spread(np.where(has[:, stall_col], cap[:, stall_col], np.nan))
    for (i, j), c in case_of.items():
        parts = []
        for what, text in (
            ("no steady state", "no steady state"),
            ("not unique", "free-stator steady state not unique (larger-flow branch shown)"),
        ):
            where = grid[:n_sr][status[c, :n_sr] == what]
            if where.size:
                parts.append(
                    f"{text} at {where.size} of {n_sr} speed ratios "
                    f"(SR {where.min():.3g}..{where.max():.3g})"
                )
        if not has[c, stall_col]:
            parts.append("no steady state at stall")
        if not math.isfinite(coupling[c]):
            if math.isfinite(brackets[c, 0]):
                parts.append("coupling-point refinement failed")
            else:
                parts.append(f"no coupling point below SR {UNSOLVABLE_BAND[0]}")
        notes[i, j] = "; ".join(parts)
    return SensitivityResult(
        parameters=names,
        levels=levels,
        speed_ratio=sr,
        values=values,
        nominal_values=nominal_values,
        efficiency=efficiency,
        capacity_factor=capacity,
        torque_ratio=torque_ratio,
        stator_mode=stator_mode,
        coupling_point=coupling_point,
        stall_torque_ratio=stall_tr,
        stall_capacity_factor=stall_k,
        notes=notes,
        nominal=nominal,
        w_p=w_p,
        solved_points=batch.solved_points - points0,
        batched_calls=batch.batched_calls - calls0,
    )
