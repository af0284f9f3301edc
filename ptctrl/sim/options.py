"""Settings of the simulator and the record of a mode switch."""

from __future__ import annotations

from dataclasses import dataclass

from ptctrl.cache import DEFAULT_JIT_FLAGS
from ptctrl.errors import SimulationError

__all__ = ["Event", "SolverOptions"]


@dataclass(frozen=True)
class SolverOptions:
    """Integration and event settings.

    Parameters
    ----------
    rtol, atol
        Relative and absolute integration tolerances (on SI states).
    guard_tol
        A guard within ``guard_tol`` of zero counts as on its boundary; its rate then
        decides whether the mode holds.
    boundary_lookahead
        Time [s] over which a guard on its boundary must be carried below ``-guard_tol`` by
        its rate to count as violated now. A slower departure is left to the crossing
        detection of the next step. Without it a grazing transition chatters: a clutch whose
        transmitted torque reaches its capacity has zero relative acceleration at that
        instant, so slip and stick both see a rate of round-off size and each one rejects
        itself.
    event_time_tol
        Width [s] to which an event time is bracketed.
    max_event_iterations
        Mode switches allowed at one instant before the simulation reports chattering.
    max_num_steps
        Internal integrator steps allowed per call.
    max_events_per_advance
        Guard events allowed in one :meth:`Simulator.advance` call before it reports Zeno
        behaviour.
    method
        ``"bdf"`` (stiff: BDF with Newton, the default) or ``"adams"`` (Adams–Moulton with
        functional iteration, no Jacobian: for pure ODEs that are only mildly stiff, e.g.
        the crank-angle engine, whose burning cylinder makes the Newton iteration of BDF
        stall). IDAS (DAEs) always uses BDF. ``"rosenbrock"``: a fixed-step, L-stable,
        second-order Rosenbrock scheme (ROS2, one Jacobian and two linear solves per
        substep, all in one compiled function) with substeps of at most
        ``max_substep``; no error control, so ``rtol``/``atol`` do not apply. For the
        mean-value plant, whose every sample restarts CVODES (~33 internal steps and 17
        Jacobians per 0.05 s sample, most of them ramping up from a tiny first step);
        modes with algebraic variables still use IDAS.
    max_substep
        Longest substep [s] of ``method="rosenbrock"``; a step of length ``h`` takes
        ``ceil(h / max_substep)`` equal substeps.
    integrated_signals
        Signals (paths) integrated exactly alongside the energies, as quadratures of the
        integrator: e.g. ``("engine.fuel_rate",)`` for the fuel mass of a crank-angle
        engine, whose fuel flow pulses once per induction stroke and cannot be integrated
        from samples (:attr:`Simulator.signal_integral`,
        :meth:`~ptctrl.sim.SimulationResult.integral`).
    jit
        Compile each mode's integrator to machine code (about twice as fast per step;
        ~0.5 s to compile a mode the first time, then loaded from the disk cache of
        :mod:`ptctrl.cache`). Ignored when no C compiler is found.
    jit_after_steps
        With ``jit``: compile a mode only once it has taken this many integration steps
        (0: on first entry). A drive cycle enters dozens of mode combinations, most of
        them for a few shift transients (WLTC: 44 combinations, 24 of them for fewer than
        100 steps of 0.05 s); run in the virtual machine (same numbers), they cost less
        than their compile would.
    jit_flags
        Optimisation flags of the compiled code (measured on a ROS2 substep of the
        mean-value plant: ``-O1`` compiles in two thirds of the time of ``-O2`` and runs
        as fast; ``-O0`` in a fifth, 40 % slower).
    jit_background
        With ``jit``: a mode's functions (the ROS2 substep or the CVODES/IDAS integrator,
        the guard observation) are compiled in the background, one at a time, while the
        simulation goes on with the virtual machine's (same numbers); each is swapped in
        when ready and kept in the cache (the SX functions as shared libraries, the
        integrator as :func:`~ptctrl.cache.jit_integrator` keeps it, built by a worker
        process), so a later run loads them at once. On a machine with a second core the
        compiles cost no wall time.
    """

    rtol: float = 1e-8
    atol: float = 1e-10
    guard_tol: float = 1e-8
    boundary_lookahead: float = 1e-6
    event_time_tol: float = 1e-10
    max_event_iterations: int = 20
    max_num_steps: int = 100_000
    max_events_per_advance: int = 1000
    method: str = "bdf"
    max_substep: float = 5e-3
    integrated_signals: tuple[str, ...] = ()
    jit: bool = False
    jit_after_steps: int = 0
    jit_flags: tuple[str, ...] = DEFAULT_JIT_FLAGS
    jit_background: bool = False

    def __post_init__(self) -> None:
        if self.method not in ("bdf", "adams", "rosenbrock"):
            raise SimulationError(
                f"SolverOptions.method must be 'bdf', 'adams' or 'rosenbrock', not {self.method!r}"
            )
        if not (0.0 < self.max_substep < float("inf")):
            raise SimulationError(
                f"SolverOptions.max_substep must be a positive number of seconds, "
                f"not {self.max_substep!r}"
            )
        if not (isinstance(self.jit_after_steps, int) and self.jit_after_steps >= 0):
            raise SimulationError(
                f"SolverOptions.jit_after_steps must be a whole number >= 0, "
                f"not {self.jit_after_steps!r}"
            )
        if not self.boundary_lookahead >= 0.0:
            raise SimulationError(
                f"SolverOptions.boundary_lookahead must be >= 0 s, not {self.boundary_lookahead!r}"
            )


@dataclass(frozen=True)
class Event:
    """A mode switch: at time ``t`` the mode variable ``path`` went ``before -> after``."""

    t: float
    path: str
    before: str
    after: str
    cause: str
