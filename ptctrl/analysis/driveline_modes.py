"""Driveline vibration analysis of the mean-value powertrain (thesis §6.2).

The powertrain of :func:`~ptctrl.powertrain.build_powertrain` is trimmed at steady cruise
in each gear on a flat road, with the lock-up clutch open and locked, and linearized
exactly with an engine-torque disturbance as input (a
:class:`~ptctrl.plant.library.TorqueSource` on the crank, see :func:`driveline_plant`). The
modes of each linear model are classified by where they keep their energy, and the
frequency response from engine torque to vehicle acceleration is what the driver feels.

Operating points
----------------
Gear ``g`` engaged, vehicle speed held (:data:`CRUISE_SPEEDS_KMH`, 15/30/50/80 km/h: the
engine turns 1350–2150 rpm), distance and height held (they are not in ``steady``: they
integrate the speed), brake released (``slip_forward`` with a zero command), the throttle
free (trimmed to hold the speed), spark at MBT (a fixed-point iteration on the engine's
``spark_mbt`` output, as the baseline controller commands it), Φ = 1, no EGR, and every
other state steady, the idle integrator included (it settles with the bypass closed). The
lock-up clutch is ``open`` or ``locked`` (capacity :data:`LOCKUP_CAPACITY`, far above the
transmitted torque). The stator is trimmed ``free`` and then ``locked``, and the first
consistent one is kept (free needs ``w_s ≥ 0``, locked ``τ_s ≥ 0``); every other guard of
the hybrid plant must hold too, so the hybrid plant would stay in the linearized modes.

Mode energies and damping sources
---------------------------------
For a mode ``x(t) = Re(v e^{λt})`` the stored energy (kinetic + potential of every
component, to second order about the operating point: ``E ≈ ½ δxᵀ H_E δx``) averages
``¼ vᴴ H_E v`` over a period. Its share in mode state ``i`` is
``Re(v̄_i (H_E v)_i) / vᴴ H_E v`` (the shares add up to 1; a state of a rigid group carries
the whole group, e.g. ``engine.w`` is crank + pump + turbine + gearbox when the converter
is locked). The net dissipated power of component ``c`` (dissipated minus supplied, so an
engine whose torque falls with speed damps) averages ``¼ vᴴ H_{P,c} v``, and the decay of
the mode's energy gives its damping ratio contribution
``ζ_c = vᴴ H_{P,c} v / (2 |λ| vᴴ H_E v)``; the sum matches ``ζ`` for the mechanical modes
(an energy estimate, exact for light damping). States that carry no energy (manifold
pressures and temperatures, the idle integrator) are thermodynamic or control states:
:attr:`DrivelineMode.participation` is the share of the mode's (dimensionless) participation
factors ``|w_i v_i|`` in the energy-carrying states, and a mode is *mechanical* when it
is at least :data:`MECHANICAL_PARTICIPATION`.

Which mode is the shuffle
-------------------------
The shuffle is the driveline's first torsional mode: the lowest-frequency oscillatory
mechanical mode with at least :data:`SHAFT_ENERGY_SHARE` of its energy in the drive-shaft
twist (``drive_shaft.phi_rel``). The energy criterion, not the frequency, separates it
from the locked converter's internal fluid/stator mode (1–1.3 Hz, all its energy in the
converter, undamped: at ``Q = 0`` with a co-rotating stator the fluid losses have zero
slope), from the engine's slow motion on the fluid coupling (open converter, little shaft
energy) and from wheel hop (25–28 Hz, mostly wheel and tire).

The mode that carries a tip-in to the vehicle is the oscillatory mechanical mode with the
largest *tip-in amplitude* ``2|r/λ|`` (``r`` the residue of ``a/τ_e`` at the pole): the
amplitude of that mode's oscillation in the vehicle acceleration after a unit step of
engine torque [m/s² per N·m] (:attr:`DrivelineCase.response_mode`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from ptctrl.errors import OperatingPointError, PtctrlError
from ptctrl.linearize.frequency import FrequencyResponse, frequency_response
from ptctrl.linearize.linear_model import LinearModel
from ptctrl.linearize.linearize import linearize
from ptctrl.linearize.operating_point import OperatingPoint, TrimProblem
from ptctrl.plant import Plant, PlantBuilder
from ptctrl.plant.converter import TorqueConverter
from ptctrl.plant.driveline import AutomaticGearbox, DiscBrake, Tire, Vehicle
from ptctrl.plant.library import IdealGear, Inertia, SpringDamper, TorqueSource
from ptctrl.plant.parameters import ParameterSet
from ptctrl.powertrain.builder import default_parameters

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = [
    "ACCELERATION",
    "CRUISE_SPEEDS_KMH",
    "ENGINE_TORQUE",
    "GEARS",
    "LOCKUP_CAPACITY",
    "LOCKUP_STATES",
    "MECHANICAL_PARTICIPATION",
    "SHAFT_ENERGY_SHARE",
    "SHAFT_TWIST",
    "DrivelineAnalysis",
    "DrivelineCase",
    "DrivelineMode",
    "TwoInertiaEstimate",
    "cruise_modes",
    "cruise_operating_point",
    "default_omega",
    "driveline_case",
    "driveline_modes",
    "driveline_parameters",
    "driveline_plant",
    "modal_analysis",
    "two_inertia_estimate",
]

#: Input of the analysis plant: a torque added to the engine's on the crank [N·m].
ENGINE_TORQUE = "engine_torque.tau"
#: Output whose response the driver feels: vehicle acceleration [m/s²].
ACCELERATION = "vehicle.a"
#: Mode state of the drive-shaft twist [rad].
SHAFT_TWIST = "drive_shaft.phi_rel"
#: Gears analysed.
GEARS: tuple[str, ...] = ("1", "2", "3", "4")
#: Lock-up clutch states analysed (``converter.lockup`` modes).
LOCKUP_STATES: tuple[str, ...] = ("open", "locked")
#: Cruise speed of each gear [km/h]: the engine at 1350–2150 rpm (sedan defaults).
CRUISE_SPEEDS_KMH: dict[str, float] = {"1": 15.0, "2": 30.0, "3": 50.0, "4": 80.0}
#: Lock-up clutch capacity while locked [N·m]: only its guards see it (cap ≥ |τ_lockup|).
LOCKUP_CAPACITY = 500.0
#: Smallest drive-shaft share of a mode's energy for the shuffle (see the module docstring).
SHAFT_ENERGY_SHARE = 0.15
#: Smallest participation of the energy-carrying states for a mechanical mode.
MECHANICAL_PARTICIPATION = 0.5

_OUTPUTS = (ACCELERATION, "drive_shaft.tau", "engine.w")
_HELD_STATES = ("vehicle.s", "vehicle.h")


def default_omega() -> np.ndarray:
    """Frequency grid of the responses: 0.05–50 Hz, 400 points [rad/s]."""
    return 2.0 * np.pi * np.logspace(np.log10(0.05), np.log10(50.0), 400)


# -- plant, parameters, operating points ----------------------------------------------------
def driveline_plant() -> Plant:
    """The mean-value powertrain with an engine-torque disturbance input on the crank.

    The components, connections and parameters are those of
    :func:`~ptctrl.powertrain.build_powertrain` (``engine="mvem", lockup=True``, hybrid
    converter: the lock-up and stator modes are what the analysis switches) plus a
    :class:`~ptctrl.plant.library.TorqueSource` ``engine_torque`` on the engine flange, whose
    input :data:`ENGINE_TORQUE` adds to the engine's own torque (0 at the operating points).

    Returns
    -------
    Plant
    """
    from ptctrl.plant.engine import MeanValueEngine

    b = PlantBuilder()
    eng = b.add(MeanValueEngine("engine"))
    disturbance = b.add(TorqueSource("engine_torque"))
    tc = b.add(TorqueConverter("converter", variant="hybrid", lockup=True))
    gearbox = b.add(AutomaticGearbox("gearbox"))
    output_shaft = b.add(Inertia("output_shaft"))
    final_drive = b.add(IdealGear("final_drive"))
    shaft = b.add(SpringDamper("drive_shaft"))
    wheel = b.add(Inertia("wheel"))
    brake = b.add(DiscBrake("brake"))
    tire = b.add(Tire("tire"))
    vehicle = b.add(Vehicle("vehicle"))
    b.connect(eng.flange, tc.pump)
    b.connect(disturbance.flange, tc.pump)
    b.connect(tc.turbine, gearbox.flange_a)
    b.connect(gearbox.flange_b, output_shaft.flange_a)
    b.connect(output_shaft.flange_b, final_drive.flange_a)
    b.connect(final_drive.flange_b, shaft.flange_a)
    b.connect(shaft.flange_b, wheel.flange_a)
    b.connect(wheel.flange_b, brake.flange)
    b.connect(wheel.flange_b, tire.flange)
    b.connect(tire.flange_t, vehicle.flange)
    return b.build()


def driveline_parameters(overrides: Mapping[str, float] | None = None) -> ParameterSet:
    """The sedan's MVEM parameter set with ``overrides`` (a file's set keeps its origins)."""
    base = default_parameters("mvem")
    if not overrides:
        return base
    if isinstance(overrides, ParameterSet):
        return base.merged(overrides)
    return base.with_overrides(dict(overrides))


def cruise_modes(gear: str, lockup: str, stator: str) -> dict[str, str]:
    """Mode combination of steady driving in ``gear`` with the lock-up clutch ``lockup``."""
    if gear not in GEARS:
        raise PtctrlError(f"gear must be one of {', '.join(GEARS)}, not '{gear}'")
    if lockup not in LOCKUP_STATES:
        raise PtctrlError(f"lock-up state must be one of {', '.join(LOCKUP_STATES)}")
    return {
        "gearbox.gear": gear,
        "gearbox.phase": "engaged",
        "gearbox.power_flow": "forward",
        "final_drive.power_flow": "forward",
        "brake.state": "slip_forward",
        "converter.stator": stator,
        "converter.lockup": lockup,
    }


def _values(plant: Plant, params: Mapping[str, float]) -> dict[str, float]:
    p = plant.parameter_vector(params)
    return dict(zip(plant.parameter_names, map(float, p), strict=True))


def _guesses(
    v: Mapping[str, float], gear: str, lockup: str, stator: str, speed: float
) -> list[dict[str, float]]:
    """Initial guesses: kinematics from the speed, converter slip and flow scaled from the
    Table 3.1 converter at its coupling point (Q = 0.0346 m³/s at w_p = 223 rad/s)."""
    w_wheel = speed / v["tire.r"]
    w_out = w_wheel * v["final_drive.ratio"]
    w_t = w_out * v[f"gearbox.ratio_{gear}"]
    flow = v["converter.A"] * v["converter.r_p"] / (0.0097 * 0.11)
    out = []
    slips = (0.0,) if lockup == "locked" else (0.08, 0.04, 0.15, 0.3)
    for slip in slips:
        w_e = w_t / (1.0 - slip)
        q = 0.0 if lockup == "locked" else 0.0346 * flow * (w_e / 223.0) * min(1.0, 4 * slip)
        w_s = (w_e if lockup == "locked" else 0.6 * w_e) if stator == "free" else 0.0
        out.append(
            {
                "engine.w": w_e,
                "converter.w_p": w_e,
                "converter.w_t": w_t,
                "converter.w_s": w_s,
                "converter.Q": q,
                "output_shaft.w": w_out,
                "wheel.w": w_wheel,
                "drive_shaft.phi_rel": 0.0,
                "tire.delta": 0.0,
                "engine.p_m": 4.0e4,
                "engine.T_m": 293.0,
                "engine.x_egr": 0.0,
                "engine.p_exh": 1.02e5,
                "engine.idle_integral": 0.0,
                "engine.throttle": 0.08,
            }
        )
    return out


def _consistent(plant: Plant, op: OperatingPoint) -> str:
    """Why ``op`` would leave its modes at once ('' if it would not)."""
    stator = op.modes["converter.stator"]
    if stator == "locked" and op["converter.tau_s"] < 0.0:
        return f"locked stator with reaction τ_s = {op['converter.tau_s']:.3g} N·m < 0"
    if stator == "free" and op["converter.w_s"] < 0.0:
        return f"free stator turning backwards (w_s = {op['converter.w_s']:.3g} rad/s)"
    dae = plant.dae(op.modes)
    g = np.array(dae.guards(op.x_vector, op.z_vector, op.u_vector, op.p)).ravel()
    bad = [
        f"{comp}.{var} → {target} ({val:.3g})"
        for (comp, var, target), val in zip(dae.guard_info, g, strict=True)
        if val < 0.0 and not (comp == "converter" and var == "stator")
    ]
    return "guards violated: " + ", ".join(bad) if bad else ""


def cruise_operating_point(
    plant: Plant,
    params: Mapping[str, float],
    gear: str,
    lockup: str,
    speed_kmh: float,
    *,
    spark: float | str = "mbt",
    tol: float = 1e-6,
) -> OperatingPoint:
    """Steady cruise on a flat road in ``gear`` at ``speed_kmh`` with the lock-up ``lockup``.

    Parameters
    ----------
    plant
        :func:`driveline_plant` (any plant with its component names and the
        :data:`ENGINE_TORQUE` input).
    params
        Full parameter values by path (e.g. :func:`driveline_parameters`).
    gear
        ``"1"`` … ``"4"``.
    lockup
        ``"open"`` or ``"locked"``.
    speed_kmh
        Vehicle speed [km/h].
    spark
        Spark advance [rad], or ``"mbt"`` for the engine's MBT advance at the trimmed point
        (fixed-point iteration to 1e-6 rad).
    tol
        Largest steady-state residual (mixed units: rad/s², Pa/s, K/s, m/s²).

    Returns
    -------
    OperatingPoint
        Throttle solved; stator mode as the trim finds it (module docstring).

    Raises
    ------
    OperatingPointError
        If no stator mode gives a converged, consistent steady state.
    """
    if not (np.isfinite(speed_kmh) and speed_kmh > 0):
        raise PtctrlError(f"cruise speed must be positive, got {speed_kmh} km/h")
    v = _values(plant, params)
    p = plant.parameter_vector(params)
    speed = speed_kmh / 3.6
    reasons = []
    for stator in ("free", "locked"):
        modes = cruise_modes(gear, lockup, stator)
        dae = plant.dae(modes)
        held = {
            "engine.spark_advance": 0.45 if spark == "mbt" else float(spark),
            "engine.phi": 1.0,
            "engine.egr_area": 0.0,
            "converter.lockup_capacity": LOCKUP_CAPACITY if lockup == "locked" else 0.0,
            "brake.command": 0.0,
            "vehicle.grade": 0.0,
            "vehicle.wind": 0.0,
            ENGINE_TORQUE: 0.0,
            "vehicle.v": speed,
            "vehicle.s": 0.0,
            "vehicle.h": 0.0,
        }
        held = {k: val for k, val in held.items() if k in dae.u_names or k in dae.x_names}
        steady = [n for n in dae.x_names if n not in _HELD_STATES]
        problem = TrimProblem(
            plant, modes=modes, fix=list(held), free=["engine.throttle"], steady=steady
        )
        op, error = None, ""
        for guess in _guesses(v, gear, lockup, stator, speed):
            try:
                op = _solve_with_spark(problem, dict(held), p, guess, spark, tol)
                break
            except OperatingPointError as exc:
                error = str(exc).split(";")[0]
        if op is None:
            reasons.append(f"stator {stator}: {error}")
            continue
        why = _consistent(plant, op)
        if not why:
            return op
        reasons.append(f"stator {stator}: {why}")
    raise OperatingPointError(
        f"no consistent cruise point in gear {gear} at {speed_kmh:g} km/h with the lock-up "
        f"{lockup}: " + "; ".join(reasons)
    )


def _solve_with_spark(
    problem: TrimProblem,
    held: dict[str, float],
    p: np.ndarray,
    guess: Mapping[str, float],
    spark: float | str,
    tol: float,
) -> OperatingPoint:
    op = problem.solve(held, p, guess, tol)
    if spark != "mbt":
        return op
    for _ in range(20):
        mbt = op["engine.spark_mbt"]
        if abs(mbt - held["engine.spark_advance"]) < 1e-6:
            return op
        held["engine.spark_advance"] = mbt
        op = problem.solve(held, p, {**op.x, **op.z, **op.u}, tol)
    raise OperatingPointError("spark advance did not settle at MBT in 20 iterations")


# -- modes -------------------------------------------------------------------------------------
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
        (module docstring); sums to about ``damping_ratio`` for mechanical modes.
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


def _energy_functions(dae: Any) -> ca.Function:
    """``(x, z, u, p) -> (H_E, H_P)`` with ``H_P`` the per-component net-dissipation
    Hessians stacked horizontally, ``z`` eliminated to first order (``δz = Z_x δx``)."""
    n_c = len(dae.energy_names)
    table = ca.reshape(dae.energy_component_expr, 4, n_c) if n_c else ca.SX(4, 0)
    x, z = dae.x, dae.z
    xz = ca.vertcat(x, z)
    if z.numel():
        gz = ca.jacobian(dae.alg_expr, z)
        zx = -ca.solve(gz, ca.jacobian(dae.alg_expr, x))
        J = ca.vertcat(ca.SX.eye(x.numel()), zx)
    else:
        J = ca.SX.eye(x.numel())

    def hess(expr: ca.SX) -> ca.SX:
        H = ca.hessian(expr, xz)[0]
        return ca.mtimes([J.T, H, J])

    stored = hess(ca.sum1(ca.vertcat(table[0, :].T, table[1, :].T))) if n_c else ca.SX(0, 0)
    power = [hess(table[2, j] - table[3, j]) for j in range(n_c)]
    return ca.Function(
        "modal_energy",
        [dae.x, dae.z, dae.u, dae.p],
        [stored, ca.horzcat(*power) if power else ca.SX(x.numel(), 0)],
    )


def modal_analysis(plant: Plant, model: LinearModel) -> tuple[DrivelineMode, ...]:
    """Every mode of ``model`` with its energy distribution, damping sources and tip-in
    amplitude in the :data:`ENGINE_TORQUE` → :data:`ACCELERATION` channel.

    Parameters
    ----------
    plant
        The plant ``model`` was linearized from (for its energy expressions).
    model
        Linear model with its operating point, input :data:`ENGINE_TORQUE` and output
        :data:`ACCELERATION`.

    Returns
    -------
    tuple of DrivelineMode
        Sorted by natural frequency; poles at the origin (held integrators) left out.
    """
    op = model.operating_point
    if op is None:
        raise PtctrlError("the linear model carries no operating point")
    dae = plant.dae(op.modes)
    fn = _energy_functions(dae)
    H_E, H_P = (np.array(m, dtype=float) for m in fn(op.x_vector, op.z_vector, op.u_vector, op.p))
    n = model.A.shape[0]
    H_P = H_P.reshape(n, len(dae.energy_names), n)  # [:, j, :] = component j's Hessian
    carriers = np.nonzero(np.any(np.abs(H_E) > 0.0, axis=1))[0]
    T = dae.expand_matrix(op.p)
    groups = {
        name: tuple(plant.state_names[i] for i in np.nonzero(np.abs(T[:, j]) > 0)[0])
        for j, name in enumerate(dae.x_names)
    }
    lam, V = np.linalg.eig(model.A)
    W = np.linalg.inv(V)
    sub = model.select(inputs=[ENGINE_TORQUE], outputs=[ACCELERATION])
    b, c = sub.B[:, 0], sub.C[0, :]
    scale = max(1.0, float(np.max(np.abs(lam), initial=0.0)))
    modes = []
    for k in np.argsort(np.abs(lam), kind="stable"):
        pole = complex(lam[k])
        if abs(pole) <= 1e-9 * scale or pole.imag < -1e-9 * max(1.0, abs(pole)):
            continue
        v = V[:, k]
        pf = np.abs(W[k, :] * v)
        participation = float(pf[carriers].sum() / pf.sum()) if pf.sum() > 0 else 0.0
        e_total = float(np.real(np.conj(v) @ H_E @ v))
        energy: dict[str, float] = {}
        sources: dict[str, float] = {}
        if e_total > 0.0:
            hv = H_E @ v
            for i in carriers:
                energy[dae.x_names[i]] = float(np.real(np.conj(v[i]) * hv[i]) / e_total)
            for j, comp in enumerate(dae.energy_names):
                d = float(np.real(np.conj(v) @ H_P[:, j, :] @ v)) / (2 * abs(pole) * e_total)
                if abs(d) > 1e-6:
                    sources[comp] = d
        residue = complex((c @ v) * (W[k, :] @ b))
        factor = 2.0 if pole.imag > 1e-9 * max(1.0, abs(pole)) else 1.0
        modes.append(
            DrivelineMode(
                pole=pole,
                frequency_hz=abs(pole) / (2 * np.pi),
                damping_ratio=float(-pole.real / abs(pole)),
                energy=energy,
                damping_sources=sources,
                participation=participation,
                tip_in_amplitude=float(factor * abs(residue / pole)),
                group={name: groups[name] for name in energy},
            )
        )
    return tuple(modes)


# -- two-inertia estimate ------------------------------------------------------------------
@dataclass(frozen=True)
class TwoInertiaEstimate:
    """Shuffle frequency of the locked driveline as two inertias on the drive shaft.

    Inertias reflected to the wheel: engine side ``J1 = (J_e + I_p + I_t)(n i)² + J_o i²``
    (crank, pump, turbine through gear ratio ``n`` and final drive ``i``; gearbox output
    shaft through ``i``), vehicle side ``J2 = J_w + m r²``. ``f = √(k (J1 + J2)/(J1 J2))/2π``.

    Attributes
    ----------
    J_engine, J_vehicle
        ``J1``, ``J2`` [kg·m²] at the wheel.
    k_shaft
        Drive-shaft stiffness [N·m/rad].
    k_tire
        Tire tangential stiffness at the wheel ``r² F_z μ/(σ ζ₀)`` [N·m/rad] (slope of the
        force law at zero deflection).
    frequency_hz
        With the drive shaft alone (rigid tire) [Hz].
    series_frequency_hz
        With the drive shaft and the tire stiffness in series [Hz].
    """

    J_engine: float
    J_vehicle: float
    k_shaft: float
    k_tire: float
    frequency_hz: float
    series_frequency_hz: float


def two_inertia_estimate(params: Mapping[str, float], gear: str) -> TwoInertiaEstimate:
    """:class:`TwoInertiaEstimate` of the locked converter in ``gear`` (``params`` by path,
    complete, e.g. :func:`driveline_parameters`)."""
    v = params
    n, i = float(v[f"gearbox.ratio_{gear}"]), float(v["final_drive.ratio"])
    j_crank = float(v["engine.J"]) + float(v["converter.I_p"]) + float(v["converter.I_t"])
    j1 = j_crank * (n * i) ** 2 + float(v["output_shaft.J"]) * i**2
    r = float(v["tire.r"])
    j2 = float(v["wheel.J"]) + float(v["vehicle.m"]) * r**2
    k = float(v["drive_shaft.c"])
    slip_stiffness = float(v["tire.F_z"]) * float(v["tire.mu"]) / float(v["tire.zeta0"])
    k_t = r**2 * slip_stiffness / float(v["tire.sigma"])
    k_s = k * k_t / (k + k_t)
    inv = (j1 + j2) / (j1 * j2)
    return TwoInertiaEstimate(
        j1,
        j2,
        k,
        k_t,
        float(np.sqrt(k * inv) / (2 * np.pi)),
        float(np.sqrt(k_s * inv) / (2 * np.pi)),
    )


# -- cases and the analysis ------------------------------------------------------------------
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
        """The first torsional mode (module docstring); None if no oscillatory mode has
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
            "vehicle_speed_kmh": op["vehicle.v"] * 3.6,
            "engine_speed_rpm": op["engine.w"] * 30.0 / np.pi,
            "engine_torque_Nm": op["engine.torque_brake"],
            "throttle": op["engine.throttle"],
            "spark_advance_rad": op["engine.spark_advance"],
            "intake_pressure_Pa": op["engine.p_m"],
            "turbine_speed_rpm": w_t * 30.0 / np.pi,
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


def driveline_case(
    plant: Plant,
    params: Mapping[str, float],
    gear: str,
    lockup: str,
    speed_kmh: float,
    *,
    omega: np.ndarray | None = None,
    spark: float | str = "mbt",
) -> DrivelineCase:
    """Trim, linearize and analyse one gear and lock-up state (see :class:`DrivelineCase`)."""
    op = cruise_operating_point(plant, params, gear, lockup, speed_kmh, spark=spark)
    model = linearize(plant, op, inputs=[ENGINE_TORQUE], outputs=list(_OUTPUTS))
    modes = modal_analysis(plant, model)
    grid = default_omega() if omega is None else np.asarray(omega, dtype=float)
    response = frequency_response(
        model, ACCELERATION, ENGINE_TORQUE, grid, name=f"gear {gear}, {lockup}"
    )
    return DrivelineCase(
        gear,
        lockup,
        float(speed_kmh),
        op,
        model,
        modes,
        response,
        two_inertia_estimate(_values(plant, params), gear),
    )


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
                    "engine_rpm": case.operating_point["engine.w"] * 30.0 / np.pi,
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
        ax.set_ylabel("damping ratio ζ")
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


def driveline_modes(
    params: Mapping[str, float] | None = None,
    *,
    gears: Sequence[str] = GEARS,
    lockup_states: Sequence[str] = LOCKUP_STATES,
    speeds_kmh: Mapping[str, float] | None = None,
    omega: np.ndarray | None = None,
    spark: float | str = "mbt",
    plant: Plant | None = None,
) -> DrivelineAnalysis:
    """Driveline modes of the MVEM powertrain at cruise per gear and lock-up state.

    Parameters
    ----------
    params
        Parameter overrides by path (on the sedan defaults, :func:`driveline_parameters`).
    gears
        Gears to analyse (default ``"1"`` … ``"4"``).
    lockup_states
        ``"open"`` and/or ``"locked"``.
    speeds_kmh
        Cruise speed per gear [km/h] (default :data:`CRUISE_SPEEDS_KMH`).
    omega
        Frequency grid [rad/s] (default :func:`default_omega`).
    spark
        Spark advance [rad] or ``"mbt"``.
    plant
        A pre-built :func:`driveline_plant` (reuses its assembled modes).

    Returns
    -------
    DrivelineAnalysis
    """
    values = driveline_parameters(params)
    plant = plant or driveline_plant()
    speeds = dict(CRUISE_SPEEDS_KMH) | dict(speeds_kmh or {})
    grid = default_omega() if omega is None else np.asarray(omega, dtype=float)
    cases = {}
    for gear in gears:
        gear = str(gear)
        if gear not in speeds:
            raise PtctrlError(f"no cruise speed for gear {gear}")
        for lockup in lockup_states:
            cases[(gear, lockup)] = driveline_case(
                plant, values, gear, lockup, speeds[gear], omega=grid, spark=spark
            )
    overrides = {k: float(v) for k, v in (params or {}).items()}
    return DrivelineAnalysis(cases, grid, overrides)
