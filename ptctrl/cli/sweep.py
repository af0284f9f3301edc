"""``ptctrl sweep SPEC.toml``: a grid or Monte Carlo sweep on a process pool or Dask."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ptctrl.cli.options import integer, output_file
from ptctrl.errors import PtctrlError

__all__ = ["MAX_WORKERS", "register", "resolve_spec_path"]

#: Largest local process pool.
MAX_WORKERS = 1024

EXAMPLE = """\
examples:
  ptctrl sweep converter_blade_angles                  # a packaged example, by name
  ptctrl sweep my_sweep.toml --workers 2 --out results/my_sweep.csv
  ptctrl sweep my_sweep.toml --scheduler tcp://10.0.0.5:8786 --json > summary.json

A spec names a task (converter-characteristic, operating-point/trim, cycle), its
[options], values held in every case ([fixed]) and the swept variables ([parameters]):
a grid (values = [...] or start/stop/num) or a Monte Carlo sample (distribution =
"uniform"/"normal" with samples and seed). Variables are plant parameters by path
(converter.alpha_t), the task's own variables (w_p; held states and inputs of an
operating point) and controller weights (driver.kp, shift.hysteresis_kmh, ...); an
optional unit converts to SI. The examples are in ptctrl/data/sweeps/.

Every case runs on a local process pool (default: one worker per CPU) or, with
--scheduler, on an existing Dask cluster whose workers have ptctrl installed. The table
has one row per case in case order: case, the swept variables (SI), the task's outputs,
status, error_type and error_message; a failing case is a row with status 'failed' and
does not stop the sweep (exit code 0). The table goes to --out, else the spec's output,
else <spec name>.parquet (with pyarrow) or .csv; the format follows the suffix
(.parquet needs pyarrow: pip install pyarrow). --scheduler needs pip install
'ptctrl[sweep]'.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` command."""
    parser = subparsers.add_parser(
        "sweep",
        help="run a grid or Monte Carlo sweep (local pool or Dask cluster)",
        description="Run a sweep specification and gather one table (CSV or Parquet).",
        epilog=EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("spec", metavar="SPEC", help="sweep TOML file or packaged example name")
    parser.add_argument(
        "--scheduler",
        type=_scheduler_address,
        metavar="ADDRESS",
        help="address of an existing Dask scheduler, e.g. tcp://10.0.0.5:8786",
    )
    parser.add_argument(
        "--workers",
        type=integer(ge=0, le=MAX_WORKERS, what="processes"),
        metavar="N",
        help="local process pool size (default: CPUs; 0: run in this process)",
    )
    parser.add_argument(
        "--out",
        type=output_file(".csv", ".parquet"),
        metavar="FILE",
        help="table file (.csv, or .parquet with pyarrow)",
    )
    parser.add_argument(
        "--json", action="store_true", help="print the summary and every row as JSON"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.set_defaults(func=_run)


def _scheduler_address(text: str) -> str:
    """``--scheduler``: a Dask address ``[protocol://]host:port``."""
    host, sep, port = text.rpartition(":")
    if not sep or not host.strip("/") or not port.isdigit():
        raise argparse.ArgumentTypeError(
            f"'{text}' is not a scheduler address [protocol://]host:port, e.g. tcp://10.0.0.5:8786"
        )
    return text


def resolve_spec_path(text: str) -> Path:
    """``text`` as a file if it exists, else the packaged example of that name."""
    from ptctrl.sweep import packaged_sweep_spec

    path = Path(text)
    if path.is_file():
        return path
    if path.parent == Path("."):  # a bare name: a packaged example
        return packaged_sweep_spec(path.name)
    raise FileNotFoundError(2, "No such file or directory", str(path))


def _format_summary(summary: dict, output: Path) -> str:
    lines = [
        f"sweep '{summary['title']}': {summary['cases']} cases ({summary['kind']}, task "
        f"{summary['task']})",
    ]
    if summary["backend"] == "dask":
        where = f"on Dask cluster {summary['scheduler']} ({summary['workers']} workers)"
    elif summary["backend"] == "local":
        where = f"on a local process pool ({summary['workers']} workers)"
    else:
        where = "in this process"
    lines.append(f"ran {where} in {summary['wall_time_s']:.1f} s")
    failed = summary["failed"]
    detail = ", ".join(f"{k}: {v}" for k, v in summary["failures_by_type"].items())
    lines.append(f"ok {summary['ok']}, failed {failed}" + (f" ({detail})" if failed else ""))
    lines.append(f"wrote {output} ({summary['cases']} rows)")
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    import pandas as pd

    from ptctrl.sweep import load_sweep_spec, run_sweep
    from ptctrl.sweep.results import parquet_available

    if args.out is not None and args.out.suffix.lower() == ".parquet" and not parquet_available():
        # refuse before the sweep runs, not when its table is written
        raise PtctrlError(
            f"--out {args.out}: writing Parquet needs pyarrow (pip install pyarrow), or "
            "name a .csv file"
        )
    spec = load_sweep_spec(resolve_spec_path(args.spec))
    result = run_sweep(
        spec,
        scheduler=args.scheduler,
        workers=args.workers,
        progress=False if args.no_progress or args.json else None,
    )
    output = result.write(args.out)
    summary = {**result.summary(), "output": str(output)}
    if args.json:
        print(json.dumps({**summary, "rows": result.records()}, indent=2, allow_nan=False))
        return 0
    columns = ["case", *spec.variable_names, *result.outputs, "status"]
    with pd.option_context("display.max_rows", 40, "display.width", 160):
        print(result.table[columns].to_string(max_rows=40, float_format=lambda v: f"{v:.6g}"))
    for _, row in result.failures().head(10).iterrows():
        print(f"case {row['case']}: {row['error_type']}: {row['error_message']}")
    print(_format_summary(summary, output))
    return 0
