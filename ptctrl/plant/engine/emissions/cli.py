"""``ptctrl engine equilibrium``: the 11-species burned-gas equilibrium at one state.

The ``engine`` command group lives in :mod:`ptctrl.cli.engine`; it calls
:func:`register_equilibrium` with its subcommand action, e.g.::

    verbs = engine_parser.add_subparsers(title="subcommands", metavar="SUBCOMMAND", required=True)
    register_equilibrium(verbs)
"""

from __future__ import annotations

import argparse
import json

from ptctrl.errors import ParameterError
from ptctrl.plant.engine.emissions.equilibrium import (
    PHI_RANGE,
    SPECIES,
    T_RANGE,
    equilibrium_dict,
)

__all__ = ["format_composition", "register_equilibrium", "run_equilibrium"]

EXAMPLE = f"""\
examples:
  ptctrl engine equilibrium --T-K 2600 --p-bar 50 --phi 1.0
  ptctrl engine equilibrium --T-K 2200 --p-bar 20 --phi 0.9 --json

Solves the equilibrium of the iso-octane-air products CO2, H2O, N2, O2, CO, H2, H, O,
OH, NO, N at temperature T and pressure p (thesis eqs. 4.36-4.38 with the corrected
pressure factors of 4.37; NASA-7 data of GRI-Mech 3.0). T in K ({T_RANGE[0]:g}-{T_RANGE[1]:g}),
p in bar (> 0), phi = fuel/air equivalence ratio ({PHI_RANGE[0]:g}-{PHI_RANGE[1]:g}).
--json prints the mole fractions as {{"CO2": ..., "H2O": ..., ..., "N": ...}}.
"""


def register_equilibrium(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``equilibrium`` subcommand to the ``engine`` group's ``subparsers``.

    Parameters
    ----------
    subparsers
        The action returned by ``engine_parser.add_subparsers(...)``.

    Returns
    -------
    argparse.ArgumentParser
        The new subcommand's parser (its ``func`` default is :func:`run_equilibrium`).
    """
    parser = subparsers.add_parser(
        "equilibrium",
        help="11-species equilibrium of the burned gas at T, p, phi",
        description="Equilibrium mole fractions of iso-octane-air combustion products.",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--T-K", dest="T_K", type=float, required=True, metavar="K", help="temperature [K]"
    )
    parser.add_argument(
        "--p-bar", dest="p_bar", type=float, required=True, metavar="BAR", help="pressure [bar]"
    )
    parser.add_argument(
        "--phi",
        type=float,
        default=1.0,
        metavar="PHI",
        help="fuel/air equivalence ratio [1] (default 1.0)",
    )
    parser.add_argument("--json", action="store_true", help="print the mole fractions as JSON")
    parser.set_defaults(func=run_equilibrium)
    return parser


def format_composition(x: dict[str, float], T: float, p_bar: float, phi: float) -> str:
    """The composition as a two-column text table (mole fraction and ppm)."""
    lines = [
        f"equilibrium at T = {T:g} K, p = {p_bar:g} bar, phi = {phi:g}",
        f"{'species':<8} {'X [-]':>12} {'[ppm]':>12}",
    ]
    lines += [f"{s:<8} {x[s]:>12.5e} {x[s] * 1e6:>12.1f}" for s in SPECIES]
    return "\n".join(lines)


def run_equilibrium(args: argparse.Namespace) -> int:
    """Print the equilibrium at ``args.T_K``, ``args.p_bar``, ``args.phi``; return 0.

    Raises :class:`~ptctrl.errors.ParameterError` (exit code 1 through ``ptctrl``'s
    main) for a bad state, naming the value.
    """
    if not args.p_bar > 0:  # name the option in the user's unit (NaN fails too)
        raise ParameterError(f"engine equilibrium: --p-bar {args.p_bar:g} must be > 0")
    x = equilibrium_dict(args.T_K, args.p_bar * 1e5, args.phi)
    if args.json:
        print(json.dumps(x))
    else:
        print(format_composition(x, args.T_K, args.p_bar, args.phi))
    return 0
