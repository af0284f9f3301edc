"""From components and connections to the DAE of one mode combination.

Steps, each in its own function:

1. *collect*: each component writes its equations for its current mode; nodes add
   ``Σ τ = 0``, signal connections add ``u = y``;
2. *kinematic reduction*: rigid links merge speeds into groups
   (:mod:`ptctrl.plant.kinematics`); each group with an inertia keeps one state, a
   massless group one algebraic speed, a grounded group none. Rigidly coupled inertias
   thus never produce an index-2 DAE, and no inertia is ever lumped by hand;
3. *structural check*: the remaining system in the unknowns (ẋ, algebraics) must be
   square and structurally regular; otherwise an :class:`AssemblyError` names the
   components of the over- or under-determined part;
4. *block-triangular elimination*: blocks that are linear in their unknowns (torque
   balances, gear and node relations, mass-matrix rows) are solved symbolically; the
   rest stay algebraic variables ``z`` of an index-1 DAE.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

from ptctrl.errors import AssemblyError
from ptctrl.plant import structure
from ptctrl.plant.component import Component, Guard
from ptctrl.plant.connectors import Port, RealInput
from ptctrl.plant.dae import ModeDae
from ptctrl.plant.kinematics import KinematicGroup, RigidLink, group_speeds

__all__ = ["Topology", "assemble"]

MAX_SYMBOLIC_BLOCK = 24


@dataclass(frozen=True)
class Topology:
    """What the builder hands over: components, flange nodes and signal links."""

    components: tuple[Component, ...]
    nodes: tuple[tuple[Port, ...], ...]
    signal_links: tuple[tuple[Port, Port], ...]  # (output, input)
    inputs: tuple[RealInput, ...]

    def full_states(self) -> list[tuple[str, ca.SX, float]]:
        return [(v.path, v.sym, v.start) for c in self.components for v in c.states()]

    def parameter_symbols(self) -> list[tuple[str, ca.SX]]:
        return [
            (f"{c.name}.{k}", s) for c in self.components for k, s in c.parameter_symbols().items()
        ]


@dataclass
class _Equation:
    expr: ca.SX
    owner: str


def assemble(topology: Topology, modes: dict[str, str]) -> ModeDae:
    """Assemble the DAE of ``topology`` in the mode combination ``modes``.

    Parameters
    ----------
    topology
        Components and connections from :class:`~ptctrl.plant.builder.PlantBuilder`.
    modes
        Mode value for every mode variable, keyed ``"<component>.<mode>"``.
    """
    eqs, links, guards, energy, resets = _collect(topology, modes)
    speeds, motion_states = _speed_variables(topology)
    groups = group_speeds(speeds, links)
    subs_from, subs_to, x_syms, x_names, z_speed, expand = _reduce(topology, groups, motion_states)
    dae = _eliminate(
        topology,
        modes,
        eqs,
        guards,
        energy,
        subs_from,
        subs_to,
        x_syms,
        x_names,
        z_speed,
        expand,
        resets,
    )
    return dae


# -- 1. collect ------------------------------------------------------------------------
def _collect(topology: Topology, modes: dict[str, str]):
    eqs: list[_Equation] = []
    links: list[RigidLink] = []
    guards: list[Guard] = []
    resets: list[tuple[str, str, str, ca.SX, ca.SX]] = []
    energy: dict[str, list[ca.SX]] = {}  # component -> [kinetic, potential, dissipated, supplied]
    for comp in topology.components:
        own = {k.split(".", 1)[1]: v for k, v in modes.items() if k.split(".", 1)[0] == comp.name}
        eq = comp.collect(own)
        eqs.extend(_Equation(r, comp.name) for r in eq.residuals)
        for a, b, ratio in eq.rigid_links:
            links.append(RigidLink(a, b, ca.SX(ratio), comp.name))
        guards.extend(eq.guards)
        resets.extend((comp.name, *r) for r in eq.resets)
        kinds = (eq.kinetic, eq.potential, eq.dissipated, eq.supplied)
        energy[comp.name] = [ca.sum1(ca.vertcat(*k)) if k else ca.SX(0.0) for k in kinds]
    connected: set[int] = set()
    for node in topology.nodes:
        label = "node(" + ", ".join(p.path for p in node) + ")"
        first = node[0]
        for other in node[1:]:
            links.append(RigidLink(other.across, first.across, ca.SX(1.0), label))  # type: ignore[attr-defined]
        eqs.append(_Equation(ca.sum1(ca.vertcat(*[p.through for p in node])), label))  # type: ignore[attr-defined]
        connected.update(id(p) for p in node)
    for comp in topology.components:
        for port in comp.ports.values():
            if hasattr(port, "through") and id(port) not in connected:
                # optional flange left free: zero torque, its speed follows the component
                eqs.append(_Equation(port.through, port.path))
    for out, inp in topology.signal_links:
        eqs.append(_Equation(inp.sym - out.sym, f"{out.path} -> {inp.path}"))  # type: ignore[attr-defined]
    return eqs, links, guards, energy, resets


def _speed_variables(topology: Topology) -> tuple[list[ca.SX], set[str]]:
    speeds: list[ca.SX] = []
    motion: set[str] = set()
    for comp in topology.components:
        for var in comp.states():
            if var.motion:
                speeds.append(var.sym)
                motion.add(var.sym.name())
        for port in comp.ports.values():
            if hasattr(port, "across"):
                speeds.append(port.across)
    return speeds, motion


# -- 2. kinematic reduction ---------------------------------------------------------------
def _reduce(topology: Topology, groups: list[KinematicGroup], motion_states: set[str]):
    """Substitutions speed -> coefficient * representative, der(state) likewise."""
    der_of = {v.sym.name(): c.der_symbol(v) for c in topology.components for v in c.states()}
    subs_from: list[ca.SX] = []
    subs_to: list[ca.SX] = []
    z_speed: list[tuple[str, ca.SX]] = []
    rep_of_state: dict[str, ca.SX] = {}
    xdict: dict[str, ca.SX] = {}
    for g in groups:
        for coeff in g.coefficients:
            if ca.depends_on(coeff, _all_variable_symbols(topology)):
                raise AssemblyError(
                    f"rigid ratio in {sorted(g.owners)} depends on a variable; "
                    "ratios may depend on parameters only"
                )
        states_in = [i for i, m in enumerate(g.members) if m.name() in motion_states]
        if g.grounded:
            for m in g.members:
                subs_from.append(m)
                subs_to.append(ca.SX(0.0))
                if m.name() in der_of:
                    subs_from.append(der_of[m.name()])
                    subs_to.append(ca.SX(0.0))
                    rep_of_state[m.name()] = ca.SX(0.0)
            continue
        if states_in:
            i_rep = states_in[0]
            rep = g.members[i_rep]
            c_rep = g.coefficients[i_rep]
            xdict[rep.name()] = rep
            g.representative, g.representative_is_state = rep, True
            for m, c in zip(g.members, g.coefficients, strict=True):
                if m is rep:
                    continue
                factor = ca.simplify(c / c_rep)
                subs_from.append(m)
                subs_to.append(factor * rep)
                if m.name() in der_of:
                    subs_from.append(der_of[m.name()])
                    subs_to.append(factor * der_of[rep.name()])
                    rep_of_state[m.name()] = factor * rep
        else:
            root = g.members[0]
            c_root = g.coefficients[0]
            g.representative = root
            z_speed.append((root.name(), root))
            for m, c in zip(g.members[1:], g.coefficients[1:], strict=True):
                subs_from.append(m)
                subs_to.append(ca.simplify(c / c_root) * root)
    x_syms: list[ca.SX] = []
    x_names: list[str] = []
    expand: list[ca.SX] = []
    for path, sym, _start in topology.full_states():
        name = sym.name()
        if name in motion_states:
            if name in xdict:
                x_syms.append(sym)
                x_names.append(path)
                expand.append(sym)
            else:
                expand.append(rep_of_state[name])
        else:
            x_syms.append(sym)
            x_names.append(path)
            expand.append(sym)
    return subs_from, subs_to, x_syms, x_names, z_speed, expand


def _all_variable_symbols(topology: Topology) -> ca.SX:
    syms: list[ca.SX] = []
    for comp in topology.components:
        syms.extend(v.sym for v in comp.variables.values())
        for port in comp.ports.values():
            if hasattr(port, "across"):
                syms.extend([port.across, port.through])  # type: ignore[attr-defined]
            else:
                syms.append(port.sym)  # type: ignore[attr-defined]
    return ca.vertcat(*syms)


# -- 3./4. structure and elimination -------------------------------------------------------
def _eliminate(
    topology,
    modes,
    eqs,
    guards,
    energy,
    subs_from,
    subs_to,
    x_syms,
    x_names,
    z_speed,
    expand,
    resets,
):
    sub_from = ca.vertcat(*subs_from) if subs_from else ca.SX(0, 1)
    sub_to = ca.vertcat(*subs_to) if subs_to else ca.SX(0, 1)

    def substitute(exprs: Sequence[ca.SX]) -> list[ca.SX]:
        if not exprs:
            return []
        stacked = ca.vertcat(*exprs)
        if subs_from:
            stacked = ca.substitute(stacked, sub_from, sub_to)
        return ca.vertsplit(stacked) if stacked.numel() > 1 else [stacked]

    residuals = substitute([e.expr for e in eqs])
    owners = [e.owner for e in eqs]

    # unknowns: derivatives of the mode's states, then algebraic variables
    der_of = {v.sym.name(): c.der_symbol(v) for c in topology.components for v in c.states()}
    unknowns: list[ca.SX] = [der_of[s.name()] for s in x_syms]
    unknown_names: list[str] = [f"der({n})" for n in x_names]
    input_ids = {id(p) for p in topology.inputs}
    for comp in topology.components:
        for port in comp.ports.values():
            if hasattr(port, "through"):
                unknowns.append(port.through)
                unknown_names.append(port.through.name())
            elif id(port) not in input_ids:
                unknowns.append(port.sym)
                unknown_names.append(port.path)
        for var in comp.algebraics():
            unknowns.append(var.sym)
            unknown_names.append(var.path)
    for name, sym in z_speed:
        unknowns.append(sym)
        unknown_names.append(name)

    _check_structure(residuals, owners, unknowns, unknown_names)

    # block-triangular elimination
    incidence = _incidence(residuals, unknowns)
    row_match = structure.match(incidence, len(unknowns))
    blocks = structure.block_triangular_order(incidence, row_match)
    solved_syms: list[ca.SX] = []
    solved_vals: list[ca.SX] = []
    z_syms: list[ca.SX] = []
    z_names: list[str] = []
    alg: list[ca.SX] = []
    for block in blocks:
        cols = [int(row_match[r]) for r in block]
        vars_ = ca.vertcat(*[unknowns[c] for c in cols])
        res = ca.vertcat(*[residuals[r] for r in block])
        if solved_syms:
            res = ca.substitute(res, ca.vertcat(*solved_syms), ca.vertcat(*solved_vals))
        jac = ca.jacobian(res, vars_)
        if len(block) <= MAX_SYMBOLIC_BLOCK and not ca.depends_on(jac, vars_):
            rhs = -ca.substitute(res, vars_, ca.SX.zeros(vars_.shape))
            sol = rhs / jac if len(block) == 1 else _gauss_solve(jac, rhs)
            solved_syms.extend(ca.vertsplit(vars_))
            solved_vals.extend(ca.vertsplit(sol) if sol.numel() > 1 else [sol])
        else:
            z_syms.extend(ca.vertsplit(vars_))
            z_names.extend(unknown_names[c] for c in cols)
            alg.extend(ca.vertsplit(res) if res.numel() > 1 else [res])

    solved_from = ca.vertcat(*solved_syms) if solved_syms else ca.SX(0, 1)
    solved_to = ca.vertcat(*solved_vals) if solved_vals else ca.SX(0, 1)

    def resolve(exprs: Sequence[ca.SX]) -> ca.SX:
        out = ca.vertcat(*substitute(list(exprs))) if exprs else ca.SX(0, 1)
        if solved_syms and out.numel():
            out = ca.substitute(out, solved_from, solved_to)
        return out

    # z variables that are derivatives: ẋ = z
    ode = resolve([der_of[s.name()] for s in x_syms])
    alg_expr = resolve(alg) if alg else ca.SX(0, 1)

    signal_names, signal_syms = _signal_symbols(topology)
    signals = resolve(signal_syms)
    outputs, output_names = [], []
    for comp in topology.components:
        for port in comp.ports.values():
            if port.__class__.__name__ == "RealOutput":
                outputs.append(port.sym)
                output_names.append(port.path)
    y = resolve(outputs)
    guard_expr = resolve([g.expr for g in guards])
    for _owner, _mode, path, _sym, _value in resets:
        if path not in x_names:
            raise AssemblyError(f"reset of '{path}', which is not a state of this mode")
    reset_expr = resolve([value for *_, value in resets])
    energy_names = tuple(energy)
    per_component = resolve([e for name in energy_names for e in energy[name]])
    if energy_names:
        energy_expr = ca.sum2(ca.reshape(per_component, 4, len(energy_names)))
    else:
        energy_expr = ca.SX.zeros(4, 1)

    u_syms = [p.sym for p in topology.inputs]
    p_list = topology.parameter_symbols()
    x = ca.vertcat(*x_syms) if x_syms else ca.SX(0, 1)
    z = ca.vertcat(*z_syms) if z_syms else ca.SX(0, 1)
    u = ca.vertcat(*u_syms) if u_syms else ca.SX(0, 1)
    p = ca.vertcat(*[s for _, s in p_list]) if p_list else ca.SX(0, 1)
    _check_free_symbols(ca.vertcat(ode, alg_expr, signals), ca.vertcat(x, z, u, p))
    return ModeDae(
        modes=tuple(sorted(modes.items())),
        x_names=tuple(x_names),
        z_names=tuple(z_names),
        u_names=tuple(pt.path for pt in topology.inputs),
        p_names=tuple(n for n, _ in p_list),
        y_names=tuple(output_names),
        signal_names=tuple(signal_names),
        guard_info=tuple((g.owner, g.mode, g.target) for g in guards),
        x=x,
        z=z,
        u=u,
        p=p,
        ode_expr=ode,
        alg_expr=alg_expr,
        output_expr=y,
        signal_expr=signals,
        guard_expr=guard_expr,
        expand_expr=ca.vertcat(*expand) if expand else ca.SX(0, 1),
        energy_expr=energy_expr,
        energy_names=energy_names,
        energy_component_expr=per_component,
        reset_info=tuple((owner, mode, path) for owner, mode, path, _s, _v in resets),
        reset_expr=reset_expr,
    )


def _incidence(residuals: list[ca.SX], unknowns: list[ca.SX]) -> list[list[int]]:
    if not residuals:
        return []
    sp = ca.jacobian_sparsity(ca.vertcat(*residuals), ca.vertcat(*unknowns))
    rows: list[list[int]] = [[] for _ in residuals]
    for r, c in zip(*sp.get_triplet(), strict=True):
        rows[r].append(c)
    return rows


def _check_structure(residuals, owners, unknowns, unknown_names) -> None:
    n_eq, n_var = len(residuals), len(unknowns)
    incidence = _incidence(residuals, unknowns)
    row_match = structure.match(incidence, n_var)
    unmatched_rows = [r for r, c in enumerate(row_match) if c < 0]
    matched_cols = {int(c) for c in row_match if c >= 0}
    unmatched_cols = [c for c in range(n_var) if c not in matched_cols]
    if not unmatched_rows and not unmatched_cols:
        return
    parts = []
    if unmatched_rows:
        rows = structure.overdetermined_rows(incidence, row_match, n_var)
        who = sorted({owners[r] for r in rows})
        parts.append(
            f"over-determined: the equations of {who} constrain the same variables more than "
            "once (e.g. two speed sources or a source and a ground on one rigid node)"
        )
    if unmatched_cols:
        cols = structure.underdetermined_cols(incidence, row_match, n_var)
        names = sorted(unknown_names[c] for c in cols)
        parts.append(f"under-determined: nothing determines {names}")
    raise AssemblyError(
        f"structurally singular plant ({n_eq} equations, {n_var} unknowns): " + "; ".join(parts)
    )


def _signal_symbols(topology: Topology) -> tuple[list[str], list[ca.SX]]:
    names: list[str] = []
    syms: list[ca.SX] = []
    for comp in topology.components:
        for port in comp.ports.values():
            if hasattr(port, "across"):
                names += [port.across.name(), port.through.name()]  # type: ignore[attr-defined]
                syms += [port.across, port.through]  # type: ignore[attr-defined]
            else:
                names.append(port.path)
                syms.append(port.sym)  # type: ignore[attr-defined]
        for var in comp.variables.values():
            names.append(var.path)
            syms.append(var.sym)
    return names, syms


def _check_free_symbols(expr: ca.SX, allowed: ca.SX) -> None:
    free = ca.symvar(expr)
    allowed_names = {s.name() for s in ca.symvar(allowed)}
    stray = sorted({s.name() for s in free} - allowed_names)
    if stray:
        raise AssemblyError(f"variables left undetermined after assembly: {stray}")


def _gauss_solve(a: ca.SX, b: ca.SX) -> ca.SX:
    """Symbolic Gaussian elimination with structural pivoting.

    Blocks of mechanical networks are small and sparse; unlike CasADi's symbolic QR this
    keeps the expressions short (``(J1 + J2/n²)``-like pivots) and exact.
    """
    n = a.shape[0]
    rows = [[a[i, j] for j in range(n)] for i in range(n)]
    rhs = [b[i] for i in range(n)]
    order: list[int] = []
    remaining = list(range(n))
    for k in range(n):
        candidates = [i for i in remaining if not rows[i][k].is_zero()]
        if not candidates:
            raise AssemblyError("singular linear block during elimination")
        # prefer the sparsest pivot row, then a constant pivot
        piv = min(
            candidates,
            key=lambda i: (sum(not e.is_zero() for e in rows[i]), not rows[i][k].is_constant()),
        )
        remaining.remove(piv)
        order.append(piv)
        for i in remaining:
            if rows[i][k].is_zero():
                continue
            factor = rows[i][k] / rows[piv][k]
            for j in range(k, n):
                if not rows[piv][j].is_zero():
                    rows[i][j] = rows[i][j] - factor * rows[piv][j]
            rows[i][k] = ca.SX(0.0)
            rhs[i] = rhs[i] - factor * rhs[piv]
    sol: list[ca.SX] = [ca.SX(0.0)] * n
    for k in reversed(range(n)):
        piv = order[k]
        acc = rhs[piv]
        for j in range(k + 1, n):
            if not rows[piv][j].is_zero():
                acc = acc - rows[piv][j] * sol[j]
        sol[k] = acc / rows[piv][k]
    return ca.vertcat(*sol)
