"""Control-oriented powertrain models derived from the plant's own symbolic components.

The models are assembled from the same component classes as
:func:`ptctrl.powertrain.build_powertrain` (same component names, so the same parameter
paths apply) and wired by the same :func:`ptctrl.powertrain.wire_powertrain`, then reduced:

=====================  ===========================================================  ==========
change                 reason                                                        effect
=====================  ===========================================================  ==========
gearbox → IdealGear    one gear per MPC stage; its ratio/efficiency become stage     no modes
                       parameters, so a gear preview (or a shift MPC) needs no
                       re-compilation
drive shaft dropped    shaft mode at ≈ 10 Hz, far above the MPC bandwidth; stiff     −1 state
tire → rolling wheel   relaxation-length slip dynamics are stiff at low speed and   −1 state
                       carry < 0.2 % slip in traction
brake slip_forward     the stick/slip brake has modes; forward slip with the         no modes
                       command faded out by ``tanh(v/v_fade)`` never drives back
converter smooth,      Q (fluid inertia) and w_s (regularised one-way clutch) have   stiff
stiff states           time constants of 0.4–1 ms; they are integrated by the
                       linearly implicit (L-stable) Euler method inside each step
p_exh, p_m stiff       manifold filling is fast (exhaust ≈ 10 ms; intake 20–200 ms,   stiff
                       and explosive at a tip-in): same treatment
T_m frozen             intake temperature moves by a few K; held at its measured      1 → param
                       value over the horizon
x_egr = 0              EGR valve closed by the calibration: the fraction stays 0     −1 state
s, h dropped           distance and height feed nothing back                          −2 states
lock-up locked         the smooth lock-up (tanh over 0.5 rad/s) is stiff; when the   −1 state
(variant "locked")     clutch is engaged the engine is joined rigidly to the gear
=====================  ===========================================================  ==========

Spark advance is the model's own MBT output (the ECU runs at MBT), Φ follows the
calibration's full-load enrichment through a smooth step. What is left is
``x = [v, engine speed, p_m, p_exh, idle integrator, w_s, Q]`` (open converter) or
``[v, p_m, p_exh, idle integrator]`` (locked).

Why the fast converter states are not made quasi-static (``ẋ = 0``, solved by Newton):
at zero flow the stator's equation degenerates (no fluid torque, a free one-way clutch:
any ``w_s`` is an equilibrium), so Newton jumps to a spurious no-flow root whenever the
flow reverses — exactly at tip-in after coasting. The linearly implicit Euler step
``z⁺ = z + h (I − h ∂f_z/∂z)⁻¹ f_z`` behaves like a damped Newton step where the
dynamics are fast and like the true (slow, neutral) dynamics where they are not.
:func:`ptctrl.evaluation.validation.compare_with_plant` measures the error against the full
hybrid plant.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ptctrl.errors import PtctrlError
from ptctrl.plant import Component, Plant, PlantBuilder
from ptctrl.plant.converter import TorqueConverter
from ptctrl.plant.driveline import DiscBrake, Vehicle
from ptctrl.plant.engine import MeanValueEngine
from ptctrl.plant.library import IdealGear, Inertia
from ptctrl.plant.library.translational import IdealRollingWheel
from ptctrl.powertrain.builder import default_parameters, powertrain_value, wire_powertrain

__all__ = [
    "STAGE_PARAMETERS",
    "ControlModel",
    "build_control_model",
    "control_model_plant",
    "gear_parameters",
]

#: Parameters that may change from stage to stage of a horizon (in this order).
STAGE_PARAMETERS = ("gear.ratio", "gear.efficiency", "vehicle.grade", "engine.T_m")

#: Model inputs (in this order): throttle [1] and brake pedal [1].
INPUTS = ("throttle", "brake")

#: Output signals of the model (in this order).
OUTPUTS = ("fuel_rate", "engine_speed", "acceleration", "engine_torque", "vehicle_speed")

_STIFF = ("converter.Q", "converter.w_s", "engine.p_exh", "engine.p_m")
#: Nominal magnitudes of the states (scaling of the optimisation variables).
SCALES = {
    "vehicle.v": 10.0,
    "engine.w": 200.0,
    "engine.p_m": 5.0e4,
    "engine.idle_integral": 0.1,
    "engine.p_exh": 1.0e5,
    "converter.w_s": 100.0,
    "converter.Q": 0.05,
}
#: Largest change of a stiff state in one integration step (smooth limiter: a throttle
#: tip-in at low manifold pressure would otherwise overshoot the linearly implicit step).
STEP_LIMITS = {
    "engine.p_m": 2.0e4,
    "engine.p_exh": 2.0e4,
    "converter.w_s": 100.0,
    "converter.Q": 0.05,
}
#: Physical ranges of the states (bounds of the optimisation variables, wide enough never
#: to bind in normal driving; they keep NLP iterates where the model is defined).
RANGES = {
    "vehicle.v": (-1.0, 70.0),
    "engine.w": (30.0, 800.0),
    "engine.p_m": (3.0e3, 1.1e5),
    "engine.idle_integral": (-20.0, 20.0),
    "engine.p_exh": (5.0e4, 3.0e5),
    "converter.w_s": (-50.0, 1000.0),
    "converter.Q": (-0.3, 0.3),
}
_DROPPED = ("vehicle.s", "vehicle.h")
_FIXED = {"engine.x_egr": 0.0}
_FROZEN = {"engine.T_m": "engine.T_m"}


def control_model_plant(variant: str = "open") -> Plant:
    """The reduced powertrain as a :class:`~ptctrl.plant.Plant` (before the reductions of the DAE).

    Parameters
    ----------
    variant
        ``"open"`` (converter fluid coupling) or ``"locked"`` (lock-up engaged: engine
        rigidly on the gear, converter inertias kept as one inertia).
    """
    if variant not in ("open", "locked"):
        raise PtctrlError(f"control model variant '{variant}': expected 'open' or 'locked'")
    b = PlantBuilder()
    # the same component names as the plant's, so the same parameter paths apply; added
    # in this order, which fixes the order of the model's states (vehicle speed first)
    parts: dict[str, Component] = {
        "vehicle": b.add(Vehicle("vehicle")),
        "wheel": b.add(Inertia("wheel")),
        "tire": b.add(IdealRollingWheel("tire")),
        "brake": b.add(DiscBrake("brake", initial="slip_forward")),
        "final_drive": b.add(IdealGear("final_drive")),
        "gearbox": b.add(IdealGear("gear")),
        "output_shaft": b.add(Inertia("output_shaft")),
        "engine": b.add(MeanValueEngine("engine")),
    }
    if variant == "open":
        parts["converter"] = b.add(TorqueConverter("converter", variant="smooth", lockup=False))
    else:
        parts["converter"] = b.add(Inertia("converter_rotor"))
    wire_powertrain(b, parts)  # no drive shaft: the final drive drives the wheel
    return b.build()


def gear_parameters(params: Mapping[str, float], gear: int) -> tuple[float, float]:
    """``(ratio, efficiency)`` of ``gear`` (1–4) from the plant's gearbox parameters."""
    ratio = powertrain_value(params, f"gearbox.ratio_{gear}")
    return ratio, powertrain_value(params, f"gearbox.efficiency_{gear}")


def _model_parameters(plant: Plant, params: Mapping[str, float]) -> dict[str, float]:
    """Plant parameters renamed onto the control model's components."""
    known = set(plant.parameter_names)
    out = {k: float(v) for k, v in params.items() if k in known}
    if "tire.r" in known and "tire.r" in params:
        out["tire.r"] = float(params["tire.r"])
    if "converter_rotor.J" in known:
        out["converter_rotor.J"] = powertrain_value(params, "converter.I_p") + powertrain_value(
            params, "converter.I_t"
        )
    ratio, eff = gear_parameters(params, 1)
    out["gear.ratio"], out["gear.efficiency_forward"] = ratio, eff
    return out


@dataclass(frozen=True)
class ControlModel:
    """A reduced, smooth powertrain model for MPC: ``ẋ = f(x, u, q)``, ``y = h(x, u, q)``.

    Attributes
    ----------
    variant
        ``"open"`` or ``"locked"`` converter.
    x_names
        States (plant signal paths, so that full-state feedback reads them by name).
    stiff
        Names of the stiff states (integrated implicitly, see the module docstring).
    u_names, q_names, y_names
        Inputs :data:`INPUTS`, stage parameters :data:`STAGE_PARAMETERS`, outputs
        :data:`OUTPUTS`.
    f, y
        CasADi Functions ``(x, u, q)`` → state derivative and outputs.
    """

    variant: str
    x_names: tuple[str, ...]
    stiff: tuple[str, ...]
    f: ca.Function = field(repr=False)
    y: ca.Function = field(repr=False)
    u_names: tuple[str, ...] = INPUTS
    q_names: tuple[str, ...] = STAGE_PARAMETERS
    y_names: tuple[str, ...] = OUTPUTS

    @property
    def nx(self) -> int:
        return len(self.x_names)

    @property
    def x_scale(self) -> np.ndarray:
        """Nominal magnitude of every state (for scaling)."""
        return np.array([SCALES.get(n, 1.0) for n in self.x_names])

    @property
    def x_range(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lower, upper)`` physical ranges of ``x`` (see :data:`RANGES`)."""
        lo = np.array([RANGES.get(n, (-np.inf, np.inf))[0] for n in self.x_names])
        hi = np.array([RANGES.get(n, (-np.inf, np.inf))[1] for n in self.x_names])
        return lo, hi

    @property
    def speed_index(self) -> int:
        """Position of the vehicle speed in ``x``."""
        return self.x_names.index("vehicle.v")

    @property
    def measurements(self) -> tuple[str, ...]:
        """Plant signals that full-state feedback reads."""
        return (*self.x_names, "engine.T_m")

    def state_from_measurements(self, y: Mapping[str, float]) -> np.ndarray:
        """Full-state feedback: ``x`` from the plant signals ``y`` (by path)."""
        return np.array([float(y[n]) for n in self.x_names])

    def discrete(self, dt: float, substeps: int = 2) -> ca.Function:
        """One sample ``dt`` [s]: ``F(x, u, q) -> (x_next, fuel, y_end)``.

        Each of ``substeps`` steps of ``h = dt/substeps`` first advances the stiff states
        by the two-stage L-stable Rosenbrock method ROS2 (Verwer et al. 1999; the slow
        states held), then the others by RK4 (the stiff states held); ``fuel`` [kg] is
        the RK4 quadrature of the fuel rate.
        """
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", len(self.u_names))
        q = ca.SX.sym("q", len(self.q_names))
        i_s = [self.x_names.index(n) for n in self.stiff]
        h = dt / substeps
        xk, fuel = x, ca.SX(0)

        def rate(xs: ca.SX) -> tuple[ca.SX, ca.SX]:
            return self.f(xs, u, q), self.y(xs, u, q)[0]

        stiff_jac = ca.Function(
            "stiff_jac", [x, u, q], [ca.jacobian(self.f(x, u, q)[i_s], x)[:, i_s]]
        )
        gamma = 1 + 1 / np.sqrt(2)
        limit = np.array([STEP_LIMITS.get(n, np.inf) for n in self.stiff])
        embed = np.zeros((self.nx, len(i_s)))
        embed[i_s, range(len(i_s))] = 1.0
        E = ca.DM(embed)
        for _ in range(substeps):
            if i_s:
                W = ca.SX.eye(len(i_s)) - gamma * h * stiff_jac(xk, u, q)
                k1 = ca.solve(W, self.f(xk, u, q)[i_s])
                x1 = xk + ca.mtimes(E, limit * ca.tanh(h * k1 / limit))
                k2 = ca.solve(W, self.f(x1, u, q)[i_s] - 2 * k1)
                step = 1.5 * h * k1 + 0.5 * h * k2
                xk = xk + ca.mtimes(E, limit * ca.tanh(step / limit))
            mask = ca.DM([0.0 if i in i_s else 1.0 for i in range(self.nx)])
            k1, f1 = rate(xk)
            k2, f2 = rate(xk + h / 2 * mask * k1)
            k3, f3 = rate(xk + h / 2 * mask * k2)
            k4, f4 = rate(xk + h * mask * k3)
            xk = xk + h / 6 * mask * (k1 + 2 * k2 + 2 * k3 + k4)
            fuel = fuel + h / 6 * (f1 + 2 * f2 + 2 * f3 + f4)
        return ca.Function(
            "F", [x, u, q], [xk, fuel, self.y(xk, u, q)], ["x", "u", "q"], ["x_next", "fuel", "y"]
        )

    def stage_parameters(
        self, gear_ratio: float, gear_efficiency: float, grade: float, T_m: float
    ) -> np.ndarray:
        """A stage parameter vector in :data:`STAGE_PARAMETERS` order."""
        return np.array([gear_ratio, gear_efficiency, grade, T_m], dtype=float)


def build_control_model(
    params: Mapping[str, float] | None = None,
    variant: str = "open",
    *,
    brake_fade_speed: float = 0.3,
    phi_full_load: float = 1.1,
    full_load_throttle: float = 0.95,
) -> ControlModel:
    """Derive the reduced model of :mod:`this module <ptctrl.mpc.control_model>`.

    Parameters
    ----------
    params
        Plant parameter values by path (e.g. :func:`ptctrl.powertrain.default_parameters`);
        every component of the model takes the plant's value of the same path.
    variant
        ``"open"`` or ``"locked"`` lock-up clutch.
    brake_fade_speed
        Speed [m/s] below which the brake command fades out (``tanh(v/v_fade)``). The
        plant's brake sticks at rest; a sharper fade is closer to that, but the hill start
        (5 % grade, throttle MPC) then depends on round-off: at 0.05 m/s its jerk moved
        between 0.55 and 3.4 m/s³ under a change of the integrator's step control, at 0.3
        it stays at 0.31 (the converged optimum). The price at 0.3: pulling away on the
        flat, the MPC sees the brake as nearly free at rest and releases it late (UDDS
        0–60 s: 3.4 km/h error at 20.8 s, RMS 0.35 km/h).
    phi_full_load, full_load_throttle
        The calibration's enrichment, smoothed over 0.01 of throttle [1].

    Returns
    -------
    ControlModel
    """
    values = dict(params) if params is not None else dict(default_parameters())
    plant = control_model_plant(variant)
    dae = plant.dae({"brake.state": "slip_forward"})
    if dae.z_names:
        raise PtctrlError(f"control model has unexpected algebraic variables {dae.z_names}")
    pnum = plant.parameter_vector(_model_parameters(plant, values))
    q = ca.SX.sym("q", len(STAGE_PARAMETERS))
    u = ca.SX.sym("u", len(INPUTS))
    # parameters: numbers, except the stage-varying ones
    p_sub = [ca.SX(float(v)) for v in pnum]
    p_sub[dae.p_names.index("gear.ratio")] = q[0]
    p_sub[dae.p_names.index("gear.efficiency_forward")] = q[1]
    p_sub[dae.p_names.index("gear.efficiency_reverse")] = q[1]
    xs = [dae.x[i] for i in range(dae.x.numel())]
    names = dae.x_names
    x_keep = tuple(n for n in names if n not in (*_DROPPED, *_FIXED, *_FROZEN))
    x_new = ca.SX.sym("x", len(x_keep))
    x_sub: list[ca.SX] = []
    for n in names:
        if n in x_keep:
            x_sub.append(x_new[x_keep.index(n)])
        elif n in _FIXED:
            x_sub.append(ca.SX(_FIXED[n]))
        elif n in _FROZEN:
            x_sub.append(q[STAGE_PARAMETERS.index(_FROZEN[n])])
        else:
            x_sub.append(ca.SX(0.0))  # dropped: feeds nothing (checked below)
    sig = dict(zip(dae.signal_names, ca.vertsplit(dae.signal_expr), strict=True))
    speed = xs[names.index("vehicle.v")]
    throttle = u[0]
    inputs = {
        "vehicle.grade": q[2],
        "vehicle.wind": ca.SX(0.0),
        "brake.command": u[1] * ca.tanh(speed / brake_fade_speed),
        "engine.throttle": throttle,
        "engine.spark_advance": sig["engine.spark_mbt"],
        "engine.phi": 1.0
        + (phi_full_load - 1.0) * 0.5 * (1 + ca.tanh((throttle - full_load_throttle) / 0.01)),
        "engine.egr_area": ca.SX(0.0),
    }
    u_sub = [inputs[n] for n in dae.u_names]

    def reduce(expr: ca.SX) -> ca.SX:
        # inputs first (spark refers to states and parameters), then states and parameters
        out = ca.substitute(expr, dae.u, ca.vertcat(*u_sub))
        return ca.substitute(out, ca.vertcat(dae.x, dae.p), ca.vertcat(*x_sub, *p_sub))

    ode = ca.vertsplit(dae.ode_expr)
    for n in _DROPPED:
        if ca.depends_on(ca.vertcat(*ode), xs[names.index(n)]):
            raise PtctrlError(f"control model: dropped state {n} feeds the dynamics")
    f = reduce(ca.vertcat(*[ode[names.index(n)] for n in x_keep]))
    w_engine = sig["engine.w"]
    y = reduce(
        ca.vertcat(
            sig["engine.fuel_rate"],
            w_engine,
            sig["vehicle.a"],
            sig["engine.torque_brake"],
            speed,
        )
    )
    args, arg_names = [x_new, u, q], ["x", "u", "q"]
    return ControlModel(
        variant=variant,
        x_names=x_keep,
        stiff=tuple(n for n in x_keep if n in _STIFF),
        f=ca.Function("f", args, [f], arg_names, ["xdot"]),
        y=ca.Function("y", args, [y], arg_names, ["y"]),
    )
