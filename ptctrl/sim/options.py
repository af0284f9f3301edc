"""Settings of the simulator and the record of a mode switch."""

from __future__ import annotations

from dataclasses import dataclass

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
        stall). IDAS (DAEs) always uses BDF.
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
    integrated_signals: tuple[str, ...] = ()
    jit: bool = False

    def __post_init__(self) -> None:
        if self.method not in ("bdf", "adams"):
            raise SimulationError(
                f"SolverOptions.method must be 'bdf' or 'adams', not {self.method!r}"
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
