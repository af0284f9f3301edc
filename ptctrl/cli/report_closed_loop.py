"""``ptctrl report closed-loop``: controllers compared on one cycle, as an HTML report."""

from __future__ import annotations

import argparse
from pathlib import Path

from ptctrl.cli.common import (
    add_feedback_options,
    add_parameter_options,
    add_segment_options,
    cycle_segment,
    feedback_arguments,
    parameter_overrides,
)
from ptctrl.cli.options import output_folder
from ptctrl.errors import ParameterError

__all__ = ["DEFAULT_DURATION", "register_closed_loop"]

#: Segment length without ``--duration`` [s] (shorter if the cycle ends first).
DEFAULT_DURATION = 120.0

EXAMPLE = """\
examples:
  ptctrl report closed-loop --out out/closed-loop
  ptctrl report closed-loop --cycle wltc --start 0 --duration 300 --controllers baseline \\
      throttle-mpc --out /tmp/cl
  ptctrl report closed-loop --start 250 --duration 60 --controllers thesis production \\
      --out /tmp/cl-moving
  ptctrl report closed-loop --duration 120 --controllers production shift-mpc --sensors \\
      --road-grade 4 --mass-factor 1.2 --out /tmp/cl-sensors

The folder gets index.html (KPI table, drivability violations by kind, speed/gear/throttle/
engine-speed traces, histogram of controller step times) and kpis.json. With --sensors
every controller runs on the sensor set behind the road-grade and mass estimator, and the
report adds the estimator's errors and its estimates against the plant's truth, with
their error bands. --robustness DIR
adds the tables and figures of a control-robustness study written to DIR by
'ptctrl study run control-robustness --out DIR'.
"""


def register_closed_loop(sub: argparse._SubParsersAction) -> None:
    """Add the ``closed-loop`` report to the ``report`` command's subcommands."""
    parser = sub.add_parser(
        "closed-loop",
        help="controllers compared in closed loop on a drive cycle",
        description="Drive a cycle (segment) with each controller on the nonlinear powertrain "
        "and write the comparison report. With --start where the trace moves, every car "
        "starts in the trimmed steady state at the trace's speed there.",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--cycle", default="udds", help="udds, hwfet, wltc, nedc or a CSV")
    add_segment_options(parser, start=0.0)
    parser.add_argument(
        "--controllers",
        nargs="+",
        default=["baseline", "throttle-mpc"],
        help="controller names (see 'ptctrl closed-loop --help')",
    )
    parser.add_argument(
        "--robustness",
        type=Path,
        metavar="DIR",
        help="add the tables and figures of a control-robustness study written to DIR "
        "('ptctrl study run control-robustness --out DIR')",
    )
    add_feedback_options(parser)
    parser.add_argument("--out", type=output_folder, required=True, help="output folder")
    add_parameter_options(parser)
    parser.set_defaults(func=_run)


def _run(args: argparse.Namespace) -> int:
    from ptctrl.controllers.drivability import DrivabilityConstraints
    from ptctrl.cycles import load_cycle
    from ptctrl.evaluation.registry import CONTROLLERS
    from ptctrl.evaluation.runner import run_closed_loop
    from ptctrl.reports.closed_loop_report import write_closed_loop_report
    from ptctrl.study.control_robustness import RobustnessResult

    unknown = [name for name in args.controllers if name not in CONTROLLERS]
    if unknown:
        raise ParameterError(
            f"--controllers: unknown controller {', '.join(map(repr, unknown))}; known: "
            f"{', '.join(sorted(CONTROLLERS))}"
        )
    # read before the runs: a wrong folder fails at once, not after minutes of simulation
    robustness = RobustnessResult.load(args.robustness) if args.robustness else None
    # the default duration ends at the end of a shorter cycle; a given one must fit
    duration = DEFAULT_DURATION if args.duration is None else args.duration
    full = load_cycle(args.cycle)
    cycle = cycle_segment(full, args.start, duration, clip=args.duration is None)
    params = parameter_overrides(args)
    feedback = feedback_arguments(args, params)
    runs = {}
    for name in args.controllers:
        print(f"{name} on {cycle.name} ...", flush=True)
        # a --start runs from the trace's state there (trimmed where it moves), over the
        # same segment, as 'ptctrl closed-loop --start' does
        runs[name] = run_closed_loop(
            name,
            full if args.start else cycle,
            params=params,
            dt=0.1,
            start=args.start or None,
            duration=cycle.duration if args.start else None,
            **feedback,
        )
    path = write_closed_loop_report(
        runs,
        args.out,
        constraints=DrivabilityConstraints.from_parameters(params),
        robustness=robustness,
    )
    print(f"wrote {path}")
    return 0
