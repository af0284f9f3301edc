"""Operating points (trim): steady states of an assembled plant in a given mode.

``find_operating_point`` solves ``ẋ = 0, 0 = g`` for the unknown states, algebraic
variables and chosen inputs, with the rest held. :class:`TrimProblem` compiles the
residual and a Newton solver once, so a sweep of operating points (a torque-converter
characteristic, a parameter study) reuses one function — also batched with CasADi's
``map``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ptctrl.errors import OperatingPointError
from ptctrl.plant.dae import ModeDae
from ptctrl.plant.plant import Plant

__all__ = ["OperatingPoint", "TrimProblem", "find_operating_point"]


@dataclass(frozen=True)
class OperatingPoint:
    """A named steady state of a plant in one mode combination.

    Attributes
    ----------
    modes
        Mode combination.
    x, z, u, y
        Mode states, algebraic variables, inputs and outputs by name (SI units).
    p
        Parameter vector (in ``p_names`` order).
    residual
        Largest absolute steady-state residual.
    signals
        Every named signal of the plant at this point.
    """

    modes: dict[str, str]
    x: dict[str, float]
    z: dict[str, float]
    u: dict[str, float]
    y: dict[str, float]
    p: np.ndarray = field(repr=False)
    p_names: tuple[str, ...] = field(repr=False)
    residual: float = 0.0
    signals: dict[str, float] = field(default_factory=dict, repr=False)

    def __getitem__(self, name: str) -> float:
        for table in (self.x, self.u, self.z, self.y, self.signals):
            if name in table:
                return table[name]
        raise KeyError(f"operating point has no signal '{name}'")

    @property
    def x_vector(self) -> np.ndarray:
        return np.array(list(self.x.values()))

    @property
    def z_vector(self) -> np.ndarray:
        return np.array(list(self.z.values()))

    @property
    def u_vector(self) -> np.ndarray:
        return np.array(list(self.u.values()))

    def to_dict(self) -> dict[str, object]:
        """Plain-data form (for JSON)."""
        return {
            "modes": dict(self.modes),
            "x": dict(self.x),
            "z": dict(self.z),
            "u": dict(self.u),
            "y": dict(self.y),
            "residual": self.residual,
        }


class TrimProblem:
    """Steady-state equations of one mode with some states/inputs held, compiled once.

    Parameters
    ----------
    plant
        Assembled plant.
    modes
        Mode combination (defaults for unnamed variables).
    fix
        Names of states and inputs whose values are given (held).
    free
        Names of inputs to be solved for. Every input not in ``free`` must be in ``fix``.
    steady
        States whose derivative must vanish (default: all mode states).

    Notes
    -----
    Unknowns ``w = [x_free; z; u_free]``, held values ``q = [x_fix; u_fix]``. The system
    ``F(w; q, p) = [ẋ_steady; g] = 0`` must be square: as many held states as freed
    inputs (plus any states left out of ``steady``).
    """

    def __init__(
        self,
        plant: Plant,
        *,
        modes: Mapping[str, str] | None = None,
        fix: Sequence[str] = (),
        free: Sequence[str] = (),
        steady: Sequence[str] | None = None,
    ) -> None:
        self.plant = plant
        self.dae: ModeDae = plant.dae(modes)
        dae = self.dae
        known = set(dae.x_names) | set(dae.u_names)
        for name in [*fix, *free]:
            if name not in known:
                raise OperatingPointError(
                    f"'{name}' is neither a state of mode {dae.mode} nor an input; states: "
                    f"{list(dae.x_names)}, inputs: {list(dae.u_names)}"
                )
        bad_free = [n for n in free if n not in dae.u_names]
        if bad_free:
            raise OperatingPointError(f"only inputs can be free, not {bad_free}")
        unset = [n for n in dae.u_names if n not in fix and n not in free]
        if unset:
            raise OperatingPointError(f"inputs {unset} are neither fixed nor free")
        steady_names = list(dae.x_names) if steady is None else list(steady)
        self.fix = tuple(fix)
        self.free = tuple(free)
        self.x_fix = [n for n in dae.x_names if n in fix]
        self.x_free = [n for n in dae.x_names if n not in fix]
        self.u_fix = [n for n in dae.u_names if n in fix]
        self.unknown_names = (*self.x_free, *dae.z_names, *self.free)
        n_eq = len(steady_names) + len(dae.z_names)
        if n_eq != len(self.unknown_names):
            raise OperatingPointError(
                f"trim is not square: {len(self.unknown_names)} unknowns "
                f"({list(self.unknown_names)}) for {n_eq} equations; hold as many states "
                "as you free inputs"
            )
        xs = {n: dae.x[i] for i, n in enumerate(dae.x_names)}
        us = {n: dae.u[i] for i, n in enumerate(dae.u_names)}
        w = ca.vertcat(*[xs[n] for n in self.x_free], dae.z, *[us[n] for n in self.free])
        q = ca.vertcat(*[xs[n] for n in self.x_fix], *[us[n] for n in self.u_fix])
        idx = [dae.x_names.index(n) for n in steady_names]
        residual = ca.vertcat(dae.ode_expr[idx] if idx else ca.SX(0, 1), dae.alg_expr)
        self.w, self.q = w, q
        self.residual = ca.Function(
            "trim_residual", [w, q, dae.p], [residual], ["w", "q", "p"], ["F"]
        )
        self.solver = ca.rootfinder(
            "trim",
            "newton",
            self.residual,
            {
                "error_on_fail": False,
                "abstol": 1e-12,
                "abstolStep": 1e-14,
                "max_iter": 100,
                # a Newton step may leave the model's domain (NaN); the solver backs off
                # or the least-squares fallback takes over, and the caller reports the
                # outcome in one line: CasADi's own warnings would only reach the terminal
                "show_eval_warnings": False,
            },
        )
        # map back to the DAE's x, z, u
        x_full = (
            ca.vertcat(
                *[
                    w[self.x_free.index(n)] if n in self.x_free else q[self.x_fix.index(n)]
                    for n in dae.x_names
                ]
            )
            if dae.x_names
            else ca.SX(0, 1)
        )
        z_full = w[len(self.x_free) : len(self.x_free) + len(dae.z_names)]
        u_full = (
            ca.vertcat(
                *[
                    w[len(self.x_free) + len(dae.z_names) + self.free.index(n)]
                    if n in self.free
                    else q[len(self.x_fix) + self.u_fix.index(n)]
                    for n in dae.u_names
                ]
            )
            if dae.u_names
            else ca.SX(0, 1)
        )
        self.unpack = ca.Function("trim_unpack", [w, q], [x_full, z_full, u_full])

    def held_vector(self, values: Mapping[str, float]) -> np.ndarray:
        """Held values in solver order from a name -> value mapping."""
        missing = [n for n in (*self.x_fix, *self.u_fix) if n not in values]
        if missing:
            raise OperatingPointError(f"no value given for held {missing}")
        return np.array([float(values[n]) for n in (*self.x_fix, *self.u_fix)])

    def guess_vector(
        self, guess: Mapping[str, float] | None, values: Mapping[str, float]
    ) -> np.ndarray:
        """Initial guess for the unknowns: given guesses, else declared starts, else 0."""
        guess = dict(guess or {})
        starts = dict(zip(self.plant.state_names, self.plant.state_start, strict=True))
        return np.array([float(guess.get(n, starts.get(n, 0.0))) for n in self.unknown_names])

    def solve(
        self,
        values: Mapping[str, float],
        p: np.ndarray,
        guess: Mapping[str, float] | None = None,
        tol: float = 1e-9,
    ) -> OperatingPoint:
        """Solve one operating point; :class:`OperatingPointError` if it does not converge."""
        q = self.held_vector(values)
        w0 = self.guess_vector(guess, values)
        w = np.array(self.solver(w0, q, p)).ravel()
        res = np.abs(np.array(self.residual(w, q, p)).ravel())
        err = float(np.max(res, initial=0.0))
        if not np.isfinite(err) or err > tol:
            w, err = self._least_squares(w0 if not np.all(np.isfinite(w)) else w, q, p)
        point = self.point(w, q, p, err)
        if not np.isfinite(err) or err > tol:
            raise OperatingPointError(
                f"operating point of mode {self.dae.mode} did not converge: residual "
                f"{err:.3g} (tolerance {tol:.1g}); best point {point.x | point.u}",
                point,
            )
        return point

    def _least_squares(
        self, w0: np.ndarray, q: np.ndarray, p: np.ndarray
    ) -> tuple[np.ndarray, float]:
        """IPOPT on ½‖F‖² from the best Newton iterate (robust where Newton stalls)."""
        F = self.residual(self.w, q, p)
        nlp = {"x": self.w, "f": 0.5 * ca.sumsqr(F)}
        solver = ca.nlpsol(
            "trim_ls",
            "ipopt",
            nlp,
            {
                "ipopt.print_level": 0,
                "print_time": False,
                "ipopt.tol": 1e-14,
                "ipopt.sb": "yes",
                "error_on_fail": False,
                "show_eval_warnings": False,
            },
        )
        w0 = np.where(np.isfinite(w0), w0, 0.0)
        w = np.array(solver(x0=w0)["x"]).ravel()
        err = float(np.max(np.abs(np.array(self.residual(w, q, p)).ravel()), initial=0.0))
        return w, err

    def point(self, w: np.ndarray, q: np.ndarray, p: np.ndarray, err: float) -> OperatingPoint:
        """Assemble an :class:`OperatingPoint` from solver vectors."""
        dae = self.dae
        x, z, u = (np.array(v).ravel() for v in self.unpack(w, q))
        y = np.array(dae.h(x, z, u, p)).ravel()
        s = np.array(dae.signals(x, z, u, p)).ravel()
        return OperatingPoint(
            modes=dae.mode,
            x=dict(zip(dae.x_names, map(float, x), strict=True)),
            z=dict(zip(dae.z_names, map(float, z), strict=True)),
            u=dict(zip(dae.u_names, map(float, u), strict=True)),
            y=dict(zip(dae.y_names, map(float, y), strict=True)),
            p=np.asarray(p, dtype=float),
            p_names=dae.p_names,
            residual=err,
            signals=dict(zip(dae.signal_names, map(float, s), strict=True)),
        )

    def solve_batch(
        self, held: np.ndarray, p: np.ndarray, guess: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Solve many points in one mapped CasADi call.

        Parameters
        ----------
        held
            (n_held, N) held values, one column per point.
        p
            (n_p, N) parameter vectors.
        guess
            (n_unknown, N) initial guesses.

        Returns
        -------
        (w, residual)
            Solutions (n_unknown, N) and the max-abs residual of each point (N,).
        """
        n = held.shape[1]
        key = f"map_{n}"
        cache = self.__dict__.setdefault("_maps", {})
        if key not in cache:
            cache[key] = (self.solver.map(n), self.residual.map(n))
        solve_map, res_map = cache[key]
        w = np.array(solve_map(guess, held, p))
        res = np.array(res_map(w, held, p))
        return w, np.max(np.abs(res), axis=0, initial=0.0)


def find_operating_point(
    plant: Plant,
    params: Mapping[str, float] | None = None,
    *,
    modes: Mapping[str, str] | None = None,
    fix: Mapping[str, float] | None = None,
    free: Sequence[str] = (),
    guess: Mapping[str, float] | None = None,
    steady: Sequence[str] | None = None,
    tol: float = 1e-9,
) -> OperatingPoint:
    """Steady state of ``plant`` in ``modes`` with the states/inputs in ``fix`` held.

    Parameters
    ----------
    plant
        Assembled plant.
    params
        Parameter values by path (defaults for the rest).
    modes
        Mode combination.
    fix
        Held values by name: states (e.g. ``{"converter.w_p": 223.0}``) and inputs.
    free
        Inputs to solve for (as many as held states).
    guess
        Initial guesses for unknowns by name.
    steady
        States whose derivative must vanish (default all).
    tol
        Largest admissible residual.

    Returns
    -------
    OperatingPoint

    Raises
    ------
    OperatingPointError
        Not square, unknown names, or no convergence (with the residual and the best point,
        ``exc.args[1]``).
    """
    fix = dict(fix or {})
    problem = TrimProblem(plant, modes=modes, fix=list(fix), free=free, steady=steady)
    return problem.solve(fix, plant.parameter_vector(params), guess, tol)
