"""``ptctrl report damping`` (converter damping, thesis §3.3) and ``ptctrl report driveline``
(driveline modes per gear and lock-up state, thesis §6.2)."""

from __future__ import annotations

import argparse
import json
import math

from ptctrl.cli.common import add_parameter_options, parameter_overrides
from ptctrl.cli.options import output_folder
from ptctrl.cli.report_closed_loop import register_closed_loop

__all__ = ["register"]

EXAMPLE = """\
examples:
  ptctrl report damping --out out/damping
  ptctrl report damping --quick --J0 I_p+I_t --out /tmp/damping
  ptctrl report damping --params converter.toml --set converter.A=0.0105 --out /tmp/d

--J0 takes a number [kg*m^2] or 'I_p+I_s+I_t' (the default, the thesis text) or
'I_p+I_t' (what the published gains fit). The folder gets index.html (self-contained)
and damping.json.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "report",
        help="write analysis reports (damping, driveline, closed-loop)",
        description="Write analysis reports.",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(metavar="REPORT", required=True)
    damping = sub.add_parser(
        "damping",
        help="converter damping characteristics in its three regimes (thesis §3.3)",
        description=(
            "Trim the converter at the multiplication, coupling and reverse-flow points, "
            "linearize it exactly, write the normalised transfer functions, their poles, zeros "
            "and gain diagrams, and validate them against the nonlinear hybrid converter "
            "(1 % torque steps and 10 N·m sine sweeps)."
        ),
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    damping.add_argument("--out", type=output_folder, required=True, help="output folder")
    damping.add_argument(
        "--J0",
        dest="j0",
        default=None,
        type=_j0,
        metavar="VALUE",
        help="normalisation inertia: a number [kg*m^2], 'I_p+I_s+I_t' (default) or 'I_p+I_t'",
    )
    damping.add_argument(
        "--quick", action="store_true", help="reduced sweep frequencies (0.5, 5, 50 Hz)"
    )
    damping.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_parameter_options(damping)
    damping.set_defaults(func=_damping)
    _register_driveline(sub)
    register_closed_loop(sub)


#: Named normalisation inertias of ``--J0``.
J0_NAMES = ("I_p+I_s+I_t", "I_p+I_t")


def _j0(text: str) -> float | str:
    """``--J0``: a positive finite inertia [kg*m^2] or one of :data:`J0_NAMES`."""
    if text in J0_NAMES:
        return text
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"'{text}' is neither an inertia [kg*m^2] nor one of {', '.join(J0_NAMES)}"
        ) from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text} [kg*m^2] must be a finite number > 0")
    return value


def _damping(args: argparse.Namespace) -> int:
    from ptctrl.analysis.converter_damping import converter_damping
    from ptctrl.reports.damping_report import write_damping_report

    params = parameter_overrides(args)
    analysis = converter_damping(params or None, J0=args.j0, quick=args.quick)
    path = write_damping_report(analysis, args.out)
    step_error = analysis.max_step_error()
    sweep_difference_db = analysis.max_sweep_difference_db()
    summary = {
        "index": str(path),
        "json": str(path.parent / "damping.json"),
        "normalisation_inertia": analysis.normalisation_inertia,
        "normalisation": analysis.normalisation_label,
        "max_step_error": step_error,
        "max_sweep_difference_db": sweep_difference_db,
    }
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"wrote {path} and damping.json")
        print(
            f"J0 = {analysis.normalisation_label} = {analysis.normalisation_inertia:.4g} kg*m^2; "
            f"largest step error {100 * step_error:.2f} %; largest sweep "
            f"difference {sweep_difference_db:.3f} dB"
        )
    return 0


DRIVELINE_EXAMPLE = """\
examples:
  ptctrl report driveline --out out/driveline
  ptctrl report driveline --set drive_shaft.c=15000 --set drive_shaft.d=40 --out /tmp/dl
  ptctrl report driveline --params my_sedan.toml --json --out /tmp/dl

The folder gets index.html (self-contained: modes per gear and lock-up state, the gain from
engine torque to vehicle acceleration, what it means for driveability) and driveline.json
(modes with frequencies, damping ratios, energies, and the operating points).
"""


def _register_driveline(sub: argparse._SubParsersAction) -> None:
    driveline = sub.add_parser(
        "driveline",
        help="driveline modes per gear, lock-up open vs locked (thesis §6.2)",
        description=(
            "Trim the mean-value powertrain at steady cruise in gears 1-4 with the lock-up "
            "clutch open and locked, linearize it exactly with an engine-torque input, and "
            "report the driveline modes (natural frequency, damping ratio, where their energy "
            "and damping are), the shuffle mode and the gain from engine torque to vehicle "
            "acceleration."
        ),
        epilog=DRIVELINE_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    driveline.add_argument("--out", type=output_folder, required=True, help="output folder")
    driveline.add_argument("--json", action="store_true", help="print the summary as JSON")
    add_parameter_options(driveline)
    driveline.set_defaults(func=_driveline)


def _driveline(args: argparse.Namespace) -> int:
    from ptctrl.analysis.driveline_modes import driveline_modes
    from ptctrl.reports.driveline_report import write_driveline_report

    params = parameter_overrides(args)
    analysis = driveline_modes(params or None)
    path = write_driveline_report(analysis, args.out)
    rows = analysis.table()
    if args.json:
        summary = {"index": str(path), "json": str(path.parent / "driveline.json"), "table": rows}
        print(json.dumps(summary, indent=2, default=float))
        return 0
    print(f"wrote {path} and driveline.json")
    print("gear lock-up  shuffle [Hz]   zeta   tip-in mode [Hz]  zeta  resonance [dB]")
    for r in rows:
        print(
            f"{r['gear']:>4} {r['lockup']:<7} {r['shuffle_hz']:12.2f} {r['shuffle_zeta']:6.3f} "
            f"{r['response_hz']:17.2f} {r['response_zeta']:5.3f} {r['resonance_db']:+14.1f}"
        )
    return 0
