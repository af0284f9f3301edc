"""Hybrid simulation of an assembled plant: CasADi integrators between events.

Between events the mode's DAE is integrated by CVODES (ODE) or IDAS (index-1 DAE) over
a time-scaled interval, so one compiled integrator serves every step length. Guards
(``>= 0`` while a mode lasts) are checked after each step; a crossing is located by
Illinois root finding on the step length, the mode switches there, and the state is
carried into the new mode by the momentum-conserving projection of
:meth:`~ptctrl.plant.plant.Plant.project_state`. After every switch the new mode is
checked at once (event iteration) until a consistent mode combination is found.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from ptctrl.buffered import BufferedFunction
from ptctrl.cache import (
    BackgroundLibrary,
    background_integrator,
    background_library,
    compiler_available,
    jit_function,
    jit_integrator,
)
from ptctrl.errors import SimulationError
from ptctrl.plant.dae import ModeDae
from ptctrl.plant.plant import Plant
from ptctrl.sim.options import Event, SolverOptions

__all__ = ["Simulator"]

#: A predicted crossing further away than this [s] is first approached to within
#: :data:`APPROACH_MARGIN` of it, so the crossing is then bracketed (and located by
#: Newton) in a tiny interval instead of integrating the whole step again per iterate.
APPROACH_MIN_S = 1e-4
APPROACH_MARGIN = 1e-3


@dataclass
class _ModeTools:
    """Compiled functions of one mode combination; the hot calls go through buffers."""

    dae: ModeDae
    #: guards then their rates, in one call
    observe: BufferedFunction
    resets: ca.Function
    n_guards: int
    #: the integrator ``(x0, z0, p) -> (xf, zf, qf)``
    step: BufferedFunction | None
    z_solver: ca.Function | None = None
    #: ``method="rosenbrock"``: one substep ``(x, [u; p; tau]) -> (x_next, dq)``
    substep: ca.Function | None = None
    cache: dict[Any, Any] = field(default_factory=dict)
    #: integration steps taken in this mode (counts towards its compile)
    steps: int = 0
    #: swaps the functions for compiled ones; ``None`` once done (or when not compiling)
    compile: Callable[[], None] | None = None
    #: ``jit_background``: compiles still running, by the function they replace
    background: dict[str, BackgroundLibrary] = field(default_factory=dict)

    def poll_background(self) -> None:
        """Swap in the functions whose background compile has finished."""
        for what, handle in list(self.background.items()):
            fn = handle.result()
            if fn is None:
                continue
            del self.background[what]
            if what == "substep":
                self.substep = fn
                self.cache = {k: v for k, v in self.cache.items() if not _is_chain(k)}
            elif what == "step":
                self.step = _integrator_buffer(fn)
            else:
                self.observe = BufferedFunction(fn)

    def compile_now(self) -> None:
        """Compile the mode's functions now if that is still pending."""
        if self.compile is not None:
            pending, self.compile = self.compile, None
            pending()

    def observed(self, x: np.ndarray, z: np.ndarray, u: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Guards then guard rates at ``(x, z, u, p)``."""
        return self.observe(x, z, u, p)[0]


#: ROS2 (Verwer, Spee, Blom & Hundsdorfer 1999): L-stable, second order, two stages
#: sharing one Jacobian and one factorisation.
ROS2_GAMMA = 1.0 + 1.0 / math.sqrt(2.0)


def _ros2_substep(dae: ModeDae, quad: ca.SX) -> ca.Function:
    """One ROS2 substep of the mode's ODE and its quadratures, ``(x, [u; p; tau]) ->
    (x_next, dq)``.

    The quadratures (energy flows, integrated signals) ride along as states that feed
    nothing back, so their Jacobian block only couples to ``x``: the linear solves stay of
    the size of ``x`` and ``dq`` is the scheme's own (second-order) integral.
    """
    x, tau = dae.x, ca.SX.sym("tau")
    f, g = dae.ode_expr, quad
    jx = ca.jacobian(f, x)
    gx = ca.jacobian(g, x) if g.numel() else ca.SX(0, x.numel())
    c = ROS2_GAMMA * tau
    m = ca.SX.eye(x.numel()) - c * jx
    kx1 = ca.solve(m, f)
    kq1 = g + c * ca.mtimes(gx, kx1)
    f2, g2 = ca.substitute([f, g], [x], [x + tau * kx1])
    kx2 = ca.solve(m, f2 - 2.0 * kx1)
    kq2 = g2 - 2.0 * kq1 + c * ca.mtimes(gx, kx2)
    x_next = x + tau * (1.5 * kx1 + 0.5 * kx2)
    dq = tau * (1.5 * kq1 + 0.5 * kq2)
    return ca.Function(
        "ros2", [x, ca.vertcat(dae.u, dae.p, tau)], [x_next, dq], ["x", "p"], ["xf", "qf"]
    )


def merge_common(fn: ca.Function) -> ca.Function:
    """``fn`` with its common subexpressions merged (the same values, bit for bit).

    The two ROS2 solves then share one factorisation: 5151 instead of 7614 operations per
    substep of the mean-value plant. Merging costs ~70 ms per mode, so it is done only for
    a function about to be compiled (a cache hit loads without it).
    """
    ins = [fn.sx_in(i) for i in range(fn.n_in())]
    outs = ca.cse(fn.call(ins))
    return ca.Function(fn.name(), ins, outs, fn.name_in(), fn.name_out())


def _integrator_buffer(integrator: ca.Function) -> BufferedFunction:
    return BufferedFunction(integrator, inputs=("x0", "z0", "p"), outputs=("xf", "zf", "qf"))


def _is_chain(key: object) -> bool:
    return isinstance(key, tuple) and len(key) == 2 and key[0] == "ros2"


def _chain(substep: ca.Function, n: int) -> ca.Function:
    """``n`` calls of ``substep`` in one function (its quadratures summed): one call from
    Python per step, the loop in CasADi's MX virtual machine at ~1 µs per call."""
    x = ca.MX.sym("x", substep.size1_in(0))
    p = ca.MX.sym("p", substep.size1_in(1))
    q = ca.MX.zeros(substep.size1_out(1))
    xk = x
    for _ in range(n):
        xk, dq = substep(xk, p)
        q = q + dq
    return ca.Function(f"ros2_x{n}", [x, p], [xk, q], ["x", "p"], ["xf", "qf"])


class Simulator:
    """Step a plant through time with modes and events.

    Parameters
    ----------
    plant
        The assembled plant.
    params
        Parameter values by path (defaults for the rest), e.g. a ParameterSet.
    options
        :class:`SolverOptions`.
    """

    def __init__(
        self,
        plant: Plant,
        params: Mapping[str, float] | None = None,
        options: SolverOptions | None = None,
    ) -> None:
        self.plant = plant
        self.p = plant.parameter_vector(params)
        self.options = options or SolverOptions()
        # shared by every simulator of this plant with the same settings
        self._tools: dict[tuple[tuple[str, str], ...], _ModeTools] = plant.solver_cache(
            ("simulator", self.options)
        )
        self.t = 0.0
        self.modes: dict[str, str] = plant.default_modes()
        self.x = np.zeros(0)
        self.z = np.zeros(0)
        self.u = np.zeros(len(plant.input_names))
        self.events: list[Event] = []
        #: (2, n_components): dissipated and supplied energy [J] since reset, exact
        self.energy_integral = np.zeros((2, 0))
        #: integrals of :attr:`SolverOptions.integrated_signals` since reset, exact
        self.signal_integral = np.zeros(len(self.options.integrated_signals))
        self._obs: np.ndarray | None = None
        #: wall time spent compiling integrators (JIT cache misses) [s]
        self.compile_time_s = 0.0

    # -- per-mode compiled functions ---------------------------------------------------
    def tools(self, modes: Mapping[str, str] | None = None) -> _ModeTools:
        """Compiled functions of ``modes`` (default: the current modes), built on first use."""
        key = tuple(sorted((modes or self.modes).items()))
        if key not in self._tools:
            self._tools[key] = self._make_tools(self.plant.dae(dict(key)))
        return self._tools[key]

    def _make_tools(self, dae: ModeDae) -> _ModeTools:
        h = ca.SX.sym("h")
        pv = ca.vertcat(dae.u, dae.p, h)
        n_comp = len(dae.energy_names)
        flows = ca.reshape(dae.energy_component_expr, 4, n_comp)[2:4, :] if n_comp else ca.SX(2, 0)
        integrated = self._integrated_expr(dae)
        # exact energy bookkeeping: dissipated and supplied energy per component as quadratures
        scaled = {
            "x": dae.x,
            "z": dae.z,
            "p": pv,
            "ode": h * dae.ode_expr,
            "alg": dae.alg_expr,
            "quad": h * ca.vertcat(ca.reshape(flows, 2 * n_comp, 1), integrated),
        }
        opts: dict[str, Any] = {
            "abstol": self.options.atol,
            "reltol": self.options.rtol,
            "max_num_steps": self.options.max_num_steps,
        }
        if self.options.integrated_signals:
            # the step size is chosen for the states; a signal that varies where the
            # states do not (a speed ramping under a constant torque) needs its own
            # error control, or large steps integrate it at low order
            opts["quad_err_con"] = True
        solver = "cvodes" if dae.is_ode else "idas"
        if self.options.method == "adams" and solver == "cvodes":
            opts |= {"linear_multistep_method": "adams", "nonlinear_solver_iteration": "functional"}
        substep = None
        if dae.x.numel() == 0:
            # nothing to integrate (all motion grounded, no other states)
            integrator = None
        elif self.options.method == "rosenbrock" and dae.is_ode:
            integrator = None
            substep = _ros2_substep(dae, ca.vertcat(ca.reshape(flows, 2 * n_comp, 1), integrated))
        else:
            integrator = ca.integrator(f"sim_{len(self._tools)}", solver, scaled, 0.0, 1.0, opts)
        args = [dae.x, dae.z, dae.u, dae.p]
        names = ["x", "z", "u", "p"]
        g = dae.guard_expr
        xdot = dae.ode_expr
        rate = ca.mtimes(ca.jacobian(g, dae.x), xdot) if g.numel() else ca.SX(0, 1)
        if dae.z.numel() and g.numel():
            gz, gx = ca.jacobian(dae.alg_expr, dae.z), ca.jacobian(dae.alg_expr, dae.x)
            zdot = -ca.solve(gz, ca.mtimes(gx, xdot))
            rate = rate + ca.mtimes(ca.jacobian(g, dae.z), zdot)
        z_solver = None
        if dae.z.numel():
            res = ca.Function("alg_res", [dae.z, ca.vertcat(dae.x, dae.u, dae.p)], [dae.alg_expr])
            z_solver = ca.rootfinder("z_solve", "newton", res, {"error_on_fail": False})
        # one call gives what the stepping loop reads after every step: guards and rates
        observe = ca.Function("observe", args, [ca.vertcat(g, rate)], names, ["o"])
        tools = _ModeTools(
            dae=dae,
            observe=BufferedFunction(observe),
            resets=dae.resets,
            n_guards=g.numel(),
            step=None if integrator is None else _integrator_buffer(integrator),
            z_solver=z_solver,
            substep=substep,
        )
        if self.options.jit and compiler_available():
            # the virtual machine's functions serve until the mode has earned its compile
            # (SolverOptions.jit_after_steps); they give the same numbers, bit for bit
            tools.compile = lambda: self._compile(tools, solver, scaled, opts)
            if self.options.jit_after_steps == 0:
                tools.compile_now()
        return tools

    def _compile(
        self, tools: _ModeTools, solver: str, scaled: dict[str, ca.SX], opts: dict[str, Any]
    ) -> None:
        """Swap the mode's functions for compiled ones (from the disk cache when there)."""
        flags = self.options.jit_flags
        seconds = 0.0
        if self.options.jit_background:
            # the SX functions go to a compiler process; the virtual machine's serve (same
            # numbers) until each is ready
            if tools.substep is not None:
                tools.background["substep"] = background_library(
                    tools.substep, flags, prepare=merge_common
                )
            tools.background["observe"] = background_library(tools.observe.function, flags)
            if tools.step is not None:
                tools.background["step"] = background_integrator(
                    tools.step.function, "sim", solver, scaled, opts, flags
                )
            tools.poll_background()
            return
        if tools.step is not None:
            integrator, dt = jit_integrator("sim", solver, scaled, opts, flags)
            tools.step, seconds = _integrator_buffer(integrator), seconds + dt
        if tools.substep is not None:
            tools.substep, dt = jit_function(tools.substep, flags)
            seconds += dt
            tools.cache = {k: v for k, v in tools.cache.items() if not _is_chain(k)}
        # evaluated at every step and event; in the virtual machine the guard rates (the
        # whole right-hand side) cost about as much as a short integrator call
        observe, dt = jit_function(tools.observe.function, flags)
        tools.observe, seconds = BufferedFunction(observe), seconds + dt
        if tools.dae.reset_info and self.options.jit_after_steps == 0:
            # evaluated only at a switch into the mode: worth its compile only when every
            # mode is compiled anyway
            tools.resets, dt = jit_function(tools.resets, flags)
            seconds += dt
        self.compile_time_s += seconds

    def _integrated_expr(self, dae: ModeDae) -> ca.SX:
        names = self.options.integrated_signals
        unknown = [n for n in names if n not in dae.signal_names]
        if unknown:
            raise SimulationError(
                f"SolverOptions.integrated_signals: unknown signals {unknown} "
                f"(the plant's signals are named like {dae.signal_names[:3]})"
            )
        if not names:
            return ca.SX(0, 1)
        return dae.signal_expr[[dae.signal_names.index(n) for n in names]]

    def _accumulate(self, q: np.ndarray) -> None:
        """Add one step's quadratures: energies (column-major), then the signals."""
        n = self.energy_integral.size
        self.energy_integral += q[:n].reshape(self.energy_integral.shape, order="F")
        self.signal_integral += q[n:]

    # -- state handling --------------------------------------------------------------------
    def _solve_z(self, tools: _ModeTools, x: np.ndarray, z_guess: np.ndarray) -> np.ndarray:
        if tools.z_solver is None:
            return np.zeros(0)
        guess = (
            z_guess if z_guess.shape == (tools.dae.z.numel(),) else np.zeros(tools.dae.z.numel())
        )
        z = np.array(tools.z_solver(guess, np.concatenate([x, self.u, self.p]))).ravel()
        residual = tools.cache.get("alg_residual")
        if residual is None:
            dae = tools.dae
            residual = ca.Function("r", [dae.z, dae.x, dae.u, dae.p], [dae.alg_expr])
            tools.cache["alg_residual"] = residual
        res = np.array(residual(z, x, self.u, self.p)).ravel()
        if not np.all(np.isfinite(z)) or np.max(np.abs(res), initial=0.0) > 1e-6:
            raise SimulationError(
                f"no consistent algebraic solution at t = {self.t:.9g} s in mode "
                f"{self.modes}: residual {np.max(np.abs(res)):.3g}; state {self.state_dict()}"
            )
        return z

    def full_state(self) -> np.ndarray:
        """Current state as the mode-independent full vector."""
        return self.plant.expand_state(self.x, self.tools().dae, self.p)

    def state_dict(self) -> dict[str, float]:
        """Current full state by name (for messages and users)."""
        if self.x.size == 0 and not self.plant.state_names:
            return {}
        try:
            return self.plant.state_dict(self.full_state())
        except Exception:  # the state itself may be what is broken
            return {"x": list(map(float, self.x))}  # type: ignore[dict-item]

    def reset(
        self,
        t0: float = 0.0,
        x0: Mapping[str, float] | None = None,
        modes: Mapping[str, str] | None = None,
        u: np.ndarray | None = None,
    ) -> None:
        """Set time, initial state (full-state names) and initial modes, then make the
        mode combination consistent with the state."""
        self.t = float(t0)
        self.modes = self.plant.complete_modes(modes)
        self.u = np.zeros(len(self.plant.input_names)) if u is None else np.asarray(u, float)
        self.events = []
        x_full = self.plant.full_state(x0)
        self._enter(x_full, cause="initial")
        self.energy_integral = np.zeros((2, len(self.tools().dae.energy_names)))
        self.signal_integral = np.zeros(len(self.options.integrated_signals))

    def set_inputs(self, u: np.ndarray) -> None:
        """Change the (held) inputs at the current time and re-check the modes."""
        u = np.asarray(u, dtype=float)
        if u.shape != self.u.shape or not np.all(np.isfinite(u)):
            raise SimulationError(f"bad input vector {u!r} at t = {self.t:.9g} s")
        changed = not np.array_equal(u, self.u)
        self.u = u
        if not changed:
            return
        self._obs = None
        tools = self.tools()
        if tools.z_solver is not None:
            self.z = self._solve_z(tools, self.x, self.z)
        if self._violated(tools):
            self._enter(None, cause="input change", in_mode=True)

    def command_modes(self, modes: Mapping[str, str], cause: str = "command") -> None:
        """Set commanded mode variables (e.g. a gear) at the current time."""
        new = self.plant.complete_modes({**self.modes, **modes})
        if new == self.modes:
            return
        x_full = self.full_state()
        for key, value in new.items():
            if value != self.modes[key]:
                self.events.append(Event(self.t, key, self.modes[key], value, cause))
        changed = {key for key, value in new.items() if value != self.modes[key]}
        self.modes = new
        self._apply_resets(x_full, changed, self.z)
        self._enter(None, cause=cause, in_mode=True)

    def _enter(self, x_full: np.ndarray | None, cause: str, *, in_mode: bool = False) -> None:
        """Project ``x_full`` into the current modes and iterate until consistent.

        ``in_mode``: ``self.x`` already belongs to the current modes (a guard was reached
        or an input changed; ``x_full`` is then not needed); it is kept bit for bit until
        a mode actually switches, since even a round-off change of the state can move a
        guard back across zero.
        """
        visited: list[dict[str, str]] = []
        z_guess = self.z
        for _ in range(self.options.max_event_iterations):
            tools = self.tools()
            if not in_mode:
                assert x_full is not None  # given whenever in_mode is False
                self.x = self.plant.project_state(x_full, tools.dae, self.p)
                self.z = self._solve_z(tools, self.x, z_guess)
            in_mode = False
            self._obs = None
            switches = self._violated(tools)
            if not switches:
                return
            x_full = self.plant.expand_state(self.x, tools.dae, self.p)
            visited.append(dict(self.modes))
            for key, target in switches.items():
                self.events.append(Event(self.t, key, self.modes[key], target, cause))
                self.modes[key] = target
            self._apply_resets(x_full, set(switches), z_guess)
            in_mode = True
            if self.modes in visited:
                raise SimulationError(
                    f"mode chattering at t = {self.t:.9g} s: no consistent combination among "
                    f"{[*visited, dict(self.modes)]}; state {self.state_dict()}"
                )
        raise SimulationError(
            f"more than {self.options.max_event_iterations} mode switches at t = {self.t:.9g} s"
        )

    def _apply_resets(self, x_full: np.ndarray, changed: set[str], z_guess: np.ndarray) -> None:
        """Enter the (already switched) modes: project, then apply the discrete updates that
        the components declared for the mode variables in ``changed``."""
        tools = self.tools()
        self.x = self.plant.project_state(x_full, tools.dae, self.p)
        self.z = self._solve_z(tools, self.x, z_guess)
        info = tools.dae.reset_info
        if info and any(f"{c}.{m}" in changed for c, m, _ in info):
            values = tools.resets(self.x, self.z, self.u, self.p).full().ravel()
            for (comp, mode, path), value in zip(info, values, strict=True):
                if f"{comp}.{mode}" in changed:
                    self.x[tools.dae.x_names.index(path)] = value
            self.z = self._solve_z(tools, self.x, self.z)
        self._obs = None

    def observation(self) -> np.ndarray:
        """Guards and guard rates at the current point (one compiled call, cached until the
        state, inputs or modes change)."""
        if self._obs is None:
            tools = self.tools()
            self._obs = tools.observed(self.x, self.z, self.u, self.p)
        return self._obs

    def _guards_now(self, tools: _ModeTools) -> tuple[np.ndarray, np.ndarray]:
        obs = self.observation()
        n = tools.n_guards
        return obs[:n], obs[n : 2 * n]

    def _violated(self, tools: _ModeTools) -> dict[str, str]:
        info = tools.dae.guard_info
        if not info:
            return {}
        g, rate = self._guards_now(tools)
        tol = self.options.guard_tol
        ahead = self.options.boundary_lookahead
        out: dict[str, str] = {}
        for i, (comp, mode, target) in enumerate(info):
            if g[i] < -tol or (abs(g[i]) <= tol and g[i] + rate[i] * ahead < -tol):
                out.setdefault(f"{comp}.{mode}", target)
        return out

    # -- time stepping ---------------------------------------------------------------------
    def _integrate_with_energy(
        self, tools: _ModeTools, h: float
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if tools.background:
            tools.poll_background()
        if h > 0.0:
            tools.steps += 1
            if tools.compile is not None and tools.steps >= self.options.jit_after_steps:
                tools.compile_now()
        if tools.substep is not None and h > 0.0:
            return self._rosenbrock(tools, h)
        if tools.step is None or h <= 0.0:
            h = max(h, 0.0)
            flows = self.energy_by_component()[2:4, :].ravel(order="F") * h
            names = self.options.integrated_signals
            signals = self.measure(names) * h if names else np.zeros(0)
            return self.x.copy(), self.z.copy(), np.concatenate([flows, signals])
        try:
            x1, z1, q = tools.step(self.x, self.z, np.concatenate([self.u, self.p, [h]]))
        except RuntimeError as exc:
            raise SimulationError(
                f"integration failed between t = {self.t:.9g} s and {self.t + h:.9g} s in mode "
                f"{self.modes}; state at start {self.state_dict()}: "
                f"{str(exc).splitlines()[-1] if str(exc) else exc!r}"
            ) from None
        if not np.all(np.isfinite(x1)):
            raise SimulationError(
                f"state became non-finite after t = {self.t:.9g} s in mode {self.modes}; "
                f"state at start {self.state_dict()}"
            )
        return x1, z1, q

    def _rosenbrock(self, tools: _ModeTools, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``h`` in ``ceil(h / max_substep)`` equal ROS2 substeps (``method="rosenbrock"``)."""
        n = max(1, math.ceil(h / self.options.max_substep - 1e-9))
        chain = tools.cache.get(("ros2", n))
        if chain is None:
            chain = BufferedFunction(_chain(tools.substep, n))
            tools.cache[("ros2", n)] = chain
        x, q = chain(self.x, np.concatenate([self.u, self.p, [h / n]]))
        if not np.all(np.isfinite(x)):
            raise SimulationError(
                f"state became non-finite after t = {self.t:.9g} s in mode {self.modes} "
                f"(method 'rosenbrock', substep {h / n:.3g} s: try a smaller max_substep); "
                f"state at start {self.state_dict()}"
            )
        return x, self.z.copy(), q

    def advance(self, t_end: float) -> None:
        """Integrate to ``t_end`` with the current inputs, handling every event on the way.

        Each step ends at ``t_end`` or near the earliest guard crossing that the guards'
        rates predict: a distant crossing is approached to just before it, a near one is
        aimed at the middle of the band that counts as crossed, so a crossing is bracketed
        by a tiny interval rather than the whole remaining one — what makes the
        crank-angle engine's twelve events per cycle cheap.
        """
        n_events = 0
        while self.t < t_end - 1e-15 * max(1.0, abs(t_end)):
            tools = self.tools()
            H = min(t_end - self.t, self._predicted_step(tools))
            x1, z1, q1 = self._integrate_with_energy(tools, H)
            obs_end = tools.observed(x1, z1, self.u, self.p)
            crossing = self._crossings(tools, obs_end)
            if not crossing:
                self._accumulate(q1)
                self.t, self.x, self.z = (t_end if H >= t_end - self.t else self.t + H), x1, z1
                self._obs = obs_end
                continue
            h_star, x_s, z_s, q_s = min(
                (self._locate(tools, i, H, (x1, z1, q1), obs_end) for i in crossing),
                key=lambda hit: hit[0],
            )
            self._accumulate(q_s)
            self.t, self.x, self.z = self.t + h_star, x_s, z_s
            self._obs = None
            self._enter(None, cause="guard", in_mode=True)
            n_events += 1
            if n_events > self.options.max_events_per_advance:
                raise SimulationError(
                    f"more than {self.options.max_events_per_advance} events before "
                    f"t = {t_end:.9g} s (Zeno behaviour?) at t = {self.t:.9g} s in mode "
                    f"{self.modes}"
                )

    def _predicted_step(self, tools: _ModeTools) -> float:
        """Step towards the earliest guard crossing the current rates predict (``inf`` if
        none): just short of it when it is far, just beyond it when it is near."""
        if not tools.n_guards:
            return math.inf
        g, rate = self._guards_now(tools)
        falling = (rate < 0.0) & (g > 0.0)
        if not np.any(falling):
            return math.inf
        h = float(np.min(g[falling] / -rate[falling]))
        if h > APPROACH_MIN_S:
            return h * (1.0 - APPROACH_MARGIN)
        # near: aim at g = -2·guard_tol, the middle of the band that counts as crossed, so
        # an almost linear guard is located by this step alone
        tol = self.options.guard_tol
        return float(np.min((g[falling] + 2.0 * tol) / -rate[falling]))

    def _crossings(self, tools: _ModeTools, obs_end: np.ndarray) -> list[int]:
        if not tools.dae.guard_info:
            return []
        g1 = obs_end[: tools.n_guards]
        return [i for i in range(len(g1)) if g1[i] < -self.options.guard_tol]

    def _locate(
        self,
        tools: _ModeTools,
        i: int,
        H: float,
        end: tuple[np.ndarray, np.ndarray, np.ndarray],
        obs_end: np.ndarray,
    ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """Smallest step after which guard ``i`` is below ``-guard_tol``, and the state there.

        Newton on the guard with its exact rate (from whichever end of the bracket moved
        last), safeguarded by the bracket (Illinois-weighted secant, then bisection). The
        target is ``g = -2·guard_tol``, and only steps whose guard is below ``-guard_tol``
        become the upper end, so the returned point always switches the mode. Converged
        when the guard is within one ``guard_tol`` of the target or the bracket is
        narrower than ``event_time_tol``.
        """
        tol = self.options.guard_tol
        n = tools.n_guards
        target = -2.0 * tol
        g0, r0 = self._guards_now(tools)
        if g0[i] <= -tol:
            x, z, q = self._integrate_with_energy(tools, 0.0)
            return 0.0, x, z, q
        lo, G_lo, r_lo = 0.0, g0[i] - target, r0[i]
        hi, G_hi, r_hi = H, obs_end[i] - target, obs_end[n + i]
        best = end
        last = "hi"
        for _ in range(100):
            if hi - lo <= self.options.event_time_tol or G_hi >= -tol:
                break
            G, r, base = (G_hi, r_hi, hi) if last == "hi" else (G_lo, r_lo, lo)
            cand = base - G / r if r < 0.0 else math.nan
            if not lo < cand < hi:
                cand = (lo * G_hi - hi * G_lo) / (G_hi - G_lo)
                if not lo < cand < hi:
                    cand = 0.5 * (lo + hi)
            x, z, q = self._integrate_with_energy(tools, cand)
            obs = tools.observed(x, z, self.u, self.p)
            g_c, r_c = obs[i], obs[n + i]
            if g_c < -tol:
                hi, G_hi, r_hi, best, last = cand, g_c - target, r_c, (x, z, q), "hi"
            else:
                lo, G_lo, r_lo, last = cand, g_c - target, r_c, "lo"
        return (hi, *best)

    # -- observation ---------------------------------------------------------------------------
    def signals(self) -> np.ndarray:
        """Every named signal at the current time."""
        return self.tools().dae.signals(self.x, self.z, self.u, self.p).full().ravel()

    def measure(self, names: tuple[str, ...]) -> np.ndarray:
        """The signals ``names`` at the current time (a small compiled function per mode)."""
        tools = self.tools()
        key = ("measure", names)
        fn = tools.cache.get(key)
        if fn is None:
            dae = tools.dae
            idx = [dae.signal_names.index(n) for n in names]
            # called once per controller sample: through the buffer, not a DM conversion
            fn = BufferedFunction(
                ca.Function("measure", [dae.x, dae.z, dae.u, dae.p], [dae.signal_expr[idx]])
            )
            tools.cache[key] = fn
        return fn(self.x, self.z, self.u, self.p)[0]

    def energy(self) -> np.ndarray:
        """[kinetic J, potential J, dissipated W, supplied W] at the current time."""
        tools = self.tools()
        return np.array(tools.dae.energy(self.x, self.z, self.u, self.p)).ravel()

    def energy_by_component(self) -> np.ndarray:
        """(4, n_components): the same four quantities per component."""
        return self.tools().dae.energy_by_component(self.x, self.z, self.u, self.p).full()
