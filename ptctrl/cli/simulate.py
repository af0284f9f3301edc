"""``ptctrl simulate --cycle NAME``: the powertrain on a drive cycle with the baseline."""

from __future__ import annotations

import argparse
import json

from ptctrl.cli.common import (
    add_parameter_options,
    add_segment_options,
    cycle_segment,
    parameter_overrides,
)
from ptctrl.cli.options import MAX_DT, number, output_folder

__all__ = ["register", "summary_json"]


EXAMPLE = """\
examples:
  ptctrl simulate --cycle udds --json
  ptctrl simulate --cycle wltc --start 0 --duration 600 --out out/wltc-low
  ptctrl simulate --cycle my_trace.csv --set vehicle.m=1550
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "simulate",
        help="drive a cycle with the rule-based driver and shift schedule",
        description="Run the powertrain on a drive cycle (driver model + Table 3.3 shift "
        "schedule) and report fuel, tracking, shifts, jerk and the energy balance.",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--cycle", required=True, help="udds, hwfet, wltc, nedc or a CSV file (time_s,speed_kmh)"
    )
    parser.add_argument(
        "--engine",
        default="mvem",
        choices=("mvem", "multicycle"),
        help="engine variant: mean-value or crank-angle multi-cycle (default mvem)",
    )
    add_segment_options(parser)
    parser.add_argument(
        "--dt", type=number("s", gt=0.0, le=MAX_DT), default=0.1, help="controller period [s]"
    )
    parser.add_argument(
        "--out", type=output_folder, help="write plots, trajectory CSV and JSON to this folder"
    )
    parser.add_argument("--json", action="store_true", help="print the KPIs as JSON")
    add_parameter_options(parser)
    parser.set_defaults(func=_run)


def summary_json(kpis: object) -> dict[str, object]:
    """The KPI dict of the command's JSON output."""
    d = kpis.to_dict()  # type: ignore[attr-defined]
    return {
        "cycle": d["cycle"],
        "distance_km": d["distance_km"],
        "fuel_g": d["fuel_g"],
        "fuel_l_per_100km": d["fuel_l_per_100km"],
        "speed_rms_error_kmh": d["speed_rms_error_kmh"],
        "speed_max_error_kmh": d["speed_max_error_kmh"],
        "shifts": d["shifts"],
        "jerk_rms": d["jerk_rms_m_s3"],
        "energy_balance_residual": d["energy_balance_residual"],
        "wall_time_s": d["wall_time_s"],
        "real_time_factor": d["real_time_factor"],
    }


def _run(args: argparse.Namespace) -> int:
    from ptctrl.cycles import load_cycle

    # the inputs first: a bad cycle, segment or parameter file fails before the stack loads
    cycle = cycle_segment(load_cycle(args.cycle), args.start, args.duration)
    params = parameter_overrides(args)

    from ptctrl.powertrain import run_cycle, solver_defaults

    # progress on stderr: the simulation's own (ptctrl.progress; silent with --json)
    run = run_cycle(
        cycle,
        params=params,
        engine=args.engine,
        dt=args.dt,
        options=solver_defaults(args.engine, jit=True),
    )
    summary = summary_json(run.kpis)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        fig = run.plot()
        fig.savefig(args.out / "cycle.png", dpi=110, bbox_inches="tight")
        run.run.result.to_dataframe().to_csv(args.out / "trajectory.csv")
        (args.out / "kpis.json").write_text(json.dumps(summary, indent=2))
        (args.out / "energy.json").write_text(json.dumps(run.energy(), indent=2))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        for key, value in summary.items():
            print(f"{key:>26}: {value:.4g}" if isinstance(value, float) else f"{key:>26}: {value}")
    return 0
