"""``ptctrl tc``: torque-converter analyses (``ptctrl tc characteristic``)."""

from __future__ import annotations

import argparse
import json
import math
from typing import TYPE_CHECKING

from ptctrl.cli.common import add_parameter_options, parameter_overrides
from ptctrl.cli.options import number, output_folder
from ptctrl.errors import ParameterError

if TYPE_CHECKING:
    from ptctrl.analysis.converter_characteristic import ConverterCharacteristic

__all__ = ["check_pump_speed", "format_table", "register"]

EXAMPLE = """\
examples:
  ptctrl tc characteristic
  ptctrl tc characteristic --json > characteristic.json
  ptctrl tc characteristic --set converter.r_p=0.121 --out out/tc
  ptctrl tc characteristic --params honda_crv_converter --w-p 300

Computes the steady-state characteristic of the converter between two torque sources
(pump and turbine speeds held, shaft torques trimmed, stator locked or free by the
one-way clutch) at speed ratios 0..0.95 and 1.05..2.5. Values are SI: torques in N*m,
speeds in rad/s, flow in m^3/s, capacity factor K = w_p/sqrt(|tau_p|) in
rad/s/sqrt(N*m). --json prints {"speed_ratio", "torque_ratio", "capacity_factor",
"efficiency", "stator_mode", "coupling_point", "stall_torque_ratio",
"stall_capacity_factor"}; --out DIR writes characteristic.png, characteristic.json and
characteristic.csv. --params takes a file or the name of a file shipped with ptctrl
(honda_crv_converter, the default converter); --w-p goes up to the engine's rev limiter.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``tc`` command and its ``characteristic`` subcommand."""
    parser = subparsers.add_parser(
        "tc",
        help="torque converter analyses (steady-state characteristic)",
        description="Torque converter analyses.",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    verbs = parser.add_subparsers(title="subcommands", metavar="SUBCOMMAND", required=True)
    char = verbs.add_parser(
        "characteristic",
        help="steady-state TR, K and efficiency vs speed ratio",
        description="Print the converter's steady-state characteristic (SI units).",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_parameter_options(char)
    char.add_argument(
        "--w-p",
        dest="w_p",
        type=number("rad/s", gt=0.0),
        default=200.0,
        metavar="RAD_S",
        help="pump speed held at every point [rad/s] (default 200)",
    )
    char.add_argument("--json", action="store_true", help="print the characteristic as JSON")
    char.add_argument(
        "--out",
        type=output_folder,
        metavar="DIR",
        help="also write the figure, JSON and CSV to DIR",
    )
    char.set_defaults(func=run_characteristic)


def _cell(value: float, fmt: str) -> str:
    return format(value, fmt) if math.isfinite(value) else "-"


def format_table(ch: ConverterCharacteristic) -> str:
    """The characteristic as an aligned text table with its key figures below."""
    header = (
        f"{'SR':>6} {'TR':>7} {'K':>7} {'eta':>6} {'tau_p':>9} {'tau_t':>9} {'tau_s':>8} "
        f"{'w_s':>8} {'Q':>9}  stator"
    )
    units = (
        f"{'[-]':>6} {'[-]':>7} {'[*]':>7} {'[-]':>6} {'[N*m]':>9} {'[N*m]':>9} {'[N*m]':>8} "
        f"{'[rad/s]':>8} {'[m^3/s]':>9}"
    )
    lines = [f"converter characteristic at w_p = {ch.w_p:g} rad/s", header, units]
    for i in range(len(ch)):
        lines.append(
            f"{ch.speed_ratio[i]:6.3f} {_cell(ch.torque_ratio[i], '7.4f')} "
            f"{_cell(ch.capacity_factor[i], '7.3f')} {_cell(ch.efficiency[i], '6.4f')} "
            f"{_cell(ch.pump_torque[i], '9.3f')} {_cell(ch.turbine_torque[i], '9.3f')} "
            f"{_cell(ch.stator_torque[i], '8.3f')} {_cell(ch.stator_speed[i], '8.3f')} "
            f"{_cell(ch.flow[i], '9.6f')}  {ch.stator_mode[i]}"
        )
    cp = _cell(ch.coupling_point, ".6f")
    lines += [
        "[*] capacity factor K = w_p/sqrt(|tau_p|) in rad/s/sqrt(N*m); eta = output/input power",
        f"stall torque ratio      {ch.stall_torque_ratio:.4f}",
        f"stall capacity factor   {ch.stall_capacity_factor:.3f} rad/s/sqrt(N*m)",
        f"coupling point          SR {cp}",
        f"peak efficiency         {_cell(ch.peak_efficiency, '.4f')} at SR "
        f"{_cell(ch.peak_efficiency_speed_ratio, '.3f')} (drive range)",
    ]
    return "\n".join(lines)


def check_pump_speed(w_p: float) -> None:
    """Refuse a pump speed above the engine's rev limiter (the pump turns with the crank).

    Raises
    ------
    ParameterError
        Naming ``--w-p`` and the limit (the mean-value engine's declared ``w_limit``).
    """
    from ptctrl.plant.engine import MeanValueEngine
    from ptctrl.units import rad_s_to_rpm

    w_limit = MeanValueEngine.parameter_declarations()["w_limit"].required_default()
    if w_p > w_limit:
        raise ParameterError(
            f"tc characteristic: --w-p {w_p:g} rad/s ({rad_s_to_rpm(w_p):.0f} rpm) is above "
            f"the engine's rev limiter ({w_limit:.4g} rad/s, MeanValueEngine.w_limit)"
        )


def run_characteristic(args: argparse.Namespace) -> int:
    """Compute and print the characteristic; errors propagate to ``main`` (exit 1)."""
    check_pump_speed(args.w_p)
    params = parameter_overrides(args)

    from ptctrl.analysis.converter_characteristic import converter_characteristic

    ch = converter_characteristic(params, w_p=args.w_p)
    data = ch.to_json_dict()
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        ch.plot().savefig(args.out / "characteristic.png", dpi=120, bbox_inches="tight")
        (args.out / "characteristic.json").write_text(json.dumps(data, indent=2))
        ch.to_dataframe().to_csv(args.out / "characteristic.csv", index=False)
    if args.json:
        print(json.dumps(data, indent=2, allow_nan=False))
    else:
        print(format_table(ch))
        if args.out is not None:
            print(
                f"wrote characteristic.png, characteristic.json, characteristic.csv to {args.out}"
            )
    return 0
