"""Components: parameters, variables, modes and equations in CasADi symbols.

A component is a small class: it declares its :class:`Parameter` s as class attributes,
creates its ports and variables in ``__init__`` and writes its equations in
:meth:`Component.equations`. Inside ``equations`` a parameter attribute evaluates to the
parameter's CasADi symbol, so equations read as written on paper::

    class Inertia(Component):
        J = Parameter("kg*m^2", default=1.0, lower=0.0, positive=True)

        def __init__(self, name):
            super().__init__(name)
            self.flange_a = self.add_flange("flange_a")
            self.w = self.add_state("w", "rad/s", motion=True)

        def equations(self, eq):
            eq.rigid(self.flange_a.w, self.w)
            eq.add(self.J * eq.der(self.w) - self.flange_a.tau)

Rigid kinematic relations between speeds (``a = ratio * b``) are declared with
:meth:`Equations.rigid` rather than written as residuals: the assembler uses them to
merge rigidly coupled inertias into one state (see :mod:`ptctrl.plant.assembly`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, overload

import casadi as ca

from ptctrl.errors import AssemblyError, ModeError, ParameterError
from ptctrl.plant.connectors import Flange, Port, RealInput, RealOutput, TFlange

__all__ = ["Component", "Equations", "Mode", "Parameter", "Variable"]


@dataclass(frozen=True)
class Parameter:
    """Declaration of a numeric component parameter.

    Parameters
    ----------
    unit
        SI unit of the value (``"kg*m^2"``, ``"rad"``, ``"1"`` for dimensionless).
    default
        Value used when a parameter set does not give one; ``None`` makes it required.
    lower, upper
        Inclusive bounds checked when values are resolved.
    positive
        Require a value strictly greater than zero (inertias, areas, radii).
    doc
        One line saying what the parameter is.
    """

    unit: str
    default: float | None = None
    lower: float = -math.inf
    upper: float = math.inf
    positive: bool = False
    doc: str = ""
    name: str = field(default="", compare=False)

    def __set_name__(self, owner: type, name: str) -> None:
        object.__setattr__(self, "name", name)

    @overload
    def __get__(self, instance: None, owner: type) -> Parameter: ...
    @overload
    def __get__(self, instance: Component, owner: type) -> ca.SX: ...
    def __get__(self, instance: Component | None, owner: type) -> Parameter | ca.SX:
        if instance is None:
            return self
        return instance._parameter_symbol(self.name)

    def required_default(self) -> float:
        """The declared default [``unit``], for code that needs this parameter's value
        without a parameter set (a rig's steady state, a CLI's limit check).

        Raises
        ------
        ParameterError
            The parameter declares no default.
        """
        if self.default is None:
            raise ParameterError(f"parameter '{self.name}' [{self.unit}] declares no default")
        return float(self.default)

    def check(self, value: float) -> str | None:
        """Return a reason why ``value`` is not admissible, or ``None``."""
        if not math.isfinite(value):
            return f"value {value!r} is not finite"
        if self.positive and value <= 0.0:
            return f"value {value!r} must be > 0 [{self.unit}]"
        if value < self.lower:
            return f"value {value!r} is below the lower bound {self.lower!r} [{self.unit}]"
        if value > self.upper:
            return f"value {value!r} is above the upper bound {self.upper!r} [{self.unit}]"
        return None


@dataclass(eq=False)
class Variable:
    """A state or algebraic variable of a component, named by its path."""

    owner: Component
    name: str
    unit: str
    kind: str  # "state" | "algebraic"
    start: float = 0.0
    motion: bool = False
    doc: str = ""
    sym: ca.SX = field(init=False)

    def __post_init__(self) -> None:
        self.sym = ca.SX.sym(self.path)

    @property
    def path(self) -> str:
        return f"{self.owner.name}.{self.name}"


@dataclass(frozen=True)
class Mode:
    """A discrete mode variable of a component.

    Parameters
    ----------
    name
        Mode variable name (path ``"<component>.<name>"``).
    values
        Admissible values, e.g. ``("stuck", "slip_forward", "slip_backward")``.
    initial
        Value used when the user gives none.
    commanded
        ``True`` for modes set from outside (a gear number), which have no guards.
    """

    name: str
    values: tuple[str, ...]
    initial: str
    commanded: bool = False


@dataclass(frozen=True)
class Guard:
    """``expr >= 0`` holds while the mode lasts; crossing below zero switches to ``target``."""

    expr: ca.SX
    mode: str
    target: str
    owner: str


class Equations:
    """What a component's ``equations`` method writes into, for one mode combination."""

    def __init__(self, component: Component, modes: dict[str, str]) -> None:
        self.component = component
        self.modes = modes
        self.residuals: list[ca.SX] = []
        self.rigid_links: list[tuple[ca.SX, ca.SX | None, ca.SX | float]] = []
        self.guards: list[Guard] = []
        self.resets: list[tuple[str, str, ca.SX, ca.SX]] = []  # (mode var, state path, sym, value)
        self.kinetic: list[ca.SX] = []
        self.potential: list[ca.SX] = []
        self.dissipated: list[ca.SX] = []
        self.supplied: list[ca.SX] = []

    def der(self, state: Variable | ca.SX) -> ca.SX:
        """Time derivative of one of this component's states."""
        return self.component.der_symbol(state)

    def add(self, *residuals: ca.SX) -> None:
        """Add equations ``0 = residual`` (scalars or column vectors)."""
        for r in residuals:
            r = ca.SX(r)
            self.residuals.extend(ca.vertsplit(r) if r.numel() > 1 else [r])

    def rigid(self, a: ca.SX, b: ca.SX, ratio: ca.SX | float = 1.0) -> None:
        """Rigid kinematic link ``a = ratio * b`` between two speeds (or velocities).

        ``ratio`` may depend on parameters only. Speeds are flange across variables or
        states declared with ``motion=True``.
        """
        self.rigid_links.append((a, b, ratio))

    def ground(self, a: ca.SX) -> None:
        """Rigid kinematic link ``a = 0`` (a shaft held by the housing)."""
        self.rigid_links.append((a, None, 0.0))

    def output(self, port: RealOutput, value: ca.SX) -> None:
        """Set the value of one of this component's real outputs."""
        self.add(port.sym - value)

    def guard(self, expr: ca.SX, mode: str, target: str) -> None:
        """While in the current mode ``expr >= 0``; when it crosses below zero, the mode
        variable ``mode`` switches to ``target``."""
        declared = self.component.mode_declarations()
        if mode not in declared:
            raise ModeError(f"{self.component.name}: guard on unknown mode '{mode}'")
        if target not in declared[mode].values:
            raise ModeError(f"{self.component.name}.{mode}: unknown target mode '{target}'")
        self.guards.append(Guard(ca.SX(expr), mode, target, self.component.name))

    def reset(self, mode: str, state: Variable, value: ca.SX) -> None:
        """On entering the current value of mode variable ``mode``, set ``state := value``.

        ``value`` is evaluated at the switching instant (with the new mode's equations) —
        a discrete update such as latching the engine speed once per cycle or the trapped
        mass at intake-valve closing. Only non-motion states may be reset (speeds change
        only through the momentum-conserving projection).
        """
        if mode not in self.component.mode_declarations():
            raise ModeError(f"{self.component.name}: reset on unknown mode '{mode}'")
        var = self.component._find_state(state)
        if var.motion:
            raise ModeError(f"{var.path}: motion states cannot be reset at events")
        self.resets.append((mode, var.path, var.sym, ca.SX(value)))

    def energy(
        self,
        *,
        kinetic: ca.SX | None = None,
        potential: ca.SX | None = None,
        dissipated: ca.SX | None = None,
        supplied: ca.SX | None = None,
    ) -> None:
        """Declare stored energy [J] and power flows [W] for energy accounting.

        ``kinetic`` must be a quadratic form in the component's speed-like states (it
        sets the momentum metric used at mode switches); ``dissipated`` is power turned
        to heat (>= 0), ``supplied`` power fed in from outside the mechanical network.
        """
        for target, value in (
            (self.kinetic, kinetic),
            (self.potential, potential),
            (self.dissipated, dissipated),
            (self.supplied, supplied),
        ):
            if value is not None:
                target.append(ca.SX(value))


class Component:
    """Base class of every plant component.

    Subclasses declare :class:`Parameter` class attributes, add ports and variables in
    ``__init__`` and implement :meth:`equations`. Names must be valid identifiers; they
    become the first element of every signal path (``"converter.pump.w"``).
    """

    modes_declared: ClassVar[Sequence[Mode]] = ()

    def __init__(self, name: str) -> None:
        if not name.isidentifier():
            raise AssemblyError(f"component name {name!r} is not a valid identifier")
        self.name = name
        self.ports: dict[str, Port] = {}
        self.variables: dict[str, Variable] = {}
        self._param_symbols: dict[str, ca.SX] = {}
        self._der_symbols: dict[str, ca.SX] = {}
        self._modes: dict[str, Mode] = {m.name: m for m in type(self).modes_declared}

    # -- declarations ------------------------------------------------------------
    @classmethod
    def parameter_declarations(cls) -> dict[str, Parameter]:
        """All :class:`Parameter` s of the class, in declaration order (bases first)."""
        out: dict[str, Parameter] = {}
        for klass in reversed(cls.__mro__):
            for key, value in vars(klass).items():
                if isinstance(value, Parameter):
                    out[key] = value
        return out

    def mode_declarations(self) -> dict[str, Mode]:
        """The component's mode variables."""
        return dict(self._modes)

    def add_mode(self, mode: Mode) -> None:
        """Declare a mode variable on this instance (for modes that depend on options)."""
        self._modes[mode.name] = mode

    def _add_port(self, port: Port) -> Any:
        if port.name in self.ports or port.name in self.variables:
            raise AssemblyError(f"{self.name}: duplicate port/variable name '{port.name}'")
        self.ports[port.name] = port
        return port

    def add_flange(self, name: str, *, optional: bool = False) -> Flange:
        """Add a rotational flange (``optional``: unconnected means zero torque)."""
        return self._add_port(Flange(self, name, optional))

    def add_tflange(self, name: str, *, optional: bool = False) -> TFlange:
        """Add a translational flange."""
        return self._add_port(TFlange(self, name, optional))

    def add_input(self, name: str, unit: str = "1") -> RealInput:
        """Add a real signal input."""
        return self._add_port(RealInput(self, name, False, unit))

    def add_output(self, name: str, unit: str = "1") -> RealOutput:
        """Add a real signal output."""
        return self._add_port(RealOutput(self, name, True, unit))

    def add_state(
        self, name: str, unit: str, *, start: float = 0.0, motion: bool = False, doc: str = ""
    ) -> Variable:
        """Add a differential state; ``motion=True`` for speeds/velocities of masses."""
        return self._add_variable(Variable(self, name, unit, "state", start, motion, doc))

    def add_algebraic(self, name: str, unit: str, *, doc: str = "") -> Variable:
        """Add an algebraic variable."""
        return self._add_variable(Variable(self, name, unit, "algebraic", 0.0, False, doc))

    def _add_variable(self, var: Variable) -> Variable:
        if var.name in self.ports or var.name in self.variables:
            raise AssemblyError(f"{self.name}: duplicate port/variable name '{var.name}'")
        self.variables[var.name] = var
        return var

    # -- symbols -----------------------------------------------------------------
    def _parameter_symbol(self, name: str) -> ca.SX:
        if name not in self._param_symbols:
            self._param_symbols[name] = ca.SX.sym(f"{self.name}.{name}")
        return self._param_symbols[name]

    def parameter_symbols(self) -> dict[str, ca.SX]:
        """Symbols of every declared parameter, keyed by parameter name."""
        return {k: self._parameter_symbol(k) for k in self.parameter_declarations()}

    def der_symbol(self, state: Variable | ca.SX) -> ca.SX:
        """The symbol of the time derivative of one of this component's states.

        The same symbol at every call: the equations use it through :meth:`Equations.der`,
        the assembly solves for it.
        """
        var = self._find_state(state)
        if var.name not in self._der_symbols:
            self._der_symbols[var.name] = ca.SX.sym(f"der({var.path})")
        return self._der_symbols[var.name]

    def _find_state(self, state: Variable | ca.SX) -> Variable:
        if isinstance(state, Variable):
            if state.owner is self and state.kind == "state":
                return state
        else:
            for var in self.variables.values():
                if var.kind == "state" and ca.is_equal(var.sym, state):
                    return var
        raise AssemblyError(f"{self.name}: der() of something that is not one of its states")

    def states(self) -> list[Variable]:
        """Declared states in declaration order."""
        return [v for v in self.variables.values() if v.kind == "state"]

    def algebraics(self) -> list[Variable]:
        """Declared algebraic variables in declaration order."""
        return [v for v in self.variables.values() if v.kind == "algebraic"]

    # -- behaviour ---------------------------------------------------------------
    def equations(self, eq: Equations) -> None:
        """Write the component's equations for the mode combination in ``eq.modes``."""
        raise NotImplementedError(f"{type(self).__name__} does not define equations()")

    def collect(self, modes: dict[str, str]) -> Equations:
        """Run :meth:`equations` for ``modes`` (this component's mode values)."""
        for key, value in modes.items():
            decl = self._modes.get(key)
            if decl is None:
                raise ModeError(f"{self.name} has no mode variable '{key}'")
            if value not in decl.values:
                raise ModeError(
                    f"{self.name}.{key}: unknown mode '{value}' (one of {list(decl.values)})"
                )
        eq = Equations(self, modes)
        self.equations(eq)
        return eq

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"
