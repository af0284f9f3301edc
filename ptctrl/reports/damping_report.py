"""HTML report and JSON of a damping analysis (thesis §3.3, Figs 3.25–3.34, Table 3.2).

:func:`write_damping_report` writes ``index.html`` (self-contained: figures are embedded
PNG data URIs, via :class:`~ptctrl.reports.html.HtmlPage`) and ``damping.json`` for any
:class:`~ptctrl.analysis.damping.DampingAnalysis` — the converter's three
regimes from :func:`~ptctrl.analysis.converter_damping.converter_damping` or the user's
own plants and operating points from
:func:`~ptctrl.analysis.damping.damping_analysis`.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TypedDict

import numpy as np
from matplotlib.figure import Figure

from ptctrl.analysis.damping import DampingAnalysis, ModeAnalysis
from ptctrl.plant.plant import Plant
from ptctrl.reports.html import HtmlPage, clip_roundoff

__all__ = ["ChannelSummary", "channel_summary", "signal_unit", "write_damping_report"]

_PRETTY = (("^3", "³"), ("^2", "²"), ("*", "·"))


def signal_unit(plant: Plant, path: str) -> str:
    """SI unit of a signal path of ``plant`` (input, component variable or flange), for
    display (``"N·m"``, ``"m³/s"``); empty if unknown."""
    unit = plant.input_units.get(path, "")
    if not unit and "." in path:
        comp_name, rest = path.split(".", 1)
        comp = plant.components.get(comp_name)
        if comp is not None:
            if rest in comp.variables:
                unit = comp.variables[rest].unit
            elif "." in rest:
                port_name, leaf = rest.rsplit(".", 1)
                port = comp.ports.get(port_name)
                if port is not None and leaf == "w":
                    unit = getattr(port, "across_unit", "")
                elif port is not None and leaf in ("tau", "f"):
                    unit = getattr(port, "through_unit", "")
                elif port is not None and leaf == "v":
                    unit = getattr(port, "across_unit", "")
    for a, b in _PRETTY:
        unit = unit.replace(a, b)
    return "" if unit == "1" else unit


def _crossing(w: float) -> object:
    if w == 0.0:
        return "whole range"
    return "never" if np.isinf(w) else w


def _u(mode: ModeAnalysis, path: str) -> str:
    return signal_unit(mode.case.plant, path)


def _channel(mode: ModeAnalysis, output: str, input: str) -> str:
    return f"{mode.case.label(output)} / {mode.case.label(input)}"


def _complex_list(values: np.ndarray, digits: int = 4, scale: float = 0.0) -> str:
    """``"a, b ± cj"``; parts below :data:`~ptctrl.reports.html.ROUNDOFF` of ``scale``
    (e.g. the channel's largest pole) are round-off and shown as 0."""
    parts = []
    for v in np.asarray(values, complex):
        re_, im = clip_roundoff(v.real, scale), clip_roundoff(v.imag, scale)
        if abs(im) < 1e-12 * max(1.0, abs(v)):
            parts.append(f"{re_:.{digits}g}")
        elif im > 0:
            parts.append(f"{re_:.{digits}g} ± {im:.{digits}g}j")
    return ", ".join(parts) if parts else "—"


def _signed(value: float, digits: int = 3) -> str:
    """``+0.123``/``-0.123``, and ``0.000`` for what rounds to zero (no ``-0.000``)."""
    text = f"{value:+.{digits}f}"
    return text[1:] if float(text) == 0.0 else text


class ChannelSummary(TypedDict):
    """One row of :func:`channel_summary` (gains of the normalised transfer function)."""

    name: str
    low_db: float  # [dB] at the lowest grid frequency
    high_db: float  # [dB] at the highest grid frequency
    peak_db: float  # [dB]
    peak_omega: float  # [rad/s]
    attenuating_above: float  # [rad/s]; 0: whole grid below 0 dB, inf: ends above
    slope_db_per_decade: float  # [dB/decade] over the grid's last decade


def channel_summary(analysis: DampingAnalysis, mode: ModeAnalysis) -> list[ChannelSummary]:
    """Per transfer function: low/high-frequency gain [dB], peak, 0 dB crossing, slope.

    All values are of the normalised transfer function over the analysis grid; the slope
    is taken over the last decade of the grid [dB/decade]. ``attenuating_above`` is the
    frequency above which the gain stays below 0 dB [rad/s]: 0 if it is below 0 dB on the
    whole grid, inf if it ends above 0 dB.
    """
    rows: list[ChannelSummary] = []
    for name, ch in mode.channels.items():
        fr = ch.response
        db = fr.magnitude_db
        w = fr.omega
        last = w >= w[-1] / 10.0
        slope = float(np.polyfit(np.log10(w[last]), db[last], 1)[0]) if last.sum() > 2 else 0.0
        below = np.nonzero(db < 0.0)[0]
        above = np.nonzero(db >= 0.0)[0]
        crossing = float("inf")  # never attenuating at the top of the grid
        if above.size and below.size and below[-1] == db.size - 1:
            # the last crossing into attenuation
            k = int(above[-1])
            if k + 1 < db.size:
                crossing = float(
                    10 ** np.interp(0.0, [db[k + 1], db[k]], np.log10([w[k + 1], w[k]]))
                )
        elif below.size == db.size:
            crossing = 0.0  # attenuating over the whole grid
        i_peak = int(np.argmax(db))
        rows.append(
            {
                "name": name,
                "low_db": float(db[0]),
                "high_db": float(db[-1]),
                "peak_db": float(db[i_peak]),
                "peak_omega": float(w[i_peak]),
                "attenuating_above": crossing,
                "slope_db_per_decade": slope,
            }
        )
    return rows


# -- figures -------------------------------------------------------------------------------
def _gain_figure(analysis: DampingAnalysis, mode: ModeAnalysis) -> Figure:
    fig = Figure(figsize=(6.4, 3.8))
    ax = fig.add_subplot()
    for ch in mode.channels.values():
        ch.response.plot(ax, label=f"{ch.name}: {_channel(mode, ch.output, ch.input)}")
    ax.axhline(0.0, color="k", lw=0.8, ls=":")
    ax.set_xlim(analysis.omega[0], analysis.omega[-1])
    norm = analysis.normalisation_inertia is not None
    ax.set_ylabel("|G/G₀| [dB]" if norm else "|G| [dB]")
    ax.set_title(f"Gain diagram, {mode.label}")
    ax.legend(fontsize=8)
    return fig


def _step_figure(mode: ModeAnalysis) -> Figure:
    steps = mode.steps
    outs = list(steps[0].linear)
    fig = Figure(figsize=(3.3 * len(steps), 2.0 * len(outs) + 0.6))
    axes = fig.subplots(len(outs), len(steps), squeeze=False, sharex="col")
    for j, s in enumerate(steps):
        for i, o in enumerate(outs):
            ax = axes[i, j]
            ax.plot(s.t, s.nonlinear[o], lw=1.8, label="nonlinear")
            ax.plot(s.t, s.linear[o], "--", lw=1.2, label="linear")
            ax.grid(True, alpha=0.3)
            if j == 0:
                ax.set_ylabel(f"Δ{mode.case.label(o)} [{_u(mode, o)}]")
            if i == 0:
                ax.set_title(
                    f"step {s.step:+.3g} {_u(mode, s.input)} on {mode.case.label(s.input)}",
                    fontsize=9,
                )
            if i == len(outs) - 1:
                ax.set_xlabel("t [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(f"Step responses, {mode.label}", fontsize=10)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.08, top=0.9, wspace=0.35, hspace=0.15)
    return fig


def _sweep_channels(mode: ModeAnalysis) -> dict[str, str]:
    """Measured output -> channel name, for the swept input."""
    return mode.sweep_measured_channels()


def _sweep_figure(analysis: DampingAnalysis, mode: ModeAnalysis) -> Figure:
    fig = Figure(figsize=(10.0, 4.4))
    ax_t, ax_g = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.3, 1.0]})
    chans = _sweep_channels(mode)
    colors = {o: f"C{k}" for k, o in enumerate(chans)}
    for k, p in enumerate(mode.sweep):
        window = p.t >= p.t[-1] - 2.0 / p.frequency_hz - 1e-12
        x = k + (p.t[window] - p.t[window][0]) * p.frequency_hz / 2.0
        for o in chans:
            ax_t.plot(
                x,
                p.traces[o][window],
                color=colors[o],
                lw=0.9,
                label=mode.case.label(o) if k == 0 else None,
            )
        ax_t.text(
            k + 0.5,
            0.98,
            f"{p.frequency_hz:g} Hz",
            ha="center",
            va="top",
            transform=ax_t.get_xaxis_transform(),
            fontsize=7,
        )
    ax_t.set_xlabel("time in each frequency block [2 periods of its frequency]")
    ax_t.set_xticks([])
    ax_t.margins(y=0.15)
    unit = _u(mode, next(iter(chans), ""))
    ax_t.set_ylabel(f"speed deviation [{unit}]")
    ax_t.grid(True, alpha=0.3)
    # beside the traces, not on the large low-frequency swings of the first blocks
    ax_t.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0), borderaxespad=0.3)
    inp = mode.case.label(mode.sweep[0].input)
    ax_t.set_title(
        f"nonlinear response to {mode.case.sweep_amplitude:g} sin(2πft) on {inp}", fontsize=9
    )
    for o, name in chans.items():
        ch = mode.channels[name]
        ch.response.plot(ax_g, color=colors[o], label=f"{name} linear")
        w = np.array([2 * np.pi * p.frequency_hz for p in mode.sweep])
        g = np.array([p.nonlinear_gain_db(o) for p in mode.sweep])
        ax_g.plot(w, g, "o", color=colors[o], mfc="none", label=f"{name} nonlinear")
    ax_g.axhline(0.0, color="k", lw=0.8, ls=":")
    ax_g.set_xlim(analysis.omega[0], analysis.omega[-1])
    norm = analysis.normalisation_inertia is not None
    ax_g.set_ylabel("|G/G₀| [dB]" if norm else "|G| [dB]")
    ax_g.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    ax_g.set_title("sweep: measured vs linear gain", fontsize=9)
    fig.suptitle(f"Sine sweep, {mode.label}", fontsize=10)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.27, top=0.87, wspace=0.3)
    return fig


# -- page ----------------------------------------------------------------------------------
_MEANING = (
    "How to read the gain diagrams. Each curve is a transfer function divided by "
    "G₀(s) = 1/(J₀ s), the speed response of a rigid body of inertia J₀ to a torque. A gain "
    "below 0 dB at a frequency means that a disturbance at that frequency moves the output "
    "less than it would move that rigid body: it is damped relative to the reference."
)


def _fmt_point(v: float | None) -> object:
    return "—" if v is None else float(v)


def write_damping_report(
    analysis: DampingAnalysis,
    out_dir: Path | str,
    *,
    sweep_floor_db: float = -40.0,
    index: str | None = None,
) -> Path:
    """Write ``out_dir/index.html`` and ``out_dir/damping.json``.

    Parameters
    ----------
    analysis
        From :func:`~ptctrl.analysis.converter_damping.converter_damping` or
        :func:`~ptctrl.analysis.damping.damping_analysis`.
    out_dir
        Output folder (created).
    sweep_floor_db
        Sweep points whose linear gain is below this are listed but not checked [dB].
    index
        Link back to a parent page (relative to ``out_dir``), e.g. the demo's index.

    Returns
    -------
    Path
        The HTML file.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "damping.json").write_text(json.dumps(analysis.to_json_dict(), indent=2))

    page = HtmlPage(analysis.title)
    if index is not None:
        page.back_link(index)
    j0 = analysis.normalisation_inertia
    page.paragraph(
        "Exact (algorithmic-differentiation) linearization at each operating point, transfer "
        "functions from the disturbance inputs to the outputs, and a check of the linear model "
        "against the nonlinear hybrid plant (steps and sine sweeps). "
        + (
            f"Transfer functions are normalised by G₀ = 1/(J₀ s), J₀ = "
            f"{analysis.normalisation_label} = {j0:.4g} kg·m²."
            if j0 is not None
            else "Transfer functions are not normalised."
        )
    )
    page.link("damping.json", "damping.json (operating points, poles, zeros, gains, sweep)")
    modes = list(analysis.modes.values())

    # operating points
    page.heading("Operating points")
    fields: list[str] = list(dict.fromkeys(k for m in modes for k in m.case.fields()))
    rows = []
    for m in modes:
        values = m.point_values()
        rows.append([m.label, "trimmed", *(_fmt_point(values.get(k)) for k in fields)])
        if m.case.reference:
            ref = m.case.reference
            source = m.case.reference_label
            rows.append([m.label, source, *(_fmt_point(ref.get(k)) for k in fields)])
    units = {k: _u(m, m.case.fields()[k]) for m in modes for k in m.case.fields()}
    names = {k: m.case.label(m.case.fields()[k]) for m in modes for k in m.case.fields()}
    header = [f"{names[k]} [{units[k]}]" if units[k] else names[k] for k in fields]
    page.table(["mode", "source", *header], rows)
    for m in modes:
        if m.case.description:
            page.paragraph(
                f"{m.label}: {m.case.description}; modes {m.operating_point.modes}.", note=True
            )
    for note in analysis.notes:
        page.paragraph(note)

    # eigenvalues
    page.heading("Eigenvalues and damping")
    rows = []
    integrators = False
    for m in modes:
        scale = max(1.0, float(np.max(np.abs(m.poles()), initial=0.0)))
        for md in m.modes():
            if abs(md.pole) <= 1e-9 * scale:
                integrators = True
                rows.append([m.label, "0", "0", 0.0, 0.0, "— (integrator)"])
                continue
            rows.append(
                [
                    m.label,
                    f"{md.pole.real:.5g}",
                    f"{abs(md.pole.imag):.5g}",
                    md.natural_frequency,
                    md.frequency_hz,
                    md.damping_ratio,
                ]
            )
    page.table(["mode", "Re λ [1/s]", "±Im λ [1/s]", "ωn [rad/s]", "f [Hz]", "ζ"], rows)
    page.paragraph(
        "Eigenvalues of the linear model; the normalised transfer functions below have these "
        "poles except the cancelled ones."
        + (
            " A pole at 0 is a rigid-body integrator (for the converter with a free stator, "
            "the total angular momentum: between two torque sources nothing restores the mean "
            "speed); the normalisation by G₀ removes it."
            if integrators
            else ""
        ),
        note=True,
    )

    # transfer functions
    page.heading("Transfer functions")
    page.paragraph(
        " ".join(
            (
                *analysis.channel_notes,
                "Normalised form G/G₀ = k Π(s − z)/Π(s − p); k is the high-frequency coefficient.",
            )
        )
    )
    summaries = {m.label: {r["name"]: r for r in channel_summary(analysis, m)} for m in modes}
    rows = []
    for m in modes:
        for name, ch in m.channels.items():
            sm = summaries[m.label][name]
            # a cancelled pair at the origin comes out as ±1e-15: round-off against the
            # size of the channel's poles and zeros
            scale = float(
                np.max(np.abs(np.r_[ch.normalised.poles, ch.normalised.zeros]), initial=0.0)
            )
            rows.append(
                [
                    m.label,
                    name,
                    _channel(m, ch.output, ch.input),
                    _complex_list(ch.normalised.zeros, scale=scale),
                    _complex_list(ch.normalised.poles, scale=scale),
                    f"{ch.normalised.gain:.5g}",
                    _complex_list(ch.normalised.cancelled, scale=scale),
                    sm["low_db"],
                    sm["high_db"],
                ]
            )
    page.table(
        [
            "mode",
            "name",
            "channel",
            "zeros [1/s]",
            "poles [1/s]",
            "k",
            "cancelled [1/s]",
            f"dB at {analysis.omega[0]:g} rad/s",
            f"dB at {analysis.omega[-1]:g} rad/s",
        ],
        rows,
    )
    page.heading("Gain diagrams")
    if j0 is not None:
        page.paragraph(_MEANING)
    for text in analysis.interpretation:
        page.paragraph(text)
    rows = []
    for m in modes:
        for sm in summaries[m.label].values():
            rows.append(
                [
                    m.label,
                    sm["name"],
                    sm["peak_db"],
                    sm["peak_omega"],
                    _crossing(sm["attenuating_above"]),
                    sm["slope_db_per_decade"],
                ]
            )
    page.table(
        [
            "mode",
            "name",
            "peak [dB]",
            "at ω [rad/s]",
            "< 0 dB above ω [rad/s]",
            "slope, last decade [dB/dec]",
        ],
        rows,
    )
    for m in modes:
        page.figure(
            _gain_figure(analysis, m),
            f"Normalised gain diagram, {m.label} (cf. thesis Figs 3.29–3.31)",
        )

    # validation
    validated = [m for m in modes if m.steps]
    if validated:
        page.heading("Validation: steps (linear vs nonlinear)")
        page.paragraph(
            "Steps of a fixed fraction of each operating torque from the trimmed state, in the "
            "same modes: the hybrid nonlinear plant (simulate) against the linear model "
            "(control.forced_response). Error = max |Δy_nl − Δy_lin| / max |Δy_lin|. The error "
            "of an exact linearization is second order: it halves with the step."
        )
        rows = []
        step_units = {_u(m, s.input) for m in validated for s in m.steps}
        # one unit for the column when every step has it, else the unit in each cell
        common = step_units.pop() if len(step_units) == 1 else None
        for m in validated:
            for s in m.steps:
                rows.append(
                    [
                        m.label,
                        m.case.label(s.input),
                        float(s.step) if common is not None else f"{s.step:.4g} {_u(m, s.input)}",
                        *(f"{100 * e:.3g} %" for e in s.error.values()),
                        len(s.events),
                    ]
                )
        outs = list(validated[0].steps[0].error)
        page.table(
            [
                "mode",
                "input",
                f"step [{common}]" if common else "step",
                *(f"error {validated[0].case.label(o)}" for o in outs),
                "mode switches",
            ],
            rows,
        )
        for m in validated:
            page.figure(_step_figure(m), f"Step responses, {m.label} (cf. thesis Figs 3.25–3.27)")

    swept = [m for m in modes if m.sweep]
    if swept:
        page.heading("Validation: sine sweeps on the nonlinear plant")
        page.paragraph(
            "u = u_e + A sin(2πft) on the input of the channel marked *, the other inputs "
            "held; the nonlinear plant starts on the linear periodic solution, the input is "
            "held over dt = T/40 (sampled mid-step), and the steady-state sinusoid is fitted "
            "by least squares (with a constant and a trend, which absorb what is left of the "
            "start-up transient and the drift of a rigid-body integrator) on the last two "
            "periods. The measured amplitude ratio (to the fundamental of the held input) is "
            "compared with the linear gain, both normalised; points below "
            f"{sweep_floor_db:g} dB are listed but not checked. The held input's images near "
            "40f alias onto f in the samples: a floor of about 0.02 dB on direct channels. "
            "Runs that switched modes left the linearized mode during part of each period."
        )
        for text in analysis.sweep_notes:
            page.paragraph(text)
        rows = []
        for m in swept:
            # the rows DampingAnalysis.max_sweep_difference_db (the CLI's summary) takes
            # its maximum over, in the order frequency, channel
            by_channel = {
                name: m.sweep_rows(floor_db=sweep_floor_db, channel=name)
                for name in m.sweep_measured_channels().values()
            }
            for k in range(len(m.sweep)):
                for name, channel_rows in by_channel.items():
                    r = channel_rows[k]
                    rows.append(
                        [
                            m.label,
                            r["frequency_hz"],
                            name + (" *" if name == m.sweep_channel else ""),
                            r["linear_gain_db"],
                            r["nonlinear_gain_db"],
                            _signed(r["difference_db"]),
                            ("yes" if r["passed"] else "NO") if r["checked"] else "below floor",
                            r["mode_switches"],
                        ]
                    )
        page.table(
            [
                "mode",
                "f [Hz]",
                "channel",
                "linear [dB]",
                "nonlinear [dB]",
                "difference [dB]",
                "within 1 dB",
                "mode switches",
            ],
            rows,
        )
        page.paragraph(
            "* the channel recorded in damping.json. The largest |difference| over the "
            "checked rows, "
            f"{analysis.max_sweep_difference_db(floor_db=sweep_floor_db):.3f} dB, is the "
            "'largest sweep difference' that 'ptctrl report damping' prints.",
            note=True,
        )
        for m in swept:
            page.figure(
                _sweep_figure(analysis, m), f"Sine sweep, {m.label} (cf. thesis Figs 3.32–3.34)"
            )
    return page.write(out / "index.html")
