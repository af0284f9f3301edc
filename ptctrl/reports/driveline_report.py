"""HTML report and JSON of the driveline vibration analysis (thesis §6.2).

:func:`write_driveline_report` writes ``index.html`` (self-contained: figures embedded as
PNG data URIs through :class:`~ptctrl.reports.html.HtmlPage`) and ``driveline.json`` for a
:class:`~ptctrl.analysis.driveline_modes.DrivelineAnalysis`: the modes per gear and lock-up
state, the gain from engine torque to vehicle acceleration, and what they mean for
driveability.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ptctrl.analysis.driveline_modes import (
    MECHANICAL_PARTICIPATION,
    SHAFT_ENERGY_SHARE,
    DrivelineAnalysis,
    DrivelineCase,
)
from ptctrl.reports.html import HtmlPage, clip_roundoff
from ptctrl.units import rad_s_to_rpm, rad_to_deg

__all__ = ["driveability_text", "write_driveline_report"]

#: Torque step the text quotes tip-in oscillations for [N·m].
TIP_IN_STEP = 10.0


def _range(values: list[float], fmt: str = ".2f") -> str:
    lo, hi = min(values), max(values)
    return f"{lo:{fmt}}" if f"{lo:{fmt}}" == f"{hi:{fmt}}" else f"{lo:{fmt}}–{hi:{fmt}}"


def _cases(analysis: DrivelineAnalysis, lockup: str) -> list[DrivelineCase]:
    return [c for (_, s), c in analysis.cases.items() if s == lockup]


def driveability_text(analysis: DrivelineAnalysis) -> list[str]:
    """Paragraphs on shuffle, tip-in oscillation and the open converter's damping, with the
    analysis's numbers (needs both lock-up states for the comparison paragraphs)."""
    locked, open_ = _cases(analysis, "locked"), _cases(analysis, "open")
    out: list[str] = []
    shuffles = [(c, c.shuffle) for c in locked if c.shuffle is not None]
    if shuffles:
        first, last = shuffles[0], shuffles[-1]
        sources = [s.damping_sources for _, s in shuffles]
        tire = [d.get("tire", 0.0) for d in sources]
        shaft = [d.get("drive_shaft", 0.0) for d in sources]
        peaks = [c.resonance_db()[0] for c, _ in shuffles]
        out.append(
            "Shuffle. With the lock-up clutch closed, crank, pump, turbine and gearbox swing "
            "as one inertia against the vehicle on the drive shafts and tires. Reflected to "
            f"the wheel that inertia is {first[0].estimate.J_engine:.3g} kg·m² in gear "
            f"{first[0].gear} and {last[0].estimate.J_engine:.3g} kg·m² in gear "
            f"{last[0].gear} (it grows with the square of the ratio), against "
            f"{first[0].estimate.J_vehicle:.3g} kg·m² of wheel and vehicle, so the shuffle "
            f"mode falls from {last[1].frequency_hz:.2f} Hz in gear {last[0].gear} to "
            f"{first[1].frequency_hz:.2f} Hz in gear {first[0].gear}. Its damping ratio is "
            f"{_range([s.damping_ratio for _, s in shuffles])}: most of it comes from the "
            f"tire's slip (ζ contribution {_range(tire)}), the drive-shaft damper adds "
            f"{_range(shaft)} and the engine next to nothing. This is the fore-aft bucking "
            "the passengers feel: the acceleration response to engine torque peaks "
            f"{_range(peaks, '.1f')} dB above its quasi-static level at the shuffle frequency."
        )
        amp = [TIP_IN_STEP * s.tip_in_amplitude for _, s in shuffles]
        out.append(
            "Tip-in oscillation. A quick step of engine torque (tip-in, or back-out) rings "
            f"the shuffle mode: per {TIP_IN_STEP:g} N·m of torque step the locked driveline's "
            f"acceleration oscillates with an amplitude of {_range(amp, '.3f')} m/s² (largest "
            "in first gear, where the reflected engine inertia and the torque multiplication "
            "are largest), decaying with the damping ratio above. Engine-torque rate limits, "
            "shaped tip-in torque and active damping in the engine torque path exist to "
            "avoid exciting it."
        )
    pairs = [
        (o, lk)
        for o in open_
        for lk in locked
        if o.gear == lk.gear and o.response_mode is not None and lk.shuffle is not None
    ]
    if pairs:
        resp = [o.response_mode for o, _ in pairs]
        torsion = [o.shuffle for o, _ in pairs if o.shuffle is not None]
        conv = [m.damping_sources.get("converter", 0.0) for m in resp if m is not None]
        ratio = [
            lk.shuffle.tip_in_amplitude / o.shuffle.tip_in_amplitude
            for o, lk in pairs
            if o.shuffle is not None and lk.shuffle is not None and o.shuffle.tip_in_amplitude
        ]
        peaks_open = [o.resonance_db()[0] for o, _ in pairs]
        text = (
            "Why the open converter damps it. With the lock-up clutch open the engine and "
            "pump are coupled to the turbine only through the fluid, whose torque depends on "
            "the slip: a damper between the engine-side inertia and the rest of the "
            "driveline. Engine torque now reaches the vehicle through a mode at "
            f"{_range([m.frequency_hz for m in resp if m is not None])} Hz with ζ = "
            f"{_range([m.damping_ratio for m in resp if m is not None])} (in the energy "
            f"estimate the converter's slip loss supplies {_range(conv)} of it), so the "
            "acceleration response has no "
            f"resonance (at most {max(peaks_open):.1f} dB above its quasi-static level) and "
            "rolls off above about 1 Hz."
        )
        if torsion:
            text += (
                " The drive shafts keep a torsional mode — turbine and gearbox alone "
                f"against the wheels, at {_range([m.frequency_hz for m in torsion], '.1f')} Hz "
                f"with ζ = {_range([m.damping_ratio for m in torsion])}, about as damped as "
                "the locked shuffle because the converter's fluid inertia keeps its torque "
                "from following the turbine at that frequency — but the converter filters "
                "the engine torque before it gets there: the mode's tip-in amplitude is "
                f"{_range(ratio, '.0f')} times smaller than the locked shuffle's and the "
                f"vehicle holds {100 * max(m.vehicle_share for m in torsion):.1f} % or less "
                "of its energy."
            )
        text += (
            " The price is the converter's slip loss, which is why lock-up is engaged only "
            "where shuffle is acceptable (higher gears, steady driving) and released or "
            "slip-controlled for tip-ins."
        )
        out.append(text)
    return out


def _fmt(x: float | None, digits: str = ".3g") -> object:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    return f"{x:{digits}}"


def _summary_rows(analysis: DrivelineAnalysis) -> list[list[object]]:
    rows = []
    for case in analysis.cases.values():
        s, d = case.shuffle, case.response_mode
        peak_db, peak_hz = case.resonance_db()
        rows.append(
            [
                f"{case.gear}",
                case.lockup,
                f"{case.speed_kmh:g}",
                f"{rad_s_to_rpm(case.operating_point['engine.w']):.0f}",
                case.operating_point.modes["converter.stator"],
                _fmt(s.frequency_hz if s else None, ".2f"),
                _fmt(s.damping_ratio if s else None, ".3f"),
                _fmt(s.tip_in_amplitude if s else None, ".2e"),
                _fmt(100 * s.vehicle_share if s else None, ".1f"),
                _fmt(d.frequency_hz if d else None, ".2f"),
                _fmt(d.damping_ratio if d else None, ".3f"),
                f"{peak_db:+.1f} dB at {peak_hz:.2f} Hz",
                f"{case.estimate.frequency_hz:.2f} / {case.estimate.series_frequency_hz:.2f}"
                if case.lockup == "locked"
                else "—",
            ]
        )
    return rows


def _mode_rows(analysis: DrivelineAnalysis) -> list[list[str]]:
    rows = []
    for case in analysis.cases.values():
        shuffle, dominant = case.shuffle, case.response_mode
        for m in case.mechanical_modes():
            role = []
            if m is shuffle:
                role.append("first torsional (shuffle)")
            if m is dominant:
                role.append("carries the tip-in")
            sources = ", ".join(
                f"{k} {v:.3f}"
                for k, v in sorted(m.damping_sources.items(), key=lambda kv: -abs(kv[1]))
                if abs(v) >= 0.005
            )
            if sources:
                sources += f" (Σ {sum(m.damping_sources.values()):.3f})"
            rows.append(
                [
                    f"gear {case.gear}, {case.lockup}",
                    f"{m.frequency_hz:.2f}",
                    f"{m.damping_ratio:.3f}",
                    f"{m.tip_in_amplitude:.2e}",
                    m.description(),
                    sources or "—",
                    "; ".join(role) or "",
                ]
            )
    return rows


def _point_rows(analysis: DrivelineAnalysis) -> list[list[str]]:
    rows = []
    summaries = [case.point_summary() for case in analysis.cases.values()]
    # the locked converter's flow is 0 up to round-off (-1e-12): 0 against the open ones'
    q_scale = max((abs(s["flow_m3_s"]) for s in summaries), default=0.0)
    for case, s in zip(analysis.cases.values(), summaries, strict=True):
        flow = clip_roundoff(s["flow_m3_s"], q_scale)
        rows.append(
            [
                f"gear {case.gear}, {case.lockup}",
                f"{s['engine_speed_rpm']:.0f}",
                f"{s['engine_torque_Nm']:.1f}",
                f"{s['throttle']:.4f}",
                f"{rad_to_deg(s['spark_advance_rad']):.1f}",
                f"{s['intake_pressure_Pa'] / 1e3:.1f}",
                f"{s['speed_ratio']:.3f}",
                f"{s['stator_speed_rad_s']:.1f}",
                f"{flow:.4f}" if flow else "0",
                f"{s['drive_shaft_torque_Nm']:.1f}",
                f"{s['residual']:.1e}",
            ]
        )
    return rows


def write_driveline_report(analysis: DrivelineAnalysis, out: Path) -> Path:
    """Write ``out/index.html`` and ``out/driveline.json``; return the HTML path.

    Parameters
    ----------
    analysis
        From :func:`~ptctrl.analysis.driveline_modes.driveline_modes`.
    out
        Output folder (created).

    Returns
    -------
    Path
        ``out/index.html``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    data: dict[str, Any] = analysis.to_json_dict()
    (out / "driveline.json").write_text(json.dumps(data, indent=2, default=float))

    stators = sorted({c.operating_point.modes["converter.stator"] for c in analysis.cases.values()})
    page = HtmlPage("Driveline vibration analysis (thesis §6.2)")
    page.paragraph(
        "The mean-value powertrain at steady cruise on a flat road in each gear, with the "
        "lock-up clutch open and locked, linearized exactly (CasADi Jacobians of the hybrid "
        "plant in the trimmed modes). Input: a torque added to the engine's on the crank "
        "(engine_torque.tau, N·m); output: vehicle acceleration (vehicle.a, m/s²). The "
        "throttle is trimmed to hold the speed, spark at MBT, brake released; the stator "
        "mode is the consistent one of free and locked (here: "
        f"{' and '.join(stators)})."
    )
    overrides = ", ".join(f"{k} = {v:g}" for k, v in analysis.overrides.items())
    if overrides:
        page.paragraph(f"Parameter overrides: {overrides}.", note=True)

    page.heading("Modes per gear and lock-up state")
    page.table(
        [
            "gear",
            "lock-up",
            "km/h",
            "engine rpm",
            "stator",
            "shuffle f [Hz]",
            "shuffle ζ",
            "shuffle tip-in [m/s² per N·m]",
            "vehicle energy [%]",
            "tip-in mode f [Hz]",
            "tip-in mode ζ",
            "acceleration resonance",
            "two-inertia f [Hz] shaft / shaft+tire",
        ],
        _summary_rows(analysis),
    )
    page.paragraph(
        "Shuffle: the first torsional mode, i.e. the lowest-frequency oscillatory mechanical "
        f"mode with at least {100 * SHAFT_ENERGY_SHARE:.0f} % of its stored energy in the "
        "drive-shaft twist (identified by its eigenvector energy, not by frequency). Tip-in "
        "mode: the oscillatory mechanical mode with the largest amplitude 2|r/λ| in the "
        "acceleration after a unit step of engine torque (r the residue of a/τ_e). "
        "Resonance: the peak of |a/τ_e| above 0.1 Hz relative to its value at 0.1 Hz. "
        "Two-inertia estimate √(k(J1+J2)/(J1 J2)) with the inertias reflected to the wheel, "
        "the drive-shaft stiffness alone and in series with the tire's tangential stiffness.",
        note=True,
    )

    page.heading("Engine torque → vehicle acceleration")
    page.figure(
        analysis.plot_bode(),
        "Gain |a/τ_e| per gear, converter locked (solid) and open (dashed); circles mark "
        "the first torsional mode. The narrow notch near 1 Hz on the locked curves is not a "
        "driveline resonance: with the lock-up clutch closed the converter's fluid and its "
        "free stator turn with the pump at Q = 0, where the fluid losses have zero slope, so "
        "their internal mode is undamped and shows as a nearly cancelling pole/zero pair; it "
        "carries no drive-shaft or vehicle energy (see the mode table below).",
    )
    page.figure(
        analysis.plot_modes(),
        "Damping ratio over natural frequency of every oscillatory mechanical mode (shaded: "
        "1–10 Hz).",
    )

    page.heading("What it means for driveability")
    for text in driveability_text(analysis):
        page.paragraph(text)
    page.figure(
        analysis.plot_tip_in(TIP_IN_STEP),
        f"Vehicle acceleration after an engine-torque step of {TIP_IN_STEP:g} N·m from each "
        "cruise point (linear models; 'ptctrl study run driveline-modes' checks them against "
        "the nonlinear hybrid plant).",
    )

    page.heading("All oscillatory mechanical modes")
    page.table(
        [
            "case",
            "f [Hz]",
            "ζ",
            "tip-in [m/s² per N·m]",
            "stored energy (mode states)",
            "damping by component (ζ)",
            "role",
        ],
        _mode_rows(analysis),
    )
    page.paragraph(
        "Energy shares are of the mode's stored energy (kinetic + potential, second order "
        "about the operating point) by mode state; 'engine side' is the crank with the pump "
        "(and, locked, turbine and gearbox), 'turbine side' the turbine with the gearbox. "
        "Damping by component: the second-order part of each component's net dissipation "
        "(dissipated minus supplied power) averaged over a period, divided by 2|λ| times "
        "the stored energy. It is an energy estimate that neglects the mode's second-order "
        "mean shift: Σ matches ζ within a few per cent for the torsional modes and within "
        "about 20 % for the heavily damped engine mode of the open converter. Mechanical: at "
        f"least {100 * MECHANICAL_PARTICIPATION:.0f} % of the mode's participation factors "
        "in energy-carrying states (the manifold and idle-control modes are not). With the "
        "converter locked the fluid and the free stator turn with the pump at Q = 0, where "
        "the fluid losses have zero slope: their internal mode at about 1 Hz is undamped "
        "and shows in the gain as a narrow pole/zero pair, but carries no drive-shaft or "
        "vehicle energy.",
        note=True,
    )

    page.heading("Operating points")
    page.table(
        [
            "case",
            "engine rpm",
            "engine torque [N·m]",
            "throttle",
            "spark [° BTDC]",
            "p_m [kPa]",
            "speed ratio",
            "w_s [rad/s]",
            "Q [m³/s]",
            "shaft torque [N·m]",
            "residual",
        ],
        _point_rows(analysis),
    )
    page.link("driveline.json", "driveline.json: modes, energies, operating points")
    return page.write(out / "index.html")
