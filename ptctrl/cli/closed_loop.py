"""``ptctrl closed-loop``: a controller of the registry on a plant over a drive cycle."""

from __future__ import annotations

import argparse
import json

from ptctrl.cli.common import (
    add_feedback_options,
    add_parameter_options,
    add_segment_options,
    cycle_segment,
    feedback_arguments,
    parameter_overrides,
)
from ptctrl.cli.options import MAX_DT, MAX_GRADE_PERCENT, integer, number, output_folder

__all__ = ["MAX_HORIZON", "register"]

#: Longest MPC horizon [stages] (100 s at the default period).
MAX_HORIZON = 1000

EXAMPLE = """\
examples:
  ptctrl closed-loop --cycle udds --duration 60 --controller throttle-mpc --json
  ptctrl closed-loop --cycle udds --start 200 --duration 60 --controller production
  ptctrl closed-loop --cycle hwfet --controller baseline --out out/hwfet-baseline
  ptctrl closed-loop --cycle udds --duration 30 --controller throttle-mpc --solver ipopt
  ptctrl closed-loop --cycle udds --start 200 --duration 60 --controller shift-mpc --sensors
  ptctrl closed-loop --cycle udds --duration 120 --controller shift-mpc --sensors \\
      --road-grade 4 --mass-factor 1.2 --out out/sensors
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "closed-loop",
        help="run a controller (baseline, throttle MPC, ...) on a plant over a drive cycle",
        description="Closed-loop run of a registered controller on a registered plant: "
        "fuel, tracking, jerk, shifts, solve and step times (wall and CPU), fallbacks, "
        "drivability violations, pedal overlap and infeasible time. With --start where "
        "the trace moves, the car starts in the trimmed steady state at the trace's speed "
        "and acceleration there (mean-value plant).",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    # the choices come from the registry (the controllers, the MPC): add the arguments
    # only when this command is used, not on every start of ptctrl
    parser.complete_on_use(_add_arguments)


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    from ptctrl.evaluation.registry import CONTROLLERS, PLANTS
    from ptctrl.mpc.solvers import SOLVERS

    parser.add_argument(
        "--cycle", required=True, help="udds, hwfet, wltc, nedc or a CSV file (time_s,speed_kmh)"
    )
    parser.add_argument("--controller", default="baseline", choices=sorted(CONTROLLERS))
    parser.add_argument("--plant", default="mvem", choices=sorted(PLANTS))
    add_segment_options(parser)
    parser.add_argument(
        "--dt", type=number("s", gt=0.0, le=MAX_DT), default=0.1, help="controller period [s]"
    )
    parser.add_argument(
        "--grade",
        type=number(
            "%", ge=-MAX_GRADE_PERCENT, le=MAX_GRADE_PERCENT, why="no car climbs a steeper road"
        ),
        default=0.0,
        help=f"road grade [%%] the controller is told (and the plant's, unless --road-grade), "
        f"within +-{MAX_GRADE_PERCENT:g}",
    )
    parser.add_argument("--solver", choices=sorted(SOLVERS), help="MPC solver")
    parser.add_argument(
        "--horizon", type=integer(ge=1, le=MAX_HORIZON, what="stages"), help="MPC horizon [stages]"
    )
    parser.add_argument(
        "--out", type=output_folder, help="write plots, trajectory CSV and JSON to this folder"
    )
    add_feedback_options(parser)
    parser.add_argument("--json", action="store_true", help="print the KPIs as JSON")
    add_parameter_options(parser)
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from ptctrl.cycles import load_cycle

    # the inputs first: a bad cycle, segment or parameter file fails before the stack loads
    full = load_cycle(args.cycle)
    segment = cycle_segment(full, args.start, args.duration)
    params = parameter_overrides(args)

    from ptctrl.evaluation.runner import grade_rad, run_closed_loop

    options = {k: getattr(args, k) for k in ("solver", "horizon") if getattr(args, k) is not None}
    # a --start runs from the trace's state there (a trimmed state where it moves); the
    # run covers the same segment, re-timed to start at 0
    run = run_closed_loop(
        args.controller,
        full if args.start else segment,
        plant=args.plant,
        params=params,
        grade=grade_rad(args.grade),
        dt=args.dt,
        options=options,
        start=args.start or None,
        duration=segment.duration if args.start else None,
        **feedback_arguments(args, params),
    )
    summary = run.kpis.summary()
    if run.feedback == "sensors":
        summary["estimation"] = run.estimation_errors().to_dict()
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        run.plot().savefig(args.out / "closed_loop.png", dpi=110, bbox_inches="tight")
        run.run.result.to_dataframe().to_csv(args.out / "trajectory.csv")
        kpis = run.kpis.to_dict()
        if run.feedback == "sensors":
            fig = run.plot_estimates()
            fig.savefig(args.out / "estimates.png", dpi=110, bbox_inches="tight")
            kpis["estimation"] = summary["estimation"]
        (args.out / "kpis.json").write_text(json.dumps(kpis, indent=2))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        for key, value in summary.items():
            if isinstance(value, dict):
                value = ", ".join(f"{k} {v:.3g}" for k, v in value.items())
            print(f"{key:>28}: {value:.4g}" if isinstance(value, float) else f"{key:>28}: {value}")
    return 0
