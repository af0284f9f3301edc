"""``ptctrl export fmu``: an assembled plant as an FMI 2.0 model-exchange FMU; ``ptctrl export
mpc``: the throttle MPC's real-time-iteration step as standalone C."""

from __future__ import annotations

import argparse
import json

from ptctrl.cli.common import add_parameter_options, parameter_overrides
from ptctrl.cli.options import name_number, name_value, output_file

__all__ = ["ENGINES", "PLANTS", "register"]

#: Plants the command can export.
PLANTS = ("converter", "powertrain")
#: Engine variants of the powertrain (ptctrl.powertrain.ENGINES, which imports the plant).
ENGINES = ("mvem", "multicycle")

EXAMPLE = """\
examples:
  ptctrl export fmu --plant converter --variant smooth --out converter_smooth.fmu
  ptctrl export fmu --plant converter --mode converter.stator=locked --out tc_locked.fmu
  ptctrl export fmu --plant converter --set converter.A=0.0105 --x0 converter.w_p=150 \\
      --input pump_torque.tau=100 --out tc.fmu --json
  ptctrl export fmu --plant powertrain --mode gearbox.gear=2 --out powertrain_gear2.fmu

Writes an FMI 2.0 model-exchange FMU (binaries/linux64, sources included) of ONE mode
combination of the plant: the converter between two torque sources (inputs
pump_torque.tau and turbine_torque.tau; --variant hybrid has the stator modes locked and
free, smooth has none) or the sedan powertrain (default data files). The FMU does not
switch modes (no event indicators). Variables are named by their ptctrl paths;
parameters (--params/--set give their start values) are fixed after initialization.
Needs a C compiler (gcc, or $CC) and the FMI 2.0 headers from FMPy
(pip install 'ptctrl[fmu]') or $PTCTRL_FMI2_INCLUDE.
"""

MPC_EXAMPLE = """\
examples:
  ptctrl export mpc --controller throttle-mpc --out mpc_c
  cd mpc_c && cc -O2 *.c -lm -o harness && ./harness recorded_steps.txt

Writes C99 sources (no Python, no allocation in the step): rti_qp_open.c and
rti_qp_locked.c (CasADi-generated linearisation and condensed QP of the two
control-model variants, converter open and locked), ptctrl_qp.c (ptctrl's dense
interior-point QP solver), ptctrl_mpc.h (the documented interface: inputs, outputs,
units, sample time, buffer sizes, static memory), ptctrl_mpc.c (static buffers, the
step entry points) and main.c (a harness replaying recorded inputs and printing the
outputs, the p50/p99 step time and the static memory).
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``export`` command and its ``fmu`` subcommand."""
    parser = subparsers.add_parser(
        "export",
        help="export a plant (FMI 2.0 FMU) or the MPC step (C) to other tools",
        description="Export an assembled plant.",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    verbs = parser.add_subparsers(title="subcommands", metavar="SUBCOMMAND", required=True)
    fmu = verbs.add_parser(
        "fmu",
        help="FMI 2.0 model-exchange FMU of one mode combination",
        description="Export one mode combination of a plant as an FMI 2.0 model-exchange FMU.",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    fmu.add_argument("--plant", required=True, choices=PLANTS, help="plant to export")
    fmu.add_argument(
        "--variant",
        default="hybrid",
        choices=("hybrid", "smooth"),
        help="converter variant (default hybrid: one stator mode per FMU)",
    )
    fmu.add_argument(
        "--engine",
        default="mvem",
        choices=ENGINES,
        help="powertrain engine variant (default mvem)",
    )
    fmu.add_argument(
        "--mode",
        dest="modes",
        action="append",
        default=[],
        type=name_value("converter.stator=free"),
        metavar="PATH=VALUE",
        help="mode of the FMU, e.g. converter.stator=free (repeatable; defaults otherwise)",
    )
    fmu.add_argument(
        "--x0",
        action="append",
        default=[],
        type=name_number("converter.w_p=150"),
        metavar="STATE=VALUE",
        help="start value of a state [SI], e.g. converter.w_p=150 (repeatable)",
    )
    fmu.add_argument(
        "--input",
        dest="inputs",
        action="append",
        default=[],
        type=name_number("pump_torque.tau=100"),
        metavar="INPUT=VALUE",
        help="start value of an input [SI] (repeatable; default 0)",
    )
    fmu.add_argument(
        "--out", required=True, type=output_file(".fmu"), metavar="FILE.fmu", help="FMU to write"
    )
    fmu.add_argument("--json", action="store_true", help="print what was exported as JSON")
    add_parameter_options(fmu)
    fmu.set_defaults(func=_run_fmu)
    mpc = verbs.add_parser(
        "mpc",
        help="the throttle MPC's real-time-iteration step as standalone C",
        description=(
            "Write the MPC's real-time-iteration step (linearisation, condensed QP solved by"
            " ptctrl's interior-point QP solver, update) as standalone C with a documented"
            " header and a timing harness."
        ),
        epilog=MPC_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    mpc.add_argument(
        "--controller",
        required=True,
        choices=("throttle-mpc", "shift-mpc"),
        help="controller to export (only throttle-mpc is generated yet)",
    )
    mpc.add_argument("--out", required=True, metavar="DIR", help="directory to write")
    mpc.add_argument(
        "--build", action="store_true", help="also build it with the C compiler (cc -O2 *.c -lm)"
    )
    mpc.add_argument("--json", action="store_true", help="print what was exported as JSON")
    add_parameter_options(mpc)
    mpc.set_defaults(func=_run_mpc)


def _run_mpc(args: argparse.Namespace) -> int:
    from ptctrl.export.mpc_c import build_exported, export_mpc

    result = export_mpc(args.out, controller=args.controller, params=parameter_overrides(args))
    exe = build_exported(result.directory) if args.build else None
    if args.json:
        record = result.to_json_dict()
        record["harness"] = None if exe is None else str(exe)
        print(json.dumps(record, indent=2))
        return 0
    print(f"wrote {result.directory} ({args.controller}, sample time {result.sample_time:g} s)")
    for variant, sz in result.sizes.items():
        print(
            f"  {variant:7s} nX={sz['nX']} N={sz['N']} n_w={sz['n_w']} n_lam={sz['n_lam']}"
            f" QP {sz['nz']} inputs x {sz['n_lam']} rows,"
            f" static memory {sz['static_bytes'] / 1024:.0f} KiB"
        )
    print(f"  files   {', '.join(result.files)}")
    if exe is not None:
        print(f"  built   {exe}")
    return 0


def _run_fmu(args: argparse.Namespace) -> int:
    from ptctrl.export import export_fmu

    overrides = parameter_overrides(args)
    if args.plant == "converter":
        from ptctrl.plant.converter.benches import converter_between_torque_sources

        plant = converter_between_torque_sources(variant=args.variant)
        params = overrides
    else:
        from ptctrl.powertrain import build_powertrain, default_parameters

        plant = build_powertrain(args.engine, converter_variant=args.variant)
        params = default_parameters(args.engine, dict(overrides) or None)
    result = export_fmu(
        plant,
        args.out,
        modes=dict(args.modes),
        params=params,
        x0=dict(args.x0),
        inputs=dict(args.inputs),
        model_name=(
            f"ptctrl converter bench ({args.variant})"
            if args.plant == "converter"
            else f"ptctrl powertrain ({args.engine}, {args.variant} converter)"
        ),
    )
    if args.json:
        print(json.dumps(result.to_json_dict(), indent=2))
        return 0
    modes = ", ".join(f"{k}={v}" for k, v in result.modes.items()) or "none"
    print(f"wrote {result.path} (FMI 2.0 model exchange, {result.platform})")
    print(f"  model identifier  {result.model_identifier}")
    print(f"  modes             {modes}")
    print(f"  states            {', '.join(result.states)}")
    print(f"  inputs            {', '.join(result.inputs) or 'none'}")
    print(f"  outputs           {len(result.outputs)} signals")
    print(f"  parameters        {len(result.parameters)} (fixed after initialization)")
    if result.ignored_guards:
        print(f"  not modelled      mode changes {', '.join(result.ignored_guards)}")
    if result.skipped_outputs:
        print(f"  not exported      {', '.join(result.skipped_outputs)} (named like a parameter)")
    return 0
