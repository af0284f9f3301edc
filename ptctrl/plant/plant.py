"""The frozen Plant: named DAEs per mode combination, parameters and mode bookkeeping."""

from __future__ import annotations

import itertools
from collections.abc import Hashable, Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ptctrl.errors import ModeError, ParameterError
from ptctrl.plant.assembly import Topology, assemble
from ptctrl.plant.component import Component, Mode, Parameter
from ptctrl.plant.dae import ModeDae

__all__ = ["ParameterInfo", "Plant"]


@dataclass(frozen=True)
class ParameterInfo:
    """A parameter of an assembled plant: its path and its declaration."""

    path: str
    component: str
    declaration: Parameter

    @property
    def unit(self) -> str:
        return self.declaration.unit

    @property
    def default(self) -> float | None:
        return self.declaration.default


class Plant:
    """An assembled plant. Create it with :class:`~ptctrl.plant.builder.PlantBuilder`.

    The plant is symbolic: parameters are CasADi symbols (``p``), so one compiled
    function serves every parameter value. :meth:`dae` returns the DAE of a mode
    combination, assembled on first use and cached.
    """

    def __init__(self, topology: Topology) -> None:
        self._topology = topology
        self._dae_cache: dict[tuple[tuple[str, str], ...], ModeDae] = {}
        self.components: dict[str, Component] = {c.name: c for c in topology.components}
        self.parameters: tuple[ParameterInfo, ...] = tuple(
            ParameterInfo(f"{c.name}.{k}", c.name, decl)
            for c in topology.components
            for k, decl in c.parameter_declarations().items()
        )
        self.input_names: tuple[str, ...] = tuple(p.path for p in topology.inputs)
        self.input_units: dict[str, str] = {p.path: p.unit for p in topology.inputs}
        self.state_names: tuple[str, ...] = tuple(n for n, _, _ in topology.full_states())
        self.state_start: np.ndarray = np.array([s for _, _, s in topology.full_states()])
        self.mode_variables: dict[str, Mode] = {
            f"{c.name}.{m.name}": m
            for c in topology.components
            for m in c.mode_declarations().values()
        }
        self._kinetic_hessian: ca.Function | None = None
        self._projections: dict[
            tuple[int, bytes], tuple[np.ndarray, np.ndarray, np.ndarray | None]
        ] = {}
        self._expansions: dict[tuple[int, bytes], tuple[np.ndarray, np.ndarray] | bool] = {}
        self._solver_caches: dict[Hashable, dict] = {}

    # -- modes -----------------------------------------------------------------------
    def default_modes(self) -> dict[str, str]:
        """Initial value of every mode variable."""
        return {k: m.initial for k, m in self.mode_variables.items()}

    def complete_modes(self, modes: Mapping[str, str] | None = None) -> dict[str, str]:
        """``modes`` filled up with defaults, validated."""
        out = self.default_modes()
        for key, value in (modes or {}).items():
            if key not in self.mode_variables:
                raise ModeError(
                    f"unknown mode variable '{key}'; known: {sorted(self.mode_variables)}"
                )
            if value not in self.mode_variables[key].values:
                raise ModeError(
                    f"{key}: unknown mode '{value}' "
                    f"(one of {list(self.mode_variables[key].values)})"
                )
            out[key] = value
        return out

    def mode_combinations(self) -> list[dict[str, str]]:
        """Every combination of mode values (can be many; assemble lazily)."""
        keys = list(self.mode_variables)
        values = [self.mode_variables[k].values for k in keys]
        return [dict(zip(keys, combo, strict=True)) for combo in itertools.product(*values)]

    def dae(self, modes: Mapping[str, str] | None = None) -> ModeDae:
        """The :class:`ModeDae` of a mode combination (defaults for unnamed variables)."""
        full = self.complete_modes(modes)
        key = tuple(sorted(full.items()))
        if key not in self._dae_cache:
            self._dae_cache[key] = assemble(self._topology, full)
        return self._dae_cache[key]

    # -- parameters ----------------------------------------------------------------------
    @property
    def parameter_names(self) -> tuple[str, ...]:
        return tuple(p.path for p in self.parameters)

    def parameter_vector(
        self, values: Mapping[str, float] | None = None, *, source: str = "overrides"
    ) -> np.ndarray:
        """Numeric parameter vector in :attr:`parameter_names` order.

        Parameters
        ----------
        values
            Values by path (``"J1.J"``), e.g. a :class:`~ptctrl.plant.parameters.ParameterSet`.
            Unnamed parameters take their declared defaults.
        source
            Where the values came from, for error messages (a file name).

        Raises
        ------
        ParameterError
            Unknown path, missing required value, non-finite or out-of-bounds value.
        """
        origin = dict(getattr(values, "origin", None) or {})
        values = dict(values or {})
        known = {p.path: p for p in self.parameters}
        for key in values:
            if key not in known:
                raise ParameterError(
                    f"{origin.get(key, source)}: unknown parameter '{key}' for this plant"
                    + _suggest(key, known)
                )
        out = np.empty(len(self.parameters))
        for i, info in enumerate(self.parameters):
            if info.path in values:
                value = float(values[info.path])
                where = origin.get(info.path, source)
            elif info.default is not None:
                value, where = float(info.default), "default"
            else:
                raise ParameterError(
                    f"{source}: missing parameter '{info.path}' [{info.unit}] "
                    f"({info.declaration.doc or 'no default'})"
                )
            reason = info.declaration.check(value)
            if reason:
                raise ParameterError(f"{where}: parameter '{info.path}': {reason}")
            out[i] = value
        return out

    def solver_cache(self, key: Hashable) -> dict:
        """A dict kept with the plant for a solver's per-mode compiled functions.

        Keyed by the solver's settings, so a later run with the same settings reuses
        what an earlier one built (integrators, guard functions) instead of loading or
        compiling them again.
        """
        return self._solver_caches.setdefault(key, {})

    # -- state mapping ---------------------------------------------------------------------
    def kinetic_metric(self, p: np.ndarray) -> np.ndarray:
        """Hessian of the declared kinetic energy in the full state vector."""
        if self._kinetic_hessian is None:
            xs = [sym for _, sym, _ in self._topology.full_states()]
            x = ca.vertcat(*xs) if xs else ca.SX(0, 1)
            kinetic = [ca.SX(0.0)]
            for comp in self._topology.components:
                modes = {
                    k.split(".", 1)[1]: v
                    for k, v in self.default_modes().items()
                    if k.split(".", 1)[0] == comp.name
                }
                kinetic.extend(comp.collect(modes).kinetic)
            psyms = ca.vertcat(*[s for _, s in self._topology.parameter_symbols()])
            energy = ca.sum1(ca.vertcat(*kinetic))
            self._kinetic_hessian = ca.Function(
                "kinetic_metric", [x, psyms], [ca.hessian(energy, x)[0]]
            )
        return np.array(self._kinetic_hessian(np.zeros(len(self.state_names)), p))

    def project_state(self, x_full: np.ndarray, dae: ModeDae, p: np.ndarray) -> np.ndarray:
        """Mode state closest to ``x_full`` in the kinetic-energy metric.

        For a newly locked clutch this conserves the generalized momentum of the new
        mode (a plastic impact); states carrying no kinetic energy keep their values
        exactly. For a consistent ``x_full`` the result reproduces it.
        """
        P, T, selection = self._projection_entry(dae, p)
        if selection is not None:
            # a consistent state (e.g. a locked clutch that starts to slip) is taken over
            # bit for bit: the metric's projection is exact only to its conditioning (a
            # car's mass against a pump's inertia: 1e-10 relative), and a slip of 1e-8 rad/s
            # out of nothing crosses the guards
            x = x_full[selection]
            if np.all(np.abs(T @ x - x_full) <= 1e-12 * (1.0 + np.abs(x_full))):
                return x.copy()
        return P @ x_full

    def _projection_entry(
        self, dae: ModeDae, p: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(projection matrix, expansion matrix, selection rows) of a mode, cached."""
        key = (id(dae), p.tobytes())
        entry = self._projections.get(key)
        if entry is None:
            T = dae.expand_matrix(p)
            entry = (self._projection_matrix(dae, p), T, _selection(T))
            if len(self._projections) > 512:  # long hybrid runs: bounded memory
                self._projections.clear()
            self._projections[key] = entry
        return entry

    def expand_state(self, x: np.ndarray, dae: ModeDae, p: np.ndarray) -> np.ndarray:
        """Full state of the mode state ``x`` (``dae.expand``) by the mode's affine map:
        merged shafts are fixed ratios of the kept ones, so an event pays a matrix product
        instead of a CasADi call. A mode that expands nonlinearly keeps the function."""
        key = (id(dae), p.tobytes())
        affine = self._expansions.get(key)
        if affine is None:
            T = self._projection_entry(dae, p)[1]
            offset = np.array(dae.expand(np.zeros(x.size), p)).ravel()
            exact = np.array(dae.expand(x, p)).ravel()
            affine = (T, offset) if np.allclose(T @ x + offset, exact, rtol=1e-12) else False
            if len(self._expansions) > 512:  # long hybrid runs: bounded memory
                self._expansions.clear()
            self._expansions[key] = affine
        if affine is False:
            return np.array(dae.expand(x, p)).ravel()
        T, offset = affine  # type: ignore[misc]
        return T @ x + offset

    def _projection_matrix(self, dae: ModeDae, p: np.ndarray) -> np.ndarray:
        """The linear map ``x_full -> x`` of :meth:`project_state` (per mode and ``p``)."""
        T = dae.expand_matrix(p)
        W = self.kinetic_metric(p)
        massless = np.where(np.abs(np.diag(W)) <= 0.0)[0]
        n = T.shape[1]
        # minimise ½(Tx - xf)ᵀW(Tx - xf) s.t. (Tx - xf)_i = 0 for massless rows: the
        # minimum-norm solution of the KKT system, linear in xf
        E = T[massless, :]
        kkt = np.block([[T.T @ W @ T, E.T], [E, np.zeros((len(massless), len(massless)))]])
        B = np.vstack([T.T @ W, np.eye(len(self.state_names))[massless, :]])
        return (np.linalg.pinv(kkt) @ B)[:n]

    def state_dict(self, x_full: np.ndarray) -> dict[str, float]:
        """Full state vector as a name -> value dict."""
        return dict(zip(self.state_names, map(float, x_full), strict=True))

    def full_state(self, values: Mapping[str, float] | None = None) -> np.ndarray:
        """Full state vector from declared starts, overridden by ``values`` (by path)."""
        x = self.state_start.astype(float).copy()
        for key, value in (values or {}).items():
            if key not in self.state_names:
                raise ParameterError(f"unknown state '{key}'; known: {', '.join(self.state_names)}")
            x[self.state_names.index(key)] = float(value)
        return x

    def unit_of(self, path: str) -> str | None:
        """SI unit of a state, algebraic variable, port, port variable or input.

        Parameters
        ----------
        path
            ``"converter.w_p"`` (a declared variable), ``"converter.pump.w"`` (a flange's
            across variable; ``tau``/``f`` its through variable), ``"engine.fuel_rate"``
            (a signal port), ``"pump_torque.tau"`` (an input).

        Returns
        -------
        str or None
            The declared unit, ``None`` when the path names nothing that declares one.
        """
        if path in self.input_units:
            return self.input_units[path]
        component, _, rest = path.partition(".")
        comp = self.components.get(component)
        if comp is None:
            return None
        if rest in comp.variables:
            return comp.variables[rest].unit
        port_name, _, var = rest.partition(".")
        port = comp.ports.get(port_name)
        if port is None:
            return None
        if not var:
            return getattr(port, "unit", None)
        if var in ("w", "v"):
            return getattr(port, "across_unit", None)
        if var in ("tau", "f"):
            return getattr(port, "through_unit", None)
        return None

    def __repr__(self) -> str:
        return (
            f"Plant({len(self.components)} components, {len(self.state_names)} states, "
            f"{len(self.input_names)} inputs, {len(self.mode_variables)} mode variables)"
        )


def _selection(T: np.ndarray) -> np.ndarray | None:
    """Rows of the full state that copy each mode state (``T[i] = e_j``), if every mode
    state has one; None otherwise."""
    rows = []
    for j in range(T.shape[1]):
        unit = np.flatnonzero((T[:, j] == 1.0) & (np.count_nonzero(T, axis=1) == 1))
        if unit.size == 0:
            return None
        rows.append(unit[0])
    return np.array(rows, dtype=int)


def _suggest(key: str, known: Mapping[str, object]) -> str:
    import difflib

    close = difflib.get_close_matches(key, list(known), n=3)
    return f" (did you mean {', '.join(close)}?)" if close else ""
