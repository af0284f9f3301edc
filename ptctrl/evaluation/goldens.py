"""Golden closed-loop scenarios: short runs whose KPIs are kept as JSON with tolerances.

``python -m ptctrl.evaluation.goldens --golden-dir DIR --regenerate`` reruns every
scenario, rewrites ``DIR/<scenario>.json`` and prints what changed; without
``--regenerate`` it only compares. ``DIR`` defaults to ``tests/closed_loop/golden`` under
the working directory (the repository's goldens, when run from its root); the functions
always take the folder as an argument. Tolerances are per field: wide enough for
floating-point and solver-timing noise (the closed loop is deterministic apart from
wall-clock figures, which are not compared), narrow enough that a change of a cost weight
or of a plant parameter shows (``tests/closed_loop/test_regression.py`` checks both).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ptctrl.cycles import DriveCycle, load_cycle
from ptctrl.evaluation.runner import ClosedLoopRun, grade_rad, run_closed_loop

__all__ = [
    "DEFAULT_GOLDEN_DIR",
    "SCENARIOS",
    "TOLERANCES",
    "Scenario",
    "compare",
    "golden_path",
    "golden_record",
    "hill_cycle",
    "load_golden",
    "main",
    "run_scenario",
    "write_golden",
]

#: The command line's golden folder when ``--golden-dir`` is not given, relative to the
#: working directory: the repository's goldens when run from its root.
DEFAULT_GOLDEN_DIR = Path("tests") / "closed_loop" / "golden"

#: Compared KPIs and their tolerances: ``abs`` and ``rel`` (a value passes within either).
TOLERANCES: dict[str, dict[str, float]] = {
    "distance_km": {"abs": 1e-3, "rel": 2e-3},
    # the MPC's UDDS segment moved by 0.7 % when only the plant integrator's step
    # partition changed (a decision near a threshold falls one sample earlier or later)
    "fuel_g": {"abs": 0.05, "rel": 1.5e-2},
    "speed_rms_error_kmh": {"abs": 0.02, "rel": 0.03},
    "speed_max_error_kmh": {"abs": 0.1, "rel": 0.03},
    # a shift's slip phase lasts a few ms, so the 10 Hz jerk depends on where it falls
    # between samples: changing only the integrator's step partition moved it by 5.4 %
    "jerk_rms_m_s3": {"abs": 0.02, "rel": 0.08},
    "shifts": {"abs": 0.0, "rel": 0.0},
    "fallbacks": {"abs": 0.0, "rel": 0.0},
}


def hill_cycle() -> DriveCycle:
    """30 s hill climb: pull away on the grade, 0 → 40 km/h in 12 s, then hold 40 km/h."""
    t = np.array([0.0, 1.0, 13.0, 30.0])
    v = np.array([0.0, 0.0, 40.0, 40.0])
    return DriveCycle.from_arrays("hill5", t, v)


@dataclass(frozen=True)
class Scenario:
    """A golden scenario: controller on a cycle segment, optional grade and options."""

    name: str
    controller: str
    cycle: str  # "udds:0:60" (name:start:duration) or "hill5"
    grade_percent: float = 0.0
    options: Mapping[str, Any] = field(default_factory=dict)

    def drive_cycle(self) -> DriveCycle:
        if self.cycle == "hill5":
            return hill_cycle()
        name, start, duration = self.cycle.split(":")
        return load_cycle(name).segment(float(start), float(duration))


#: The scenarios kept as goldens.
SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario("udds60_baseline", "baseline", "udds:0:60"),
        Scenario("udds60_throttle_mpc", "throttle-mpc", "udds:0:60"),
        Scenario("hill5_baseline", "baseline", "hill5", grade_percent=5.0),
        Scenario("hill5_throttle_mpc", "throttle-mpc", "hill5", grade_percent=5.0),
    )
}


def run_scenario(
    scenario: Scenario,
    *,
    params: Mapping[str, float] | None = None,
    options: Mapping[str, Any] | None = None,
) -> ClosedLoopRun:
    """Run ``scenario`` (optionally with changed plant parameters or controller options)."""
    return run_closed_loop(
        scenario.controller,
        scenario.drive_cycle(),
        params=params,
        grade=grade_rad(scenario.grade_percent),
        options={**scenario.options, **(options or {})},
    )


def golden_record(scenario: Scenario, run: ClosedLoopRun) -> dict[str, Any]:
    """The JSON content of a golden file for ``run``."""
    values = run.kpis.to_dict()
    return {
        "scenario": scenario.name,
        "controller": scenario.controller,
        "cycle": scenario.cycle,
        "grade_percent": scenario.grade_percent,
        "kpis": {k: values[k] for k in TOLERANCES},
        "tolerances": TOLERANCES,
        "info": {
            "time_in_gear_s": values["time_in_gear_s"],
            "solve_ms_p50": values["solve_ms"].get("p50"),
            "note": "info is not compared (wall-clock figures vary from machine to machine)",
        },
    }


def golden_path(name: str, golden_dir: Path) -> Path:
    """The golden file of scenario ``name`` in ``golden_dir``."""
    return Path(golden_dir) / f"{name}.json"


def load_golden(name: str, golden_dir: Path) -> dict[str, Any]:
    """The golden record of scenario ``name`` from ``golden_dir``."""
    return json.loads(golden_path(name, golden_dir).read_text())


def write_golden(record: Mapping[str, Any], golden_dir: Path) -> Path:
    """Write ``record`` (:func:`golden_record`) into ``golden_dir`` (created if missing)."""
    path = golden_path(str(record["scenario"]), golden_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
    return path


def compare(kpis: Mapping[str, Any], golden: Mapping[str, Any]) -> list[str]:
    """Fields of ``kpis`` outside the golden's tolerances, as readable lines (empty: pass)."""
    failures = []
    for key, tol in golden["tolerances"].items():
        want, got = float(golden["kpis"][key]), float(kpis[key])
        if not (np.isfinite(want) and np.isfinite(got)):
            if np.isfinite(want) != np.isfinite(got):
                failures.append(f"{key}: golden {want}, got {got}")
            continue
        bound = max(tol["abs"], tol["rel"] * abs(want))
        if abs(got - want) > bound:
            failures.append(f"{key}: golden {want:.6g}, got {got:.6g} (tolerance ±{bound:.3g})")
    return failures


def _diff(old: Mapping[str, Any] | None, new: Mapping[str, Any]) -> list[str]:
    if old is None:
        return ["  (new golden)"]
    lines = []
    for key, value in new["kpis"].items():
        before = old.get("kpis", {}).get(key)
        if before != value:
            lines.append(f"  {key}: {before} -> {value}")
    return lines or ["  (unchanged)"]


def main(argv: Sequence[str] | None = None) -> int:
    """Compare the scenarios with their goldens, or ``--regenerate`` them (prints the diff)."""
    parser = argparse.ArgumentParser(
        prog="python -m ptctrl.evaluation.goldens",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--regenerate", action="store_true", help="rewrite the golden files")
    parser.add_argument("--only", action="append", choices=sorted(SCENARIOS), help="scenario")
    parser.add_argument(
        "--golden-dir",
        type=Path,
        default=None,
        metavar="DIR",
        help=f"folder of the golden files (default: {DEFAULT_GOLDEN_DIR} under the "
        "working directory, which must exist)",
    )
    args = parser.parse_args(argv)
    golden_dir: Path = args.golden_dir
    if golden_dir is None:
        golden_dir = DEFAULT_GOLDEN_DIR
        if not golden_dir.is_dir():
            # the default is a guess about the working directory: never create it
            parser.error(
                f"no golden folder {golden_dir} under {Path.cwd()}: run from the repository "
                "root or pass --golden-dir DIR"
            )
    elif not args.regenerate and not golden_dir.is_dir():
        parser.error(f"no golden folder {golden_dir}")
    status = 0
    for name in args.only or sorted(SCENARIOS):
        scenario = SCENARIOS[name]
        run = run_scenario(scenario)
        record = golden_record(scenario, run)
        path = golden_path(name, golden_dir)
        old = json.loads(path.read_text()) if path.is_file() else None
        if args.regenerate:
            write_golden(record, golden_dir)
            print(f"{name}: written {path}")
            print("\n".join(_diff(old, record)))
        elif old is None:
            print(f"{name}: no golden file {path} (run with --regenerate)")
            status = 1
        else:
            failures = compare(record["kpis"], old)
            print(f"{name}: {'ok' if not failures else 'FAILED'}")
            for line in failures:
                print(f"  {line}")
            status = status or int(bool(failures))
    return status


if __name__ == "__main__":
    sys.exit(main())
