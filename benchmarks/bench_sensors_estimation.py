"""A controller on sensors (with the road-grade and mass EKF) against the same controller
on truth, under an unannounced grade profile and a payload unknown to the controller.

Scenario (issue 17): the plant's grade runs 0 → +6 % → −6 % → 0 along the road (ramps
of ``--ramp`` m, holds of ``--hold`` m, from ``--lead`` m; the distance is the reference
trace's, which the car follows within its tracking error; ``--profile time`` takes the
breakpoints as seconds instead, with the road changing under a car at rest) and its mass
is ``--mass`` times the controller's. Three runs of ``--controller`` on ``--cycle`` from ``--start``
for ``--duration`` s:

- ``truth``: the plant's signals, the grade announced 0 (the controller's default view);
- ``oracle``: the plant's signals, the true grade announced every sample, as the model's
  equivalent grade (mass folded in: the best a fixed-mass model can be told);
- ``sensors``: the default sensor set (``[sensors]``) and the EKF, its grade announced;
- ``sensors_oracle`` (diagnostic, not by default): the sensors and the EKF's states, the
  true equivalent grade announced: what the estimated grade costs against the states.

Prints per run: fuel [g], speed RMS error [km/h], jerk RMS [m/s³], shifts, CPU and wall
time [s]; for ``sensors`` the grade error RMS [% grade] and the largest mass error [%]
after ``--settle`` s, and the sensors-vs-truth / sensors-vs-oracle differences against
the issue's acceptance (speed RMS within 0.2 km/h, fuel within 1 %, shifts and jerk
within 10 %). ``--json FILE`` writes the figures, ``--trace FILE`` the runs' time
series (``.npz``: speed, acceleration, pedals; for the sensor runs the estimate, the
announced grade and the learning flags); ``--tuning FIELD=VALUE`` (repeatable) sets a
:class:`~ptctrl.mpc.road_estimation.RoadEkfTuning` field and ``--announce-length`` the
announced grade's smoothing, for studies of them.

Run ``python benchmarks/bench_sensors_estimation.py --cycle udds`` (full cycle, the
shift MPC: ~2 min of CPU on truth, ~4 on sensors) or on a segment with ``--start`` and
``--duration``; measured figures in ``docs/concepts/sensors-and-estimation.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

import numpy as np


def grade_profile(
    lead: float, ramp: float, hold: float, peak_percent: float, distance: Any = None
) -> Any:
    """The plant's grade [rad] as a function of time [s]: 0 → +peak → −peak → 0.

    With ``distance`` (a function of time [s] → distance [m]) the breakpoints ``lead``,
    ``ramp`` and ``hold`` are distances [m] along the road: a road's grade does not
    change under a car at rest.
    """
    x = np.cumsum([0.0, lead, ramp, hold, 2 * ramp, hold, ramp])
    g = np.array([0.0, 0.0, 1.0, 1.0, -1.0, -1.0, 0.0]) * peak_percent / 100.0

    def grade(time_s: float) -> float:
        at = time_s if distance is None else distance(time_s)
        return float(math.atan(np.interp(at, x, g)))

    return grade


def trace_distance(cycle: Any, start: float) -> Any:
    """Distance [m] of the reference trace from ``start`` as a function of run time [s]
    (the car follows the trace within its tracking error)."""
    t = np.arange(start, cycle.duration + 0.05, 0.05)
    v = np.asarray(cycle.speed_at(t), float)
    s = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * 0.05)])

    def distance(time_s: float) -> float:
        return float(np.interp(time_s, t - start, s))

    return distance


class Oracle:
    """Wraps a controller and announces the true equivalent grade every sample."""

    def __init__(self, inner: Any, grade: Any, mass_factor: float, c_r: float) -> None:
        self.inner, self.grade, self.k, self.c_r = inner, grade, mass_factor, c_r

    @property
    def measurements(self) -> Any:
        return self.inner.measurements

    def reset(self, t0: float) -> None:
        self.inner.reset(t0)

    def step(self, t: float, y: Any) -> Any:
        from ptctrl.mpc.sensor_feedback import announce_grade

        th = self.grade(t)
        s = self.k * (math.sin(th) + self.c_r * math.cos(th)) - self.c_r
        announce_grade(self.inner, math.asin(s))
        return self.inner.step(t, y)


def parser() -> argparse.ArgumentParser:
    """The scenario's options (module docstring)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--cycle", default="udds")
    ap.add_argument("--controller", default="shift-mpc")
    ap.add_argument("--start", type=float, default=0.0)
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--profile", choices=("distance", "time"), default="distance")
    ap.add_argument("--lead", type=float, default=1000.0, help="[m] (or [s] with time)")
    ap.add_argument("--ramp", type=float, default=150.0, help="[m] (or [s])")
    ap.add_argument("--hold", type=float, default=2000.0, help="[m] (or [s])")
    ap.add_argument("--peak", type=float, default=6.0, help="grade [%%]")
    ap.add_argument("--mass", type=float, default=1.2, help="plant mass / controller's")
    ap.add_argument("--settle", type=float, default=30.0)
    ap.add_argument("--runs", default="truth,oracle,sensors")
    ap.add_argument("--json", default=None)
    ap.add_argument(
        "--tuning",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="an estimator tuning field (RoadEkfTuning), repeatable",
    )
    ap.add_argument(
        "--announce-length",
        type=float,
        default=None,
        help="[m] SensorFeedback.ANNOUNCE_LENGTH for this run (a study of it)",
    )
    ap.add_argument("--trace", default=None, help="write the runs' time series (.npz)")
    return ap


def measure(args: argparse.Namespace) -> dict[str, dict[str, float]]:
    """Figures per run (``truth``, ``oracle``, ``sensors``) of the scenario ``args``."""
    import ptctrl.evaluation.runner as runner
    import ptctrl.progress as progress
    from ptctrl.cycles import load_cycle
    from ptctrl.plant.driveline import RoadLoad
    from ptctrl.powertrain import default_parameters
    from ptctrl.sensors import SensorSet

    progress.set_quiet(True)
    cycle = load_cycle(args.cycle)
    values = default_parameters()
    road = RoadLoad.from_parameters(values)
    along = trace_distance(cycle, args.start) if args.profile == "distance" else None
    grade = grade_profile(args.lead, args.ramp, args.hold, args.peak, along)
    from ptctrl.mpc.road_estimation import RoadEkfTuning

    if args.announce_length is not None:
        from ptctrl.mpc.sensor_feedback import SensorFeedback

        SensorFeedback.ANNOUNCE_LENGTH = args.announce_length
    fields = dict(kv.split("=", 1) for kv in args.tuning)
    tuning = RoadEkfTuning(**{k: float(v) for k, v in fields.items()})
    common: dict[str, Any] = dict(
        estimator_tuning=tuning,
        start=args.start,
        duration=args.duration,
        road_grade=grade,
        mass_factor=args.mass,
    )
    out: dict[str, dict[str, float]] = {}
    traces: dict[str, np.ndarray] = {}
    make = runner.make_controller
    for name in args.runs.split(","):
        if name in ("oracle", "sensors_oracle"):

            def oracle(n: str, ctx: Any) -> Any:
                return Oracle(make(n, ctx), grade, args.mass, float(road.c_r))

            runner.make_controller = oracle  # type: ignore[assignment]
        on_sensors = name.startswith("sensors")
        sensors = SensorSet.from_parameters(values) if on_sensors else None
        c0, w0 = time.process_time(), time.perf_counter()
        try:
            run = runner.run_closed_loop(
                args.controller,
                cycle,
                sensors=sensors,
                **common,
            )
        finally:
            runner.make_controller = make
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        k = run.kpis
        row = {
            "fuel_g": k.fuel_g,
            "speed_rms_error_kmh": k.speed_rms_error_kmh,
            "jerk_rms_m_s3": k.jerk_rms_m_s3,
            "shifts": float(k.shifts),
            "cpu_s": cpu,
            "wall_s": wall,
        }
        if on_sensors:
            errors = run.estimation_errors(args.settle)  # against the plant's grade and mass
            row["grade_rms_error_percent"] = errors.grade_rms_error_percent
            row["mass_max_error_percent"] = errors.mass_max_error_percent
            row["mass_final_error_percent"] = errors.mass_final_error_percent
            est = [a.info["estimate"] for a in run.run.actions]
            true = np.asarray(run.run.result["vehicle.grade"], float)
            keys = ("grade", "equivalent_grade", "announced_grade", "mass_factor")
            for key in (*keys, "grade_std", "mass_factor_std", "adapt", "adapt_mass"):
                traces[f"{name}.estimate.{key}"] = np.array([float(e[key]) for e in est])
            traces[f"{name}.true_grade"] = true
        res = run.run.result
        traces[f"{name}.t"] = res.t
        for path in ("vehicle.v", "vehicle.a", "engine.throttle", "brake.command"):
            traces[f"{name}.{path}"] = np.asarray(res[path], float)
        out[name] = row
    if getattr(args, "trace", None):
        np.savez_compressed(args.trace, **traces)  # type: ignore[arg-type]
    return out


def percent(value: float, reference: float) -> float:
    """``value`` against ``reference`` [%] (``nan`` for a zero reference, e.g. the jerk of
    a segment the car spends at rest)."""
    return 100 * (value / reference - 1) if reference else float("nan")


def comparisons(out: dict[str, dict[str, float]]) -> dict[str, float]:
    """The sensors run against truth and oracle: speed RMS [km/h], fuel, jerk and shifts
    [%] differences (acceptance: 0.2 km/h, 1 %, 10 %, 10 %)."""
    res: dict[str, float] = {}
    s = out.get("sensors")
    for ref in ("truth", "oracle"):
        if s is None or ref not in out:
            continue
        r = out[ref]
        res[f"vs_{ref}_speed_rms_kmh"] = s["speed_rms_error_kmh"] - r["speed_rms_error_kmh"]
        res[f"vs_{ref}_fuel_percent"] = percent(s["fuel_g"], r["fuel_g"])
        res[f"vs_{ref}_jerk_percent"] = percent(s["jerk_rms_m_s3"], r["jerk_rms_m_s3"])
        same = s["shifts"] == r["shifts"]  # also 0 against 0, where a ratio is undefined
        res[f"vs_{ref}_shifts_percent"] = 0.0 if same else percent(s["shifts"], r["shifts"])
    return res


def run(quick: bool) -> Any:
    """``python benchmarks/run.py sensors_estimation [--quick]``: the default scenario
    on the full UDDS (``--quick``: its first 120 s), as figures."""
    from run import Figure

    out = measure(parser().parse_args(["--duration", "120"] if quick else []))
    for name, row in out.items():
        for key, value in row.items():
            yield Figure(f"{name}_{key}", value, "")
    for key, value in comparisons(out).items():
        yield Figure(f"sensors_{key}", value, "(sensors minus reference)")


def main() -> None:
    args = parser().parse_args()
    out = measure(args)
    for name, row in out.items():
        print(name, {a: round(b, 4) for a, b in row.items()}, flush=True)
    diff = comparisons(out)
    for ref in ("truth", "oracle"):
        if f"vs_{ref}_fuel_percent" in diff:
            print(
                f"sensors vs {ref}: speed RMS {diff[f'vs_{ref}_speed_rms_kmh']:+.3f} km/h"
                f" (<= 0.2), fuel {diff[f'vs_{ref}_fuel_percent']:+.2f} % (|.| <= 1), jerk"
                f" {diff[f'vs_{ref}_jerk_percent']:+.1f} % (|.| <= 10), shifts"
                f" {diff[f'vs_{ref}_shifts_percent']:+.1f} % (|.| <= 10)"
            )
    if "sensors" in out:
        s = out["sensors"]
        print(
            f"estimator after {args.settle:g} s: grade RMS error "
            f"{s['grade_rms_error_percent']:.3f} % grade (<= 0.5), mass error max "
            f"{s['mass_max_error_percent']:.2f} % (<= 5)"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"args": vars(args), "runs": out}, fh, indent=2)


if __name__ == "__main__":
    main()
