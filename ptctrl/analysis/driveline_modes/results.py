"""Result objects: one mode, one gear and lock-up case, and the whole analysis with its
figures (gain per gear, linear tip-in, damping map; matplotlib imported lazily)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ptctrl.analysis.driveline_modes.constants import (
    ACCELERATION,
    ENGINE_TORQUE,
    MECHANICAL_PARTICIPATION,
    SHAFT_ENERGY_SHARE,
    SHAFT_TWIST,
)
from ptctrl.analysis.driveline_modes.estimate import TwoInertiaEstimate
from ptctrl.errors import PtctrlError
from ptctrl.linearize.frequency import FrequencyResponse
from ptctrl.linearize.linear_model import LinearModel
from ptctrl.linearize.operating_point import OperatingPoint
from ptctrl.units import m_s_to_kmh, rad_s_to_rpm

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure


@dataclass(frozen=True)
class DrivelineMode:
    """One eigenvalue (one per conjugate pair) of a cruise linearization.

    Attributes
    ----------
    pole
        Eigenvalue [1/s] (non-negative imaginary part).
    frequency_hz
        Natural frequency ``|λ|/2π`` [Hz].
    damping_ratio
        ``−Re λ/|λ|`` [-] (1 for a real pole).
    energy
        Share of the mode's stored energy by mode state [-] (sum 1; empty when the mode
        moves no energy-carrying state).
    damping_sources
        Damping-ratio contribution of each component's net dissipation [-]
        (package docstring); sums to about ``damping_ratio`` for mechanical modes.
    participation
        Share of the participation factors in the energy-carrying states [-].
    tip_in_amplitude
        ``2|r/λ|``: amplitude of this mode in the vehicle acceleration after a unit step of
        engine torque [m/s² per N·m] (``|r/λ|`` for a real pole).
    group
        Rigid group behind each state of :attr:`energy` (``engine.w`` →
        ``("engine.w", "converter.w_p", ...)``).
    """

    pole: complex
    frequency_hz: float
    damping_ratio: float
    energy: dict[str, float]
    damping_sources: dict[str, float]
    participation: float
    tip_in_amplitude: float
    group: dict[str, tuple[str, ...]] = field(default_factory=dict, repr=False)

    @property
    def oscillatory(self) -> bool:
        """A complex pair (not a real pole)."""
        return bool(self.pole.imag > 1e-9 * max(1.0, abs(self.pole)))

    @property
    def mechanical(self) -> bool:
        """Mostly energy-carrying states (participation ≥ :data:`MECHANICAL_PARTICIPATION`)."""
        return self.participation >= MECHANICAL_PARTICIPATION

    @property
    def shaft_share(self) -> float:
        """Share of the energy in the drive-shaft twist [-]."""
        return self.energy.get(SHAFT_TWIST, 0.0)

    @property
    def vehicle_share(self) -> float:
        """Share of the energy in the vehicle's motion (``vehicle.v``) [-]."""
        return self.energy.get("vehicle.v", 0.0)

    def description(self) -> str:
        """What moves: the states holding most of the energy, largest first."""
        top = sorted(self.energy.items(), key=lambda kv: -kv[1])
        parts = [f"{_STATE_LABELS.get(n, n)} {100 * s:.0f}%" for n, s in top if s >= 0.1]
        return ", ".join(parts[:4]) if parts else "no stored energy"

    def to_json_dict(self) -> dict[str, Any]:
        """Plain-data form."""
        return {
            "pole": [float(self.pole.real), float(self.pole.imag)],
            "frequency_hz": self.frequency_hz,
            "damping_ratio": self.damping_ratio,
            "oscillatory": self.oscillatory,
            "mechanical": self.mechanical,
            "participation": self.participation,
            "tip_in_amplitude_m_s2_per_Nm": self.tip_in_amplitude,
            "energy": dict(self.energy),
            "groups": {k: list(v) for k, v in self.group.items()},
            "damping_sources": dict(self.damping_sources),
        }


_STATE_LABELS = {
    "engine.w": "engine side",
    "converter.w_t": "turbine side",
    "converter.w_s": "stator",
    "converter.Q": "converter fluid",
    "output_shaft.w": "gearbox output",
    SHAFT_TWIST: "drive-shaft twist",
    "wheel.w": "wheel",
    "tire.delta": "tire",
    "vehicle.v": "vehicle",
}


@dataclass(frozen=True)
class DrivelineCase:
    """One gear and lock-up state: operating point, linear model, modes, response.

    Attributes
    ----------
    gear, lockup
        ``"1"`` … ``"4"``; ``"open"`` or ``"locked"``.
    speed_kmh
        Cruise speed [km/h].
    operating_point
        The trimmed point.
    model
        Linearization, input :data:`ENGINE_TORQUE`, outputs :data:`ACCELERATION`,
        ``drive_shaft.tau`` and ``engine.w``.
    modes
        Every mode (:func:`modal_analysis`).
    response
        ``vehicle.a / engine_torque.tau`` over the analysis grid [m/s² per N·m].
    estimate
        Two-inertia estimate of the locked shuffle in this gear.
    """

    gear: str
    lockup: str
    speed_kmh: float
    operating_point: OperatingPoint = field(repr=False)
    model: LinearModel = field(repr=False)
    modes: tuple[DrivelineMode, ...] = field(repr=False)
    response: FrequencyResponse = field(repr=False)
    estimate: TwoInertiaEstimate = field(repr=False)

    @property
    def label(self) -> str:
        return f"gear {self.gear}, converter {self.lockup}"

    def mechanical_modes(self, *, oscillatory: bool = True) -> list[DrivelineMode]:
        """Mechanical modes (participation ≥ :data:`MECHANICAL_PARTICIPATION`), complex pairs
        only by default."""
        return [m for m in self.modes if m.mechanical and (m.oscillatory or not oscillatory)]

    @property
    def shuffle(self) -> DrivelineMode | None:
        """The first torsional mode (package docstring); None if no oscillatory mode has
        :data:`SHAFT_ENERGY_SHARE` of its energy in the drive-shaft twist."""
        for m in self.mechanical_modes():
            if m.shaft_share >= SHAFT_ENERGY_SHARE:
                return m
        return None

    @property
    def response_mode(self) -> DrivelineMode | None:
        """The oscillatory mechanical mode with the largest tip-in amplitude."""
        modes = self.mechanical_modes()
        return max(modes, key=lambda m: m.tip_in_amplitude) if modes else None

    def resonance_db(self, low_hz: float = 0.1) -> tuple[float, float]:
        """``(peak gain above the gain at low_hz [dB], frequency of the peak [Hz])`` of the
        acceleration response above ``low_hz``."""
        f = self.response.frequency_hz
        db = self.response.magnitude_db
        ref = float(np.interp(np.log10(low_hz), np.log10(f), db))
        above = f >= low_hz
        i = int(np.argmax(db[above]))
        return float(db[above][i] - ref), float(f[above][i])

    def point_summary(self) -> dict[str, float]:
        """Key operating-point values (SI, engine speed also in rpm)."""
        op = self.operating_point
        w_p, w_t = op["converter.pump.w"], op["converter.turbine.w"]
        return {
            "vehicle_speed_kmh": m_s_to_kmh(op["vehicle.v"]),
            "engine_speed_rpm": rad_s_to_rpm(op["engine.w"]),
            "engine_torque_Nm": op["engine.torque_brake"],
            "throttle": op["engine.throttle"],
            "spark_advance_rad": op["engine.spark_advance"],
            "intake_pressure_Pa": op["engine.p_m"],
            "turbine_speed_rpm": rad_s_to_rpm(w_t),
            "speed_ratio": w_t / w_p if w_p else float("nan"),
            "stator_speed_rad_s": op["converter.w_s"],
            "stator_torque_Nm": op["converter.tau_s"],
            "flow_m3_s": op["converter.Q"],
            "lockup_torque_Nm": op["converter.tau_lockup"],
            "drive_shaft_torque_Nm": op["drive_shaft.tau"],
            "tire_slip": op["tire.slip"],
            "residual": op.residual,
        }

    def to_json_dict(self) -> dict[str, Any]:
        """Plain-data form: operating point, modes, shuffle, response mode, resonance."""
        shuffle, dominant = self.shuffle, self.response_mode
        peak_db, peak_hz = self.resonance_db()
        return {
            "gear": self.gear,
            "lockup": self.lockup,
            "stator": self.operating_point.modes["converter.stator"],
            "speed_kmh": self.speed_kmh,
            "operating_point": {
                "summary": self.point_summary(),
                **self.operating_point.to_dict(),
            },
            "shuffle": shuffle.to_json_dict() if shuffle else None,
            "response_mode": dominant.to_json_dict() if dominant else None,
            "resonance_db": peak_db,
            "resonance_hz": peak_hz,
            "two_inertia_estimate_hz": {
                "drive_shaft": self.estimate.frequency_hz,
                "drive_shaft_and_tire": self.estimate.series_frequency_hz,
            },
            "modes": [m.to_json_dict() for m in self.modes],
        }


@dataclass(frozen=True)
class DrivelineAnalysis:
    """Driveline modes per gear and lock-up state.

    Attributes
    ----------
    cases
        ``(gear, lockup) -> DrivelineCase``.
    omega
        Frequency grid of the responses [rad/s].
    overrides
        Parameter overrides the analysis ran with (by path).
    """

    cases: dict[tuple[str, str], DrivelineCase]
    omega: np.ndarray = field(repr=False)
    overrides: dict[str, float] = field(default_factory=dict)

    @property
    def gears(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(g for g, _ in self.cases))

    @property
    def lockup_states(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(s for _, s in self.cases))

    def case(self, gear: str, lockup: str) -> DrivelineCase:
        """The case of ``gear`` and ``lockup``."""
        try:
            return self.cases[(str(gear), lockup)]
        except KeyError:
            raise PtctrlError(f"no case for gear {gear}, lock-up {lockup}") from None

    def table(self) -> list[dict[str, Any]]:
        """One row per case: shuffle and response mode (frequency, damping), resonance."""
        rows = []
        for (gear, lockup), case in self.cases.items():
            s, d = case.shuffle, case.response_mode
            peak_db, peak_hz = case.resonance_db()
            rows.append(
                {
                    "gear": gear,
                    "lockup": lockup,
                    "speed_kmh": case.speed_kmh,
                    "engine_rpm": rad_s_to_rpm(case.operating_point["engine.w"]),
                    "stator": case.operating_point.modes["converter.stator"],
                    "shuffle_hz": s.frequency_hz if s else float("nan"),
                    "shuffle_zeta": s.damping_ratio if s else float("nan"),
                    "shuffle_tip_in": s.tip_in_amplitude if s else float("nan"),
                    "shuffle_vehicle_share": s.vehicle_share if s else float("nan"),
                    "response_hz": d.frequency_hz if d else float("nan"),
                    "response_zeta": d.damping_ratio if d else float("nan"),
                    "response_tip_in": d.tip_in_amplitude if d else float("nan"),
                    "resonance_db": peak_db,
                    "resonance_hz": peak_hz,
                    "estimate_hz": case.estimate.frequency_hz,
                    "estimate_series_hz": case.estimate.series_frequency_hz,
                }
            )
        return rows

    def to_dataframe(self) -> pd.DataFrame:
        """:meth:`table` as a DataFrame."""
        import pandas as pd

        return pd.DataFrame(self.table())

    def to_json_dict(self) -> dict[str, Any]:
        """``{"input", "output", "overrides", "table", "cases"}``."""
        return {
            "input": ENGINE_TORQUE,
            "output": ACCELERATION,
            "overrides": dict(self.overrides),
            "criteria": {
                "shaft_energy_share": SHAFT_ENERGY_SHARE,
                "mechanical_participation": MECHANICAL_PARTICIPATION,
            },
            "table": self.table(),
            "cases": [c.to_json_dict() for c in self.cases.values()],
        }

    def plot_bode(self) -> Figure:
        """Gain ``|a/τ_e|`` [dB] per gear, open vs locked, shuffle frequencies marked."""
        from matplotlib.figure import Figure

        gears = self.gears
        cols = 2 if len(gears) > 1 else 1
        rows = (len(gears) + cols - 1) // cols
        fig = Figure(figsize=(5.2 * cols, 3.4 * rows))
        axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False, sharex=True)).ravel()
        styles = {"locked": ("C3", "-"), "open": ("C0", "--")}
        for ax, gear in zip(axes, gears, strict=False):
            for lockup in self.lockup_states:
                case = self.cases.get((gear, lockup))
                if case is None:
                    continue
                color, ls = styles.get(lockup, ("k", ":"))
                fr = case.response
                ax.semilogx(fr.frequency_hz, fr.magnitude_db, color=color, ls=ls, label=f"{lockup}")
                s = case.shuffle
                if s is not None:
                    g = float(np.interp(s.frequency_hz, fr.frequency_hz, fr.magnitude_db))
                    ax.plot(s.frequency_hz, g, "o", color=color, ms=5, mfc="none")
            ax.set_title(f"gear {gear} ({self.case(gear, self.lockup_states[0]).speed_kmh:g} km/h)")
            ax.set_ylabel("|a / τ_e| [dB re 1 m/s² per N·m]", fontsize=8)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(title="converter", fontsize=8, title_fontsize=8)
        for ax in axes[len(gears) :]:
            ax.set_visible(False)
        for ax in axes[-cols:]:
            ax.set_xlabel("frequency [Hz]")
        fig.suptitle("Engine torque → vehicle acceleration (circles: first torsional mode)")
        fig.tight_layout()
        return fig

    def tip_in_responses(
        self, duration: float = 3.0, samples: int = 600
    ) -> dict[tuple[str, str], tuple[np.ndarray, np.ndarray]]:
        """Linear response of the acceleration to a unit step of engine torque:
        ``(gear, lockup) -> (t [s], Δa [m/s² per N·m])``."""
        import control as ct

        t = np.linspace(0.0, duration, samples)
        out = {}
        for key, case in self.cases.items():
            sub = case.model.select(inputs=[ENGINE_TORQUE], outputs=[ACCELERATION])
            resp = ct.forced_response(sub.to_ss(), t, np.ones((1, t.size)))
            out[key] = (t, np.asarray(resp.outputs, dtype=float).reshape(-1))
        return out

    def plot_tip_in(self, step: float = 10.0, duration: float = 3.0) -> Figure:
        """Linear tip-in: acceleration after an engine-torque step of ``step`` N·m, per gear,
        open vs locked."""
        from matplotlib.figure import Figure

        responses = self.tip_in_responses(duration)
        gears = self.gears
        cols = 2 if len(gears) > 1 else 1
        rows = (len(gears) + cols - 1) // cols
        fig = Figure(figsize=(5.2 * cols, 2.8 * rows))
        axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False, sharex=True)).ravel()
        styles = {"locked": ("C3", "-"), "open": ("C0", "--")}
        for ax, gear in zip(axes, gears, strict=False):
            for lockup in self.lockup_states:
                if (gear, lockup) not in responses:
                    continue
                t, a = responses[(gear, lockup)]
                color, ls = styles.get(lockup, ("k", ":"))
                ax.plot(t, step * a, color=color, ls=ls, label=lockup)
            ax.set_title(f"gear {gear}", fontsize=9)
            ax.set_ylabel("Δa [m/s²]")
            ax.grid(True, alpha=0.3)
            ax.legend(title="converter", fontsize=8, title_fontsize=8)
        for ax in axes[len(gears) :]:
            ax.set_visible(False)
        for ax in axes[-cols:]:
            ax.set_xlabel("time after the step [s]")
        fig.suptitle(f"Tip-in: engine torque +{step:g} N·m (linear models)")
        fig.tight_layout()
        return fig

    def plot_modes(self) -> Figure:
        """Damping ratio over frequency of the oscillatory mechanical modes."""
        from matplotlib.figure import Figure

        fig = Figure(figsize=(6.4, 4.0))
        ax = fig.add_subplot()
        markers = dict(zip(self.gears, "os^D", strict=False))
        colors = {"locked": "C3", "open": "C0"}
        for (gear, lockup), case in self.cases.items():
            modes = case.mechanical_modes()
            ax.scatter(
                [m.frequency_hz for m in modes],
                [m.damping_ratio for m in modes],
                marker=markers.get(gear, "o"),
                facecolors="none",
                edgecolors=colors.get(lockup, "k"),
                s=30,
            )
            s = case.shuffle
            if s is not None:
                ax.scatter(
                    s.frequency_hz,
                    s.damping_ratio,
                    marker=markers.get(gear, "o"),
                    color=colors.get(lockup, "k"),
                    s=40,
                    label=f"gear {gear}, {lockup}",
                )
            d = case.response_mode
            if d is not None and d is not s:
                ax.scatter(
                    d.frequency_hz, d.damping_ratio, marker="x", color=colors.get(lockup, "k")
                )
        ax.set_xscale("log")
        ax.axvspan(1.0, 10.0, color="0.9", zorder=0)
        ax.set_xlabel("natural frequency [Hz]")
        ax.set_ylabel("damping ratio ζ [1]")
        ax.set_ylim(0.0, 1.05)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(
            fontsize=7,
            ncol=2,
            title="filled: first torsional mode; ×: tip-in mode",
            title_fontsize=7,
        )
        ax.set_title("Oscillatory mechanical modes")
        fig.tight_layout()
        return fig
