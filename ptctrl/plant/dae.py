"""The DAE of one mode combination of an assembled plant, as named CasADi Functions.

    ẋ = f(x, z, u, p)      (ode)
    0 = g(x, z, u, p)      (alg)
    y = h(x, z, u, p)      (output)

``x`` holds the mode's independent states (one speed per rigid group plus every
non-motion state), ``z`` the algebraic variables the assembler could not eliminate
symbolically, ``u`` the plant inputs and ``p`` the parameters. ``signals`` evaluates
every named variable of every component (``"converter.pump.w"``); ``expand`` maps ``x``
to the mode-independent full state vector.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

__all__ = ["ModeDae"]


@dataclass(frozen=True)
class ModeDae:
    """Frozen DAE of one mode combination. Built by :meth:`Plant.dae`."""

    modes: tuple[tuple[str, str], ...]
    x_names: tuple[str, ...]
    z_names: tuple[str, ...]
    u_names: tuple[str, ...]
    p_names: tuple[str, ...]
    y_names: tuple[str, ...]
    signal_names: tuple[str, ...]
    guard_info: tuple[tuple[str, str, str], ...]  # (component, mode variable, target)
    x: ca.SX = field(repr=False)
    z: ca.SX = field(repr=False)
    u: ca.SX = field(repr=False)
    p: ca.SX = field(repr=False)
    ode_expr: ca.SX = field(repr=False)
    alg_expr: ca.SX = field(repr=False)
    output_expr: ca.SX = field(repr=False)
    signal_expr: ca.SX = field(repr=False)
    guard_expr: ca.SX = field(repr=False)
    expand_expr: ca.SX = field(repr=False)
    energy_expr: ca.SX = field(repr=False)
    energy_names: tuple[str, ...] = ()
    energy_component_expr: ca.SX = field(default_factory=lambda: ca.SX(0, 1), repr=False)
    reset_info: tuple[tuple[str, str, str], ...] = ()  # (component, mode variable, state path)
    reset_expr: ca.SX = field(default_factory=lambda: ca.SX(0, 1), repr=False)

    # -- named CasADi functions -----------------------------------------------------
    def _fn(self, name: str, out: ca.SX, out_name: str) -> ca.Function:
        return ca.Function(
            name, [self.x, self.z, self.u, self.p], [out], ["x", "z", "u", "p"], [out_name]
        )

    @property
    def f(self) -> ca.Function:
        """``ẋ = f(x, z, u, p)``."""
        return self._cached("f", lambda: self._fn("ode", self.ode_expr, "xdot"))

    @property
    def g(self) -> ca.Function:
        """``0 = g(x, z, u, p)``."""
        return self._cached("g", lambda: self._fn("alg", self.alg_expr, "residual"))

    @property
    def h(self) -> ca.Function:
        """``y = h(x, z, u, p)`` (the plant's real outputs)."""
        return self._cached("h", lambda: self._fn("output", self.output_expr, "y"))

    @property
    def signals(self) -> ca.Function:
        """Every named variable of the plant, in :attr:`signal_names` order."""
        return self._cached("signals", lambda: self._fn("signals", self.signal_expr, "s"))

    @property
    def guards(self) -> ca.Function:
        """Guard functions; each must stay ``>= 0`` while the mode lasts."""
        return self._cached("guards", lambda: self._fn("guards", self.guard_expr, "guard"))

    @property
    def energy(self) -> ca.Function:
        """``[kinetic, potential, dissipated power, supplied power]`` in J, J, W, W."""
        return self._cached("energy", lambda: self._fn("energy", self.energy_expr, "e"))

    @property
    def resets(self) -> ca.Function:
        """Values of the states reset on entering this mode (see ``Equations.reset``)."""
        return self._cached("resets", lambda: self._fn("resets", self.reset_expr, "values"))

    @property
    def energy_by_component(self) -> ca.Function:
        """``(4, n)`` matrix: rows kinetic J, potential J, dissipated W, supplied W; one
        column per component of :attr:`energy_names`."""

        def make() -> ca.Function:
            n = len(self.energy_names)
            out = ca.reshape(self.energy_component_expr, 4, n) if n else ca.SX(4, 0)
            return self._fn("energy_by_component", out, "e")

        return self._cached("energy_by_component", make)

    @property
    def expand(self) -> ca.Function:
        """Mode states -> full state vector (all declared states of all components)."""
        return self._cached(
            "expand",
            lambda: ca.Function("expand", [self.x, self.p], [self.expand_expr], ["x", "p"], ["xf"]),
        )

    def _cached(self, key: str, make) -> ca.Function:
        cache = self.__dict__.setdefault("_fn_cache", {})
        if key not in cache:
            cache[key] = make()
        return cache[key]

    # -- conveniences ------------------------------------------------------------------
    @property
    def is_ode(self) -> bool:
        """True when every algebraic variable was eliminated (an explicit ODE)."""
        return len(self.z_names) == 0

    @property
    def mode(self) -> dict[str, str]:
        """Mode values by path ``"<component>.<mode variable>"``."""
        return dict(self.modes)

    def dae_dict(self) -> dict[str, ca.SX]:
        """CasADi DAE dictionary ``{x, z, p, ode, alg}`` with ``p = [u; p]``."""
        return {
            "x": self.x,
            "z": self.z,
            "p": ca.vertcat(self.u, self.p),
            "ode": self.ode_expr,
            "alg": self.alg_expr,
        }

    def index_of(self, names: tuple[str, ...], name: str, what: str) -> int:
        """Position of ``name`` in ``names`` with an error naming the candidates."""
        try:
            return names.index(name)
        except ValueError:
            from ptctrl.errors import PtctrlError

            raise PtctrlError(f"unknown {what} '{name}'; known: {', '.join(names)}") from None

    def expand_matrix(self, p: np.ndarray) -> np.ndarray:
        """Jacobian of :attr:`expand` (constant in x for given parameters)."""
        jac = self._cached(
            "expand_jac",
            lambda: ca.Function(
                "expand_jac", [self.x, self.p], [ca.jacobian(self.expand_expr, self.x)]
            ),
        )
        return np.array(jac(np.zeros(len(self.x_names)), p))
