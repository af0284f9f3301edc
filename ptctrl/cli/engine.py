"""``ptctrl engine``: the crank-angle engine model (``ptctrl engine cycle``).

Further engine subcommands plug in here: :func:`register` creates the ``engine`` command
and its subcommand parser, adds ``cycle``, and then, for each module of
:data:`EXTENSION_MODULES` that can be imported, calls its ``register(verbs)`` or
``register_equilibrium(verbs)`` with that parser: this is how
``ptctrl.plant.engine.emissions.cli`` adds ``ptctrl engine equilibrium``.
"""

from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path

import ptctrl.plant.engine.multicycle  # noqa: F401  (so parameter files can name MultiCycleEngine)
from ptctrl.analysis.engine_cycle import EngineCycleResult, engine_cycle

__all__ = ["EXTENSION_MODULES", "format_cycle", "register", "run_cycle"]

#: Modules whose ``register(verbs)`` (or ``register_equilibrium(verbs)``) adds further
#: ``ptctrl engine`` subcommands.
EXTENSION_MODULES = ("ptctrl.plant.engine.emissions.cli",)

CYCLE_EXAMPLE = """\
examples:
  ptctrl engine cycle --rpm 3000 --spark-deg-btdc 30 --trapped-mass-g 0.5
  ptctrl engine cycle --rpm 3000 --spark-deg-btdc 30 --trapped-mass-g 0.5 --json
  ptctrl engine cycle --rpm 2000 --spark-deg-btdc 20 --trapped-mass-g 0.45 --burn bk --out out/cycle

Single-cylinder closed cycle from intake-valve closing (BDC) to exhaust-valve opening
(BDC), no residual gas, Table 4.1 geometry (bore 85 mm, stroke 100 mm, rod 170 mm, CR 10),
Hohenberg heat transfer. Defaults: Wiebe a = 5, m = 2, duration 60 deg, T_IVC = 330 K,
T_wall = 473 K, phi = 1, burned gas in chemical equilibrium (--burned-gas frozen: the
thesis's gamma_b(T) of eq. 4.16). --json prints {"p_max_bar", "theta_p_max_deg_atdc",
"T_b_max_K", "imep_gross_bar", "eta_ind_gross", "heat_loss_J", "fuel_energy_J",
"energy_balance_residual", "T_exhaust_K", "no_ppm", "co_ppm"} (no_ppm/co_ppm are null
while the NO/CO kinetics are not available); --out DIR writes the cycle plots (p-V,
p(theta), temperatures, mass fraction burned, heat release, torque, species).
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``engine`` command with ``cycle`` and any extension subcommands."""
    parser = subparsers.add_parser(
        "engine",
        help="crank-angle engine model (closed cycle)",
        description="Crank-angle-resolved SI engine model.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    verbs = parser.add_subparsers(title="subcommands", metavar="SUBCOMMAND", required=True)
    _register_cycle(verbs)
    for name in EXTENSION_MODULES:
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue
        hook = getattr(module, "register", None) or module.register_equilibrium
        hook(verbs)


def _register_cycle(verbs: argparse._SubParsersAction) -> None:
    cyc = verbs.add_parser(
        "cycle",
        help="single-cylinder closed cycle IVC -> EVO",
        description="Run one single-cylinder closed cycle and print its key figures.",
        epilog=CYCLE_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add = cyc.add_argument
    add("--rpm", type=float, required=True, metavar="N", help="engine speed [rpm]")
    add(
        "--spark-deg-btdc",
        dest="spark",
        type=float,
        required=True,
        metavar="S",
        help="spark advance [deg before TDC]",
    )
    add(
        "--trapped-mass-g",
        dest="mass_g",
        type=float,
        required=True,
        metavar="M",
        help="charge mass at IVC [g]",
    )
    add("--burn", choices=("wiebe", "bk"), default="wiebe", help="burn law (default wiebe)")
    add(
        "--burn-duration-deg",
        dest="duration",
        type=float,
        default=60.0,
        metavar="D",
        help="Wiebe burn duration [deg] (default 60)",
    )
    add("--wiebe-a", type=float, default=5.0, metavar="A", help="Wiebe a (default 5)")
    add("--wiebe-m", type=float, default=2.0, metavar="M", help="Wiebe m (default 2)")
    add("--T-ivc-K", dest="T_ivc", type=float, default=330.0, metavar="T", help="T at IVC [K]")
    add("--T-wall-K", dest="T_wall", type=float, default=473.0, metavar="T", help="wall T [K]")
    add("--phi", type=float, default=1.0, metavar="F", help="equivalence ratio (default 1)")
    add(
        "--burned-gas",
        choices=("equilibrium", "frozen"),
        default="equilibrium",
        help="burned-gas properties (default equilibrium)",
    )
    add("--json", action="store_true", help="print the figures as JSON")
    add("--out", type=Path, metavar="DIR", help="write the cycle plots (PNG) and JSON to DIR")
    cyc.set_defaults(func=run_cycle)


def format_cycle(result: EngineCycleResult) -> str:
    """The key figures as aligned text."""
    rows = [
        ("peak pressure", f"{result.p_max_bar:.2f} bar"),
        ("  at", f"{result.theta_p_max_deg_atdc:.2f} deg ATDC"),
        ("peak burned temperature", f"{result.T_b_max_K:.0f} K"),
        ("gross IMEP", f"{result.imep_gross_bar:.3f} bar"),
        ("gross indicated efficiency", f"{result.eta_ind_gross:.4f}"),
        ("heat loss", f"{result.heat_loss_J:.1f} J"),
        ("fuel energy", f"{result.fuel_energy_J:.1f} J"),
        ("energy balance residual", f"{result.energy_balance_residual:.2e}"),
        ("exhaust temperature", f"{result.T_exhaust_K:.0f} K"),
    ]
    for label, value in (("NO", result.no_ppm), ("CO", result.co_ppm)):
        rows.append((f"{label} (kinetic, at EVO)", "n/a" if value is None else f"{value:.0f} ppm"))
    width = max(len(r[0]) for r in rows)
    return "\n".join(f"{label:<{width}}  {value}" for label, value in rows)


def run_cycle(args: argparse.Namespace) -> int:
    """Run the cycle; model errors propagate to ``main`` (exit 1)."""
    result = engine_cycle(
        rpm=args.rpm,
        spark_deg_btdc=args.spark,
        trapped_mass=args.mass_g * 1e-3,
        burn=args.burn,
        burn_duration_deg=args.duration,
        wiebe_a=args.wiebe_a,
        wiebe_m=args.wiebe_m,
        T_ivc=args.T_ivc,
        T_wall=args.T_wall,
        phi=args.phi,
        burned_gas=args.burned_gas,
    )
    data = result.to_json_dict()
    if args.out is not None:
        files = result.save_plots(args.out)
        (args.out / "cycle.json").write_text(json.dumps(data, indent=2))
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        print(format_cycle(result))
        if args.out is not None:
            print(f"wrote {len(files)} figures and cycle.json to {args.out}")
    return 0
