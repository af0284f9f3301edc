"""Exceptions raised by ptctrl.

Every error a user can provoke derives from :class:`PtctrlError`, so callers (and the
CLI) can catch one type and print one clear line. Messages name the offending
component, port, parameter, file, time or state.
"""

from __future__ import annotations

__all__ = [
    "AssemblyError",
    "CycleError",
    "ModeError",
    "OperatingPointError",
    "ParameterError",
    "PtctrlError",
    "SimulationError",
]


class PtctrlError(Exception):
    """Base class of all errors raised deliberately by ptctrl."""


class AssemblyError(PtctrlError):
    """A plant cannot be assembled: unconnected port, over-determined node, singular structure."""


class ParameterError(PtctrlError):
    """A parameter is missing, unknown, non-finite, out of bounds, or its file is malformed."""


class ModeError(PtctrlError):
    """An unknown component mode or an inconsistent mode combination was requested."""


class SimulationError(PtctrlError):
    """Integration failed; the message gives the time, the mode and the state."""


class OperatingPointError(PtctrlError):
    """A trim did not converge; carries the residual and the best point found.

    Raised as ``OperatingPointError(message)`` or ``OperatingPointError(message, point)``
    with the best point found; it prints as the message alone (a sentence, not the tuple
    of its arguments), and the point is :attr:`point` (also ``args[1]``).
    """

    @property
    def point(self) -> object | None:
        """The best operating point found, if the raiser gave one."""
        return self.args[1] if len(self.args) > 1 else None

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class CycleError(PtctrlError):
    """A drive cycle is malformed (non-monotonic time, non-finite speed, ...)."""
