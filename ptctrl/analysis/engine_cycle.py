"""Closed-cycle results of the crank-angle cylinder model: key figures, JSON and plots.

:func:`engine_cycle` runs one single-cylinder closed cycle (IVC at BDC → EVO at BDC, see
:mod:`ptctrl.plant.engine.cylinder.closed_cycle`) and returns an :class:`EngineCycleResult`
with the figures of ``ptctrl engine cycle --json`` and the thesis's cycle plots
(Figs. 4.18–4.25, 4.36–4.38).

Definitions: ``imep_gross_bar`` = ∮p dV / V_d over IVC→EVO (gross: no pumping loop);
``eta_ind_gross`` = that work / (m_fuel·LHV); ``heat_loss_J`` the wall heat over the same
interval; ``fuel_energy_J`` = m_fuel·LHV; ``energy_balance_residual`` =
``(U_IVC − U_EVO − W − Q)/(m·q_c)`` (U includes the releasable chemical energy, so this is
"fuel energy = work + heat loss + internal-energy change" made relative);
``T_exhaust_K`` the blowdown temperature of eq. 4.22 (corrected exponent (γ−1)/γ) at the
exhaust pressure; ``theta_p_max_deg_atdc`` and ``p_max_bar`` from a parabola through the
three samples around the maximum.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ptctrl.plant.engine.cylinder.burned_kinetics import kinetics_available
from ptctrl.plant.engine.cylinder.closed_cycle import ClosedCycleModel
from ptctrl.plant.engine.cylinder.conditions import (
    BlizardKeckLaw,
    CycleConditions,
    CylinderGeometry,
    WiebeLaw,
)
from ptctrl.plant.engine.cylinder.solution import ClosedCycleSolution
from ptctrl.units import deg_to_rad, rad_to_deg

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["JSON_KEYS", "EngineCycleResult", "cycle_model", "engine_cycle"]

#: Keys of :meth:`EngineCycleResult.to_json_dict`, in order (the issue's JSON).
JSON_KEYS = (
    "p_max_bar",
    "theta_p_max_deg_atdc",
    "T_b_max_K",
    "imep_gross_bar",
    "eta_ind_gross",
    "heat_loss_J",
    "fuel_energy_J",
    "energy_balance_residual",
    "T_exhaust_K",
    "no_ppm",
    "co_ppm",
)


def _peak(theta: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Maximum of sampled ``y(θ)`` refined by a parabola through the three samples around it."""
    keep = np.concatenate([[True], np.diff(theta) > 0])  # drop repeated phase boundaries
    t, v = theta[keep], y[keep]
    i = int(np.nanargmax(v))
    if 0 < i < len(v) - 1:
        a, b, c = t[i - 1 : i + 2]
        fa, fb, fc = v[i - 1 : i + 2]
        den = (a - b) * (a - c) * (b - c)
        A = (c * (fb - fa) + b * (fa - fc) + a * (fc - fb)) / den
        B = (c**2 * (fa - fb) + b**2 * (fc - fa) + a**2 * (fb - fc)) / den
        if A < 0:
            tv = -B / (2 * A)
            if a <= tv <= c:
                C = fb - A * b**2 - B * b
                return float(tv), float(A * tv**2 + B * tv + C)
    return float(t[i]), float(v[i])


@dataclass(frozen=True)
class EngineCycleResult:
    """Key figures of one closed cycle and the solution they come from (SI unless named)."""

    solution: ClosedCycleSolution
    p_max_bar: float
    theta_p_max_deg_atdc: float
    T_b_max_K: float
    imep_gross_bar: float
    eta_ind_gross: float
    heat_loss_J: float
    fuel_energy_J: float
    energy_balance_residual: float
    T_exhaust_K: float
    no_ppm: float | None = None
    co_ppm: float | None = None

    @classmethod
    def from_solution(cls, sol: ClosedCycleSolution) -> EngineCycleResult:
        """Evaluate the key figures of ``sol``."""
        s = sol.summary
        theta_pk, p_pk = _peak(sol.theta, sol["p"])
        work = s["W"]
        species = {k: sol.signals.get(f"{k}_ppm") for k in ("NO", "CO")}
        return cls(
            solution=sol,
            p_max_bar=p_pk / 1e5,
            theta_p_max_deg_atdc=rad_to_deg(theta_pk),
            T_b_max_K=float(np.nanmax(sol["T_b"])),
            imep_gross_bar=work / sol.geometry.displaced_volume / 1e5,
            eta_ind_gross=work / s["E_fuel"],
            heat_loss_J=s["Q"],
            fuel_energy_J=s["E_fuel"],
            energy_balance_residual=s["residual"],
            T_exhaust_K=s["T_exhaust"],
            no_ppm=None if species["NO"] is None else float(species["NO"][-1]),
            co_ppm=None if species["CO"] is None else float(species["CO"][-1]),
        )

    def to_json_dict(self) -> dict[str, float | None]:
        """The figures of :data:`JSON_KEYS` (``no_ppm``/``co_ppm`` null without emissions)."""
        return {k: getattr(self, k) for k in JSON_KEYS}

    # -- plots ------------------------------------------------------------------------------
    def plot(self) -> dict[str, Figure]:
        """The cycle's figures by file stem: ``p_v`` (Fig. 4.18), ``p_theta`` (4.38),
        ``temperatures`` (4.19, 4.20, 4.40), ``mass_fraction_burned`` (4.36),
        ``heat_release`` (4.37, 4.39), ``torque`` (4.22, 4.42) and, with emissions,
        ``species`` (4.24, 4.25)."""
        import matplotlib.pyplot as plt

        sol = self.solution
        deg = rad_to_deg(sol.theta)
        figs: dict[str, Figure] = {}

        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        ax.plot(sol["V"] * 1e6, sol["p"] / 1e5, "C0", lw=1.4)
        ax.set_xlabel("cylinder volume [cm³]")
        ax.set_ylabel("pressure [bar]")
        ax.set_title(f"p–V, IVC→EVO (gross IMEP {self.imep_gross_bar:.2f} bar; Fig. 4.18)")
        ax.grid(True, alpha=0.3)
        figs["p_v"] = fig

        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        ax.plot(deg, sol["p"] / 1e5, "C0", lw=1.4)
        ax.axvline(-sol.conditions.spark_advance_deg, color="C3", ls="--", lw=0.8, label="spark")
        ax.plot([self.theta_p_max_deg_atdc], [self.p_max_bar], "kx", label="peak")
        ax.set_xlabel("crank angle [deg ATDC]")
        ax.set_ylabel("pressure [bar]")
        ax.set_title("In-cylinder pressure (Fig. 4.38)")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        figs["p_theta"] = fig

        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        ax.plot(deg, sol["T_u"], "C0", lw=1.4, label="unburned T_u")
        ax.plot(deg, sol["T_b"], "C3", lw=1.4, label="burned T_b")
        ax.set_xlabel("crank angle [deg ATDC]")
        ax.set_ylabel("temperature [K]")
        ax.set_title("Zone temperatures (Figs. 4.19, 4.20)")
        ax.legend(fontsize=8)
        ax.grid(True, alpha=0.3)
        figs["temperatures"] = fig

        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        ax.plot(deg, sol["x_b"], "C2", lw=1.4)
        ax.set_xlabel("crank angle [deg ATDC]")
        ax.set_ylabel("mass fraction burned [-]")
        ax.set_title("Mass fraction burned (Fig. 4.36)")
        ax.grid(True, alpha=0.3)
        figs["mass_fraction_burned"] = fig

        fig, (a1, a2) = plt.subplots(2, 1, sharex=True, figsize=(6.5, 5.5))
        rad_per_deg = deg_to_rad(1.0)  # J/rad -> J/deg
        a1.plot(deg, sol["dQ_chem"] * rad_per_deg, "C1", lw=1.4, label="chemical heat release")
        a1.plot(deg, sol["dQ_wall"] * rad_per_deg, "C0", lw=1.2, label="wall heat loss")
        a1.set_ylabel("rate [J/deg]")
        a1.legend(fontsize=8)
        a2.plot(deg, sol["Q_chem"], "C1", lw=1.4, label="released")
        a2.plot(deg, sol["Q"], "C0", lw=1.2, label="lost to walls")
        a2.plot(deg, sol["W"], "C2", lw=1.2, label="work ∫p dV")
        a2.set_ylabel("cumulative [J]")
        a2.set_xlabel("crank angle [deg ATDC]")
        a2.legend(fontsize=8)
        for a in (a1, a2):
            a.grid(True, alpha=0.3)
        fig.suptitle("Heat release and heat loss (Figs. 4.37, 4.39)")
        figs["heat_release"] = fig

        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        ax.plot(deg, sol["torque"], "C4", lw=1.4)
        ax.axhline(0.0, color="0.4", lw=0.8)
        ax.set_xlabel("crank angle [deg ATDC]")
        ax.set_ylabel("gas torque [N·m]")
        ax.set_title("Gas torque (p − p_cc)·dV/dθ of the cylinder (Figs. 4.22, 4.42)")
        ax.grid(True, alpha=0.3)
        figs["torque"] = fig

        if "NO_ppm" in sol.signals:
            fig, ax = plt.subplots(figsize=(6.5, 4.2))
            for k, color in (("NO", "C3"), ("CO", "C0")):
                ax.plot(deg, sol[f"{k}_ppm"], color, lw=1.4, label=f"{k} kinetic")
                if f"{k}_eq_ppm" in sol.signals:
                    ax.plot(
                        deg, sol[f"{k}_eq_ppm"], color, lw=0.8, ls="--", label=f"{k} equilibrium"
                    )
            ax.set_yscale("log")
            ax.set_xlabel("crank angle [deg ATDC]")
            ax.set_ylabel("burned-zone mole fraction [ppm]")
            ax.set_title("NO and CO kinetics (Figs. 4.24, 4.25)")
            ax.legend(fontsize=8)
            ax.grid(True, alpha=0.3)
            figs["species"] = fig
        return figs

    def save_plots(self, folder: Any) -> list[Any]:
        """Write every figure of :meth:`plot` as ``<name>.png`` into ``folder``."""
        from pathlib import Path

        import matplotlib.pyplot as plt

        out = Path(folder)
        out.mkdir(parents=True, exist_ok=True)
        files = []
        for name, fig in self.plot().items():
            path = out / f"{name}.png"
            fig.savefig(path, dpi=120, bbox_inches="tight")
            plt.close(fig)
            files.append(path)
        return files


@functools.lru_cache(maxsize=16)
def cycle_model(
    burn: str = "wiebe",
    burned_gas: str = "equilibrium",
    emissions: bool = False,
    rtol: float = 1e-8,
) -> ClosedCycleModel:
    """A (cached) :class:`ClosedCycleModel` with reference tolerances."""
    return ClosedCycleModel(
        burn, burned_gas=burned_gas, emissions=emissions, rtol=rtol, atol=rtol * 1e-2
    )


def engine_cycle(
    *,
    rpm: float = 3000.0,
    spark_deg_btdc: float = 30.0,
    trapped_mass: float = 0.5e-3,
    burn: str = "wiebe",
    burn_duration_deg: float = 60.0,
    wiebe_a: float = 5.0,
    wiebe_m: float = 2.0,
    T_ivc: float = 330.0,
    T_wall: float = 473.0,
    phi: float = 1.0,
    burned_gas: str = "equilibrium",
    emissions: bool | None = None,
    geometry: CylinderGeometry | None = None,
    conditions: dict[str, float] | None = None,
) -> EngineCycleResult:
    """Run one single-cylinder closed cycle and evaluate it.

    Parameters
    ----------
    rpm
        Engine speed [rpm].
    spark_deg_btdc
        Spark advance [deg before firing TDC].
    trapped_mass
        Charge mass at IVC [kg].
    burn
        ``"wiebe"`` or ``"bk"`` (Blizard–Keck).
    burn_duration_deg, wiebe_a, wiebe_m
        Wiebe duration Δθ [deg], efficiency factor a and form factor m.
    T_ivc, T_wall
        Charge temperature at IVC and wall temperature [K].
    phi
        Equivalence ratio [1].
    burned_gas
        ``"equilibrium"`` (dissociating products; reproduces the notes' sanity figures)
        or ``"frozen"`` (``γ_b(T)`` of 4.16).
    emissions
        Integrate the kinetic NO and CO (``no_ppm``, ``co_ppm`` at EVO); default: when
        the emissions package is available.
    geometry
        Cylinder geometry (default Table 4.1).
    conditions
        Further :class:`CycleConditions` fields (``x_dil``, ``p_exhaust``, …).

    Raises
    ------
    ptctrl.errors.ParameterError
        For inputs outside the model (rpm ≤ 0, trapped mass ≤ 0, Φ outside 0.5–1.6, a
        spark outside the closed cycle).
    """
    law = (
        WiebeLaw(a=wiebe_a, m=wiebe_m, duration_deg=burn_duration_deg)
        if burn == "wiebe"
        else BlizardKeckLaw()
    )
    cond = CycleConditions(
        rpm=rpm,
        trapped_mass=trapped_mass,
        spark_advance_deg=spark_deg_btdc,
        phi=phi,
        T_ivc=T_ivc,
        T_wall=T_wall,
        burn=law,
        **(conditions or {}),
    )
    cond.validate()
    if emissions is None:
        emissions = kinetics_available()
    model = cycle_model(burn, burned_gas, bool(emissions))
    return EngineCycleResult.from_solution(model.solve(geometry or CylinderGeometry(), cond))
