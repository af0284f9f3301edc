"""``ptctrl engine``: the crank-angle engine model (``ptctrl engine cycle``) and the
burned-gas equilibrium (``ptctrl engine equilibrium``)."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING

from ptctrl.cli.options import number, output_folder
from ptctrl.errors import ParameterError

if TYPE_CHECKING:
    from ptctrl.analysis.engine_cycle import EngineCycleResult

__all__ = [
    "MAX_IVC_PRESSURE",
    "check_cycle_inputs",
    "format_composition",
    "format_cycle",
    "register",
    "run_cycle",
    "run_equilibrium",
]

#: Highest charge pressure at intake-valve closing a trapped mass may imply [Pa]: a
#: strongly boosted engine reaches ~3-4 bar manifold pressure.
MAX_IVC_PRESSURE = 5.0e5

EXAMPLE = """\
examples:
  ptctrl engine cycle --rpm 3000 --spark-deg-btdc 30 --trapped-mass-g 0.5
  ptctrl engine equilibrium --T-K 2600 --p-bar 50 --phi 1.0

run 'ptctrl engine SUBCOMMAND --help' for a subcommand's options and more examples.
"""

CYCLE_EXAMPLE = """\
examples:
  ptctrl engine cycle --rpm 3000 --spark-deg-btdc 30 --trapped-mass-g 0.5
  ptctrl engine cycle --rpm 3000 --spark-deg-btdc 30 --trapped-mass-g 0.5 --json
  ptctrl engine cycle --rpm 2000 --spark-deg-btdc 20 --trapped-mass-g 0.45 --burn bk --out out/cycle

Single-cylinder closed cycle from intake-valve closing (BDC) to exhaust-valve opening
(BDC), no residual gas, Table 4.1 geometry (bore 85 mm, stroke 100 mm, rod 170 mm, CR 10),
Hohenberg heat transfer. --rpm goes up to the engine's rev limiter
(MeanValueEngine.w_limit), --trapped-mass-g up to the charge the cylinder holds at 5 bar
at IVC. Defaults: Wiebe a = 5, m = 2, duration 60 deg, T_IVC = 330 K, T_wall = 473 K,
phi = 1, burned gas in chemical equilibrium (--burned-gas frozen: the thesis's gamma_b(T)
of eq. 4.16). --json prints {"p_max_bar", "theta_p_max_deg_atdc",
"T_b_max_K", "imep_gross_bar", "eta_ind_gross", "heat_loss_J", "fuel_energy_J",
"energy_balance_residual", "T_exhaust_K", "no_ppm", "co_ppm"} (no_ppm/co_ppm are null
while the NO/CO kinetics are not available); --out DIR writes the cycle plots (p-V,
p(theta), temperatures, mass fraction burned, heat release, torque, species).
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``engine`` command with its ``cycle`` and ``equilibrium`` subcommands."""
    parser = subparsers.add_parser(
        "engine",
        help="crank-angle engine model (closed cycle)",
        description="Crank-angle-resolved SI engine model.",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    verbs = parser.add_subparsers(title="subcommands", metavar="SUBCOMMAND", required=True)
    _register_cycle(verbs)
    _register_equilibrium(verbs)


def _register_cycle(verbs: argparse._SubParsersAction) -> None:
    cyc = verbs.add_parser(
        "cycle",
        help="single-cylinder closed cycle IVC -> EVO",
        description="Run one single-cylinder closed cycle and print its key figures.",
        epilog=CYCLE_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add = cyc.add_argument
    add(
        "--rpm",
        type=number("rpm", gt=0.0),
        required=True,
        metavar="N",
        help="engine speed [rpm], up to the engine's rev limiter",
    )
    add(
        "--spark-deg-btdc",
        dest="spark",
        type=number("deg", gt=-180.0, lt=180.0, why="the spark must fall between IVC and EVO"),
        required=True,
        metavar="S",
        help="spark advance [deg before TDC]",
    )
    add(
        "--trapped-mass-g",
        dest="mass_g",
        type=number("g", gt=0.0),
        required=True,
        metavar="M",
        help="charge mass at IVC [g] (at most what the cylinder holds at 5 bar)",
    )
    add("--burn", choices=("wiebe", "bk"), default="wiebe", help="burn law (default wiebe)")
    add(
        "--burn-duration-deg",
        dest="duration",
        type=number("deg", gt=0.0, le=360.0),
        default=60.0,
        metavar="D",
        help="Wiebe burn duration [deg] (default 60)",
    )
    add("--wiebe-a", type=number(gt=0.0), default=5.0, metavar="A", help="Wiebe a (default 5)")
    add("--wiebe-m", type=number(gt=-1.0), default=2.0, metavar="M", help="Wiebe m (default 2)")
    temperature = number("K", gt=0.0)
    add(
        "--T-ivc-K", dest="T_ivc", type=temperature, default=330.0, metavar="T", help="T at IVC [K]"
    )
    add(
        "--T-wall-K", dest="T_wall", type=temperature, default=473.0, metavar="T", help="wall T [K]"
    )
    add(
        "--phi", type=number(gt=0.0), default=1.0, metavar="F", help="equivalence ratio (default 1)"
    )
    add(
        "--burned-gas",
        choices=("equilibrium", "frozen"),
        default="equilibrium",
        help="burned-gas properties (default equilibrium)",
    )
    add("--json", action="store_true", help="print the figures as JSON")
    add(
        "--out",
        type=output_folder,
        metavar="DIR",
        help="write the cycle plots (PNG) and JSON to DIR",
    )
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


def check_cycle_inputs(rpm: float, trapped_mass_g: float, T_ivc: float) -> None:
    """Refuse a speed above the engine's rev limiter and a charge the cylinder cannot hold.

    The limiter is the mean-value engine's declared ``w_limit`` (the sedan's engine);
    the largest charge is the ideal-gas mass of the fresh mixture in the cylinder volume
    at intake-valve closing (BDC) at :data:`MAX_IVC_PRESSURE` and ``T_ivc``.

    Raises
    ------
    ParameterError
        Naming ``--rpm`` or ``--trapped-mass-g`` and the limit.
    """
    from ptctrl.plant.engine import MeanValueEngine
    from ptctrl.plant.engine.cylinder.closed_cycle import CylinderGeometry
    from ptctrl.plant.engine.cylinder.thermo import GasMixture
    from ptctrl.units import pa_to_bar, rad_s_to_rpm

    w_limit = MeanValueEngine.parameter_declarations()["w_limit"].required_default()
    limit_rpm = rad_s_to_rpm(w_limit)
    if rpm > limit_rpm:
        raise ParameterError(
            f"engine cycle: --rpm {rpm:g} is above the engine's rev limiter "
            f"({limit_rpm:g} rpm, MeanValueEngine.w_limit)"
        )
    geometry = CylinderGeometry()
    cr = geometry.compression_ratio
    volume = geometry.displaced_volume * cr / (cr - 1.0)  # at BDC, where the valve closes
    gas_constant = float(GasMixture(1.0).R_u)
    max_g = 1e3 * MAX_IVC_PRESSURE * volume / (gas_constant * T_ivc)
    if trapped_mass_g > max_g:
        p_bar = pa_to_bar(trapped_mass_g * 1e-3 * gas_constant * T_ivc / volume)
        raise ParameterError(
            f"engine cycle: --trapped-mass-g {trapped_mass_g:g} is more charge than the "
            f"cylinder ({1e3 * volume:.3g} L at IVC) holds: {p_bar:.0f} bar at IVC at "
            f"{T_ivc:g} K; at most {max_g:.2f} g ({pa_to_bar(MAX_IVC_PRESSURE):g} bar)"
        )


def run_cycle(args: argparse.Namespace) -> int:
    """Run the cycle; model errors propagate to ``main`` (exit 1)."""
    check_cycle_inputs(args.rpm, args.mass_g, args.T_ivc)

    from ptctrl.analysis.engine_cycle import engine_cycle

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


def _set_equilibrium_epilog(parser: argparse.ArgumentParser) -> None:
    """The epilog of ``ptctrl engine equilibrium``: examples and the accepted state ranges."""
    from ptctrl.plant.engine.emissions.equilibrium import PHI_RANGE, T_RANGE

    parser.epilog = f"""\
examples:
  ptctrl engine equilibrium --T-K 2600 --p-bar 50 --phi 1.0
  ptctrl engine equilibrium --T-K 2200 --p-bar 20 --phi 0.9 --json

Solves the equilibrium of the iso-octane-air products CO2, H2O, N2, O2, CO, H2, H, O,
OH, NO, N at temperature T and pressure p (thesis eqs. 4.36-4.38 with the corrected
pressure factors of 4.37; NASA-7 data of GRI-Mech 3.0). T in K ({T_RANGE[0]:g}-{T_RANGE[1]:g}),
p in bar (> 0), phi = fuel/air equivalence ratio ({PHI_RANGE[0]:g}-{PHI_RANGE[1]:g}).
--json prints the mole fractions as {{"CO2": ..., "H2O": ..., ..., "N": ...}}.
"""


def _register_equilibrium(verbs: argparse._SubParsersAction) -> None:
    parser = verbs.add_parser(
        "equilibrium",
        help="11-species equilibrium of the burned gas at T, p, phi",
        description="Equilibrium mole fractions of iso-octane-air combustion products.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    # the epilog quotes the accepted state ranges, and importing them loads the plant
    # (CasADi): set it only when this subcommand is used
    parser.complete_on_use(_set_equilibrium_epilog)
    parser.add_argument(
        "--T-K",
        dest="T_K",
        type=number("K"),
        required=True,
        metavar="K",
        help="temperature [K]",
    )
    parser.add_argument(
        "--p-bar",
        dest="p_bar",
        type=number("bar"),
        required=True,
        metavar="BAR",
        help="pressure [bar] (> 0)",
    )
    parser.add_argument(
        "--phi",
        type=number(),
        default=1.0,
        metavar="PHI",
        help="fuel/air equivalence ratio [1] (default 1.0)",
    )
    parser.add_argument("--json", action="store_true", help="print the mole fractions as JSON")
    parser.set_defaults(func=run_equilibrium)


def format_composition(x: dict[str, float], T: float, p_bar: float, phi: float) -> str:
    """The composition as a two-column text table (mole fraction and ppm)."""
    from ptctrl.plant.engine.emissions.thermo_data import SPECIES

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
    from ptctrl.plant.engine.emissions.equilibrium import equilibrium_dict

    if not args.p_bar > 0:  # name the option in the user's unit (NaN fails too)
        raise ParameterError(f"engine equilibrium: --p-bar {args.p_bar:g} must be > 0")
    x = equilibrium_dict(args.T_K, args.p_bar * 1e5, args.phi)
    if args.json:
        print(json.dumps(x))
    else:
        print(format_composition(x, args.T_K, args.p_bar, args.phi))
    return 0
