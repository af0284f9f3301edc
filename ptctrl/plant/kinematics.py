"""Rigid kinematic groups: merging rigidly coupled speeds into one state.

Components declare rigid links ``a = ratio * b`` between speeds (node connections,
inertia-to-flange, ideal gears, locked clutches) and grounds ``a = 0``. This module
groups the linked speeds with a weighted union-find: every speed becomes
``coefficient * representative``, where the representative is the first motion state
in the group (its inertia's speed), an algebraic speed for a massless group, or zero
for a grounded group. Ratios may depend on parameters, never on states or inputs.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from ptctrl.errors import AssemblyError

__all__ = ["KinematicGroup", "RigidLink", "group_speeds"]


@dataclass(frozen=True)
class RigidLink:
    """``a = ratio * b`` (``b is None`` means ``a = 0``), declared by ``owner``."""

    a: ca.SX
    b: ca.SX | None
    ratio: ca.SX
    owner: str


@dataclass
class KinematicGroup:
    """Speeds moving as one: ``speed = coefficient[speed] * representative``."""

    members: list[ca.SX]
    coefficients: list[ca.SX]
    owners: set[str]
    grounded: bool
    representative: ca.SX | None = None  # set by the assembler
    representative_is_state: bool = False


def _key(sym: ca.SX) -> str:
    return sym.name()


def group_speeds(speeds: list[ca.SX], links: list[RigidLink]) -> list[KinematicGroup]:
    """Union the ``speeds`` through ``links`` and return the groups in first-seen order."""
    parent: dict[str, str] = {}
    # speed = ratio_to_parent * parent
    ratio: dict[str, ca.SX] = {}
    grounded: dict[str, bool] = {}
    owners: dict[str, set[str]] = {}
    sym_of: dict[str, ca.SX] = {}
    order: list[str] = []
    for s in speeds:
        k = _key(s)
        if k not in parent:
            parent[k] = k
            ratio[k] = ca.SX(1.0)
            grounded[k] = False
            owners[k] = set()
            sym_of[k] = s
            order.append(k)

    def find(k: str) -> tuple[str, ca.SX]:
        acc = ca.SX(1.0)
        while parent[k] != k:
            acc = acc * ratio[k]
            k = parent[k]
        return k, acc

    for link in links:
        ka = _key(link.a)
        if ka not in parent:
            raise AssemblyError(f"{link.owner}: rigid link on '{ka}', which is not a speed")
        ra, alpha = find(ka)
        owners[ra].add(link.owner)
        if link.b is None:
            grounded[ra] = True
            continue
        kb = _key(link.b)
        if kb not in parent:
            raise AssemblyError(f"{link.owner}: rigid link on '{kb}', which is not a speed")
        rb, beta = find(kb)
        owners[rb].add(link.owner)
        # a = c * b, a = alpha * ra, b = beta * rb  ->  ra = (c * beta / alpha) * rb
        if ra == rb:
            mismatch = ca.simplify(alpha - link.ratio * beta)
            if mismatch.is_zero():
                continue
            if mismatch.is_constant():
                # an inconsistent rigid loop can only stand still
                grounded[ra] = True
                continue
            raise AssemblyError(
                f"kinematic loop closed by {link.owner} with parameter-dependent ratios "
                f"(components {sorted(owners[ra])}); break the loop with a compliant shaft"
            )
        parent[ra] = rb
        ratio[ra] = link.ratio * beta / alpha
        grounded[rb] = grounded[rb] or grounded[ra]
        owners[rb] |= owners[ra]

    groups: dict[str, KinematicGroup] = {}
    for k in order:
        root, coeff = find(k)
        g = groups.get(root)
        if g is None:
            g = groups[root] = KinematicGroup([], [], set(), False)
        g.members.append(sym_of[k])
        g.coefficients.append(ca.simplify(coeff))
    for root, g in groups.items():
        g.grounded = grounded[root]
        g.owners = owners[root]
    return list(groups.values())
