"""Four-cylinder crank-angle SI engine as one acausal component (thesis §4.1–4.2).

The "nonlinear multi-cycle model": four cylinders with the two-zone combustion of
:mod:`ptctrl.plant.engine.cylinder`, a crankshaft with its moving masses and friction
(:mod:`~ptctrl.plant.engine.cylinder.crank`), and the intake manifold, throttle, EGR and
exhaust manifold of the mean-value engine (:mod:`ptctrl.plant.engine.gas`), so throttle
and EGR act through the manifold. One output flange ``flange`` and the inputs and main
outputs of :class:`~ptctrl.plant.engine.MeanValueEngine`: the two engines are
interchangeable (same pump connection, same ECU signals).

**Formulation (why hybrid modes).** The crank angle ``θ`` and speed ``w`` are free states,
so the engine runs at variable speed inside a powertrain. Each cylinder has a mode
variable ``cylN`` ∈ (intake, compression, combustion, expansion, exhaust) switched by
crank-angle guards on its cycle angle ``ψ = θ − θ₀ − 2π`` (from firing TDC; ``θ₀`` the
start of its current cycle): the stroke schedule of eq. 4.49 as corrected in the notes
(compression at BDC 180°, exhaust at BDC 540° into the cycle, firing order 1-2-4-3 at
180°). Within a mode the cylinder states follow exactly the closed-cycle equations
(:class:`~ptctrl.plant.engine.cylinder.closed_cycle.ClosedCycleModel`), advanced with the
actual crank speed (``ẋ = w·dx/dψ``, so V(θ) is that of the real crank), and the phase
switches are resets (``Equations.reset``) that reuse the closed cycle's switch states —
the same "phase by phase with switch angles known in advance" structure that was exact
and robust where smooth blending was stiff. The alternative, a cycle map (cylinder
pressure looked up from a table of closed cycles), would be faster but is a surrogate:
it cannot follow an arbitrary spark, Φ, EGR and speed history, which is what the
MPC checks of issue 8 need. The fast fixed-speed path for long runs, maps and benchmarks
is :mod:`ptctrl.plant.engine.cylinder.cycle_sim` (the same equations, cylinders
integrated separately).

**Per cycle** (two-zone assumptions of §4.1.1): at each cylinder's cycle start (intake
TDC, the ``intake`` mode's entry) the spark advance, Φ, the manifold's EGR fraction, the
crank speed (triggered-sampler semantics, eq. 5.1: the combustion model sees the speed of
its cycle start while the crank keeps accelerating) and the trapped gas
``m = η_v(w)·(V_d/4)·p_m/(R T_m)`` (speed density from the manifold state, notes' η_v)
are latched; the gas is drawn from the manifold during the intake stroke in proportion to
the displaced volume (``ṁ = m·V̇/V_d``, so mass is conserved exactly) and pushed into the
exhaust manifold the same way during the exhaust stroke at the blowdown temperature of
4.22 (corrected). The charge at IVC is at ``T_m + ΔT_intake``. Pressure in the open
strokes is the manifold's (pumping work).

**Crank** (§4.1.6): ``J_eff(θ)ẇ = τ_gas + τ_inertia − τ_friction + flange.tau`` with the
gas torque of every cylinder through the slider-crank kinematics, the reciprocating
inertia torque ``−½J_eff'(θ)w²`` (second-order excitation), piston friction 4.41–4.44
(corrected), joint damping and the Chen–Flynn rest of the friction with the cylinders'
peak pressures (tracked per cycle).

**Energy.** ``kinetic = ½J_eff(θ)w²``, ``supplied = τ_gas·w`` (indicated power of the gas
on the pistons), ``dissipated = τ_friction·w``, so ``d/dt(½J_eff w²) = supplied −
dissipated + w·flange.tau`` holds identically (the gas is a thermodynamic store outside
this mechanical balance; the cylinders' own energy balance is the closed cycle's).

Start: θ = 0 with cylinder 1 at intake TDC, 2 at EVO, 3 at IVC and 4 at firing TDC (its
first stroke is motored). Burned gas: ``"frozen"`` (4.16, default, fast) or
``"equilibrium"``; with ``emissions=True`` the NO and CO moles of each burned zone are
states (rates of the emissions package, with the equilibrium inside the right-hand side)
and the outputs ``no_rate``, ``co_rate`` give the engine-out molar flows.
"""

from __future__ import annotations

import math

import casadi as ca

from ptctrl.plant.component import (
    Component,
    Equations,
    Mode,
    Parameter,
    RealInput,
    RealOutput,
    Variable,
)
from ptctrl.plant.engine import gas
from ptctrl.plant.engine.cylinder import crank, geometry, thermo
from ptctrl.plant.engine.cylinder.closed_cycle import SCALES, ClosedCycleModel
from ptctrl.units import deg_to_rad, rpm_to_rad_s

__all__ = [
    "CYLINDERS",
    "PEAK_BAND",
    "PHASE_MODES",
    "START",
    "MultiCycleEngine",
    "cylinder_starts",
    "track_peak",
    "valve_step",
]

#: rad/s per rpm and rad per degree (as in :mod:`~ptctrl.plant.engine.mean_value`)
_RPM = rpm_to_rad_s(1.0)
_DEG = deg_to_rad(1.0)
_C1, _C2 = gas.eta_n_coefficients_si()[1:]
_P_S, _T_S, _ = SCALES
#: Values of each cylinder's mode variable ``cylN``, in cycle order.
PHASE_MODES = ("induction", "combustion", "expansion")
_CYL_STATES: tuple[str, ...] = ("p", "T_u", "T_b", "m_gas", "spark", "phi", "x_dil", "w_cycle")
_CYL_STATES += ("T_ivc", "theta0", "T_exh", "p_peak")
_CYL_UNITS = ("Pa", "K", "K", "kg", "rad", "1", "1", "rad/s", "K", "rad", "K", "Pa")


# -- stroke bookkeeping: valve events inside a mode, the peak-pressure tracker and the
# cylinders' start states (the parts of the engine that are not thermodynamics)
#: Cylinder numbers (firing order 1-2-4-3).
CYLINDERS = (1, 2, 3, 4)
#: Pressure band [Pa] over which the peak-pressure tracker lets go (:func:`track_peak`).
PEAK_BAND = 100.0
#: Mode and cycle angle ψ of each cylinder at θ = 0 (cylinder 4 at firing TDC, its
#: first stroke motored).
START = {
    1: ("induction", -2 * math.pi),
    2: ("expansion", math.pi),
    3: ("induction", -math.pi),
    4: ("expansion", 0.0),
}


def valve_step(angle: ca.SX, width: ca.SX | float) -> ca.SX:
    """Smooth 0 → 1 step of a valve event at ``angle = 0`` [rad] over ``width`` [rad].

    IVC and EVO sit at BDC inside a mode (they are not events). A jump of the pressure
    the crank sees (manifold → cylinder at IVC, cylinder → exhaust at EVO) inside a mode
    stalls CVODES's step control, so the valves switch over a fraction of a degree
    instead. At BDC dV/dθ = 0, so the blend changes the charge drawn from the manifold
    (or pushed into the exhaust) only to second order in its width: by about 2e-5 of the
    cycle's charge at the default 0.25°.
    """
    return 0.5 * (1.0 + ca.tanh(angle / width))


def track_peak(rates: dict, s: dict) -> None:
    """Track the cycle's peak pressure (for the Chen–Flynn friction) in ``rates``.

    ``ṗ_peak = max(ṗ, 0)·clip(1 + (p − p_peak)/Δ, 0, 1)`` with Δ = :data:`PEAK_BAND`: it
    follows a rising pressure and holds otherwise, like a switch on ``p ≥ p_peak``, but
    is continuous in the state. The switch made the right-hand side jump where p_peak
    meets p, so CVODES's Newton iteration on the burning cylinder failed (a drive-cycle
    run stalled there); the peak is now within Δ of the true one (1e-4 of a typical peak,
    far below what the friction law resolves).
    """
    follow = ca.fmin(ca.fmax(1.0 + (s["p"] - s["p_peak"]) / PEAK_BAND, 0.0), 1.0)
    rates["p_peak"] = ca.fmax(rates["p"], 0) * follow


def cylinder_starts(
    w: float, p_m: float, T_m: float, spark: float, phi: float
) -> dict[int, dict[str, float]]:
    """Start values of every cylinder at θ = 0 with the default geometry (module doc)."""
    B, S, L, CR = 0.085, 0.1, 0.17, 10.0
    V_d = float(geometry.displaced_volume(B, S))
    eta_v = float(gas.volumetric_efficiency(w, p_m, 1.05e5, CR))
    m_gas = eta_v * V_d * p_m / (gas.R_AIR * T_m)
    T_ivc = T_m + 35.0
    mix = thermo.GasMixture(phi)
    m = m_gas * (1 + phi / thermo.AFR_STOICH)
    out = {}
    for i in CYLINDERS:
        mode, psi = START[i]
        theta0 = -psi - 2 * math.pi
        V = float(geometry.volume(psi, B, S, L, CR))
        start = {
            "m_gas": m_gas,
            "spark": spark,
            "phi": phi,
            "w_cycle": w,
            "T_ivc": T_ivc,
            "theta0": theta0,
            "T_exh": 1000.0,
            "p_peak": 40e5,
            "T_u": T_ivc,
            "T_b": 1500.0,
            "p": p_m,
        }
        if mode == "induction":  # the state p = m R_u T_IVC / V of the intake stroke
            start["p"] = m * float(mix.R_u) * T_ivc / V
        elif psi == 0.0:  # cylinder 4: a motored first stroke from firing TDC
            T_c = T_ivc * CR**0.33
            start |= {"p": m * float(mix.R_b) * T_c / V, "T_b": T_c}
        else:  # cylinder 2: at EVO of a previous cycle
            start |= {"p": m * float(mix.R_b) * 1500.0 / V, "T_b": 1500.0}
        out[i] = start
    return out


def _p(unit: str, default: float, doc: str, **bounds: float | bool) -> Parameter:
    return Parameter(unit, default=default, doc=doc, **bounds)  # type: ignore[arg-type]


class MultiCycleEngine(Component):
    """Four-cylinder crank-angle SI engine (see the module docstring).

    Parameters
    ----------
    name
        Component name.
    burned_gas
        ``"frozen"`` (γ_b of 4.16) or ``"equilibrium"`` burned-gas properties.
    emissions
        Add NO and CO kinetic states to every cylinder.
    idle_control
        Idle-speed PI on the bypass area (as in the mean-value engine).
    w_start, p_m_start, T_m_start, p_exh_start, spark_start, phi_start
        Start values: crank speed [rad/s], manifold pressure [Pa] and temperature [K],
        exhaust pressure [Pa], and the spark [rad] and Φ latched for the first cycles.
    """

    # -- crank and geometry (Table 4.1, Table 3.4)
    J = _p("kg*m^2", 0.40, "crank and flywheel inertia (without the con-rod masses)", positive=True)
    bore = _p("m", 0.085, "bore B", positive=True)
    stroke = _p("m", 0.1, "stroke S", positive=True)
    rod = _p("m", 0.17, "connecting-rod length (Table 4.1)", positive=True)
    compression_ratio = _p("1", 10.0, "compression ratio", lower=1.01)
    m_rec = _p("kg", 0.58, "reciprocating mass per cylinder (piston group + 1/3 rod)", lower=0.0)
    m_rot = _p("kg", 0.37, "rotating mass per cylinder at the crank pin (2/3 rod)", lower=0.0)
    joint_damping = _p("N*m*s/rad", 0.005, "viscous damping of the crank joints", lower=0.0)
    # -- piston friction (4.41-4.44)
    oil_viscosity = _p("Pa*s", 0.008, "oil dynamic viscosity (SAE 30 near 100 °C)", lower=0.0)
    skirt_length = _p("m", 0.025, "piston skirt length", lower=0.0)
    skirt_clearance = _p("m", 25e-6, "skirt-liner clearance", positive=True)
    ring_length = _p("m", 0.002, "ring-pack contact length", lower=0.0)
    film_a1 = _p("m", 1.5e-6, "oil film at the dead centres, A1 of 4.43", positive=True)
    film_a2 = _p("m", 3.0e-6, "oil film increase at mid stroke, A2 of 4.43", lower=0.0)
    # -- rest of the friction, Chen-Flynn FMEP = A + B p_max + C Sp + D Sp^2
    fmep_a = _p("Pa", 0.35e5, "Chen-Flynn constant A", lower=0.0)
    fmep_b = _p("1", 0.005, "Chen-Flynn peak-pressure factor B", lower=0.0)
    fmep_c = _p("Pa*s/m", 1.0e3, "Chen-Flynn mean-piston-speed factor C", lower=0.0)
    fmep_d = _p("Pa*s^2/m^2", 100.0, "Chen-Flynn quadratic factor D", lower=0.0)
    w_friction_reg = _p("rad/s", 2.0, "speed over which mean friction fades out", positive=True)
    # -- cylinder
    T_wall = _p("K", 473.0, "cylinder wall temperature", positive=True)
    hohenberg_c = _p("1", 130.0, "Hohenberg constant", positive=True)
    hohenberg_offset = _p("m/s", 1.4, "Hohenberg mean-piston-speed offset", lower=0.0)
    dT_intake = _p("K", 35.0, "charge heating from manifold to IVC (T_IVC - T_m)", lower=0.0)
    LHV = _p("J/kg", thermo.LHV_ISOOCTANE, "lower heating value", positive=True)
    wiebe_a = _p("1", 5.0, "Wiebe efficiency factor a", positive=True)
    wiebe_m = _p("1", 2.0, "Wiebe form factor m", lower=-0.99)
    wiebe_duration = _p("rad", 60 * _DEG, "Wiebe burn duration", positive=True)
    wiebe_delay = _p("rad", 0.0, "ignition delay from spark to start of combustion", lower=0.0)
    p_crankcase = _p("Pa", 1.0e5, "pressure under the pistons (4.45)", positive=True)
    valve_event_width = _p(
        "rad", 0.25 * _DEG, "angle over which IVC and EVO switch (at BDC)", positive=True
    )
    # MBT of the closed cycle (max gross work, frozen gas, Wiebe 5/2/60°), fitted over
    # 1000-5000 rpm and p_m 0.35-0.95 bar (error < 0.7°): almost constant, as a burn fixed in
    # crank degrees has no speed or load trend
    spark_mbt_0 = _p("rad", 24.4 * _DEG, "MBT advance at zero speed, WOT (calibrated)")
    spark_mbt_w = _p("s", 0.61 * _DEG / (1000 * _RPM), "MBT advance per crank speed")
    spark_mbt_load = _p("rad", -1.66 * _DEG, "MBT advance added at zero manifold pressure")
    spark_mbt_egr = _p("rad", 0.0, "MBT advance per unit EGR fraction (none: fixed burn)")
    # -- manifolds, throttle, EGR (as MeanValueEngine)
    p_amb = _p("Pa", 1.0e5, "ambient pressure", positive=True)
    T_amb = _p("K", 293.0, "ambient temperature", positive=True)
    R_gas = _p("J/(kg*K)", gas.R_AIR, "gas constant of the manifold gas", positive=True)
    gamma = _p("1", gas.GAMMA_AIR, "ratio of specific heats of the manifold gas", lower=1.01)
    throttle_bore = _p("m", 0.06, "throttle bore D", positive=True)
    throttle_pin = _p("m", 0.01, "throttle pin diameter d", positive=True)
    throttle_angle_closed = _p("rad", 7 * _DEG, "closed plate angle", lower=0.0, upper=1.2)
    throttle_cd = _p("1", 0.82, "throttle discharge coefficient", positive=True, upper=1.0)
    throttle_leak_area = _p("m^2", 4e-6, "leak area of the closed plate", positive=True)
    pi_lin = _p("1", gas.PI_LIN, "orifice linearisation ratio", lower=0.6, upper=0.999)
    V_intake = _p("m^3", 2.5e-3, "intake manifold volume", positive=True)
    V_exhaust = _p("m^3", 3.0e-3, "exhaust manifold volume", positive=True)
    exhaust_cd = _p("1", 0.8, "exhaust discharge coefficient", positive=True)
    exhaust_area = _p("m^2", 1.2e-3, "exhaust outlet area", positive=True)
    exhaust_dp_reg = _p("Pa", 500.0, "tail-pipe linearisation pressure", positive=True)
    egr_cd = _p("1", 0.8, "EGR valve discharge coefficient", positive=True)
    egr_cooler_effectiveness = _p("1", 0.8, "EGR cooler effectiveness", lower=0.0, upper=1.0)
    T_coolant = _p("K", 363.0, "EGR cooler coolant temperature", positive=True)
    eta_v_c0 = _p("1", gas.ETA_N_RPM[0], "eta_n constant (notes: 0.72)")
    eta_v_c1 = _p("s/rad", _C1, "eta_n linear coefficient")
    eta_v_c2 = _p("s^2/rad^2", _C2, "eta_n quadratic coefficient")
    bypass_area = _p("m^2", 8e-6, "idle bypass area (nominal)", lower=0.0)
    bypass_area_max = _p("m^2", 25e-6, "fully open idle bypass area", positive=True)
    w_idle = _p("rad/s", 750 * _RPM, "idle speed target", positive=True)
    idle_kp = _p("1", 3.0, "idle controller gain", lower=0.0)
    idle_ki = _p("1/s", 6.0, "idle controller integral gain", positive=True)
    idle_tracking_time = _p("s", 0.3, "idle anti-windup tracking time", positive=True)

    # ports that __init__ adds in loops (setattr), declared for the type checker
    throttle: RealInput
    spark_advance: RealInput
    phi: RealInput
    fuel_rate: RealOutput
    air_rate: RealOutput
    torque_indicated: RealOutput
    torque_brake: RealOutput
    spark_mbt: RealOutput
    exhaust_temperature: RealOutput

    def __init__(
        self,
        name: str,
        *,
        burned_gas: str = "frozen",
        emissions: bool = False,
        idle_control: bool = True,
        w_start: float = 3000 * _RPM,
        p_m_start: float = 0.95e5,
        T_m_start: float = 300.0,
        p_exh_start: float = 1.05e5,
        spark_start: float = 25 * _DEG,
        phi_start: float = 1.0,
    ) -> None:
        super().__init__(name)
        self.model = ClosedCycleModel("wiebe", burned_gas=burned_gas)  # equations only
        self.emissions, self.idle_control = bool(emissions), bool(idle_control)
        for i in CYLINDERS:
            self.add_mode(Mode(f"cyl{i}", PHASE_MODES, START[i][0]))
        self.flange = self.add_flange("flange")
        for name_, unit in (("throttle", "1"), ("spark_advance", "rad"), ("phi", "1")):
            setattr(self, name_, self.add_input(name_, unit))
        self.egr_area = self.add_input("egr_area", "m^2")
        for name_, unit in (
            ("fuel_rate", "kg/s"),
            ("air_rate", "kg/s"),
            ("torque_indicated", "N*m"),
            ("torque_brake", "N*m"),
            ("spark_mbt", "rad"),
            ("exhaust_temperature", "K"),
        ):
            setattr(self, name_, self.add_output(name_, unit))
        if self.emissions:
            self.no_rate = self.add_output("no_rate", "mol/s")
            self.co_rate = self.add_output("co_rate", "mol/s")
        self.w = self.add_state("w", "rad/s", start=w_start, motion=True, doc="crank speed")
        self.theta = self.add_state("theta", "rad", doc="crank angle (cylinder 1 intake TDC = 0)")
        self.p_m = self.add_state("p_m", "Pa", start=p_m_start, doc="intake manifold pressure")
        self.T_m = self.add_state("T_m", "K", start=T_m_start, doc="intake manifold temperature")
        self.x_egr = self.add_state("x_egr", "1", doc="EGR mass fraction in the manifold")
        self.p_exh = self.add_state("p_exh", "Pa", start=p_exh_start, doc="exhaust pressure")
        if idle_control:
            self.idle_integral = self.add_state("idle_integral", "s", doc="idle PI integral")
        starts = cylinder_starts(w_start, p_m_start, T_m_start, spark_start, phi_start)
        units = dict(zip(_CYL_STATES, _CYL_UNITS, strict=True))
        self.cyl: dict[int, dict[str, Variable]] = {}
        for i in CYLINDERS:
            names = _CYL_STATES + (("n_no", "n_co") if self.emissions else ())
            self.cyl[i] = {
                s: self.add_state(f"cyl{i}_{s}", units.get(s, "mol"), start=starts[i].get(s, 0.0))
                for s in names
            }
            self.cyl[i]["pressure"] = self.add_algebraic(f"cyl{i}_pressure", "Pa")
            self.cyl[i]["stroke"] = self.add_algebraic(f"cyl{i}_stroke", "1")
            self.cyl[i]["mass"] = self.add_algebraic(f"cyl{i}_mass", "kg")
        for name_, unit in (
            ("mdot_throttle", "kg/s"),
            ("mdot_egr", "kg/s"),
            ("mdot_exhaust", "kg/s"),
            ("mdot_cylinders", "kg/s"),
            ("torque_friction", "N*m"),
            ("torque_inertia", "N*m"),
            ("bypass_area", "m^2"),
        ):
            setattr(self, f"_{name_}", self.add_algebraic(name_, unit))

    # ------------------------------------------------------------------------------------
    def _q(self, i: int) -> dict:
        """Closed-cycle parameters by name for cylinder ``i`` (latched values)."""
        c = {k: v.sym for k, v in self.cyl[i].items() if hasattr(v, "sym")}
        f_fuel = c["phi"] * (1 - c["x_dil"]) / thermo.AFR_STOICH  # fuel per trapped gas
        return {
            "bore": self.bore,
            "stroke": self.stroke,
            "rod": self.rod,
            "compression_ratio": self.compression_ratio,
            "w": self.w.sym,
            "w_sp": c["w_cycle"],
            "m": c["m_gas"] * (1 + f_fuel),
            "f_fuel": f_fuel,
            "theta_spark": -c["spark"],
            "phi": c["phi"],
            "x_dil": c["x_dil"] / (1 + f_fuel),
            "T_ivc": c["T_ivc"],
            "T_wall": self.T_wall,
            "p_exhaust": self.p_exh.sym,
            "p_crankcase": self.p_crankcase,
            "hohenberg_c": self.hohenberg_c,
            "hohenberg_offset": self.hohenberg_offset,
            "lhv": self.LHV,
            "eps_start": 1e-5,
            "eps_end": 1e-5,
            "wiebe_a": self.wiebe_a,
            "wiebe_m": self.wiebe_m,
            "wiebe_duration": self.wiebe_duration,
            "wiebe_delay": self.wiebe_delay,
        }

    def _cylinder(self, eq: Equations, i: int, V_d: ca.SX) -> dict[str, ca.SX]:
        """Equations, guards and resets of cylinder ``i`` in its current mode."""
        mode = eq.modes[f"cyl{i}"]
        st = {k: v for k, v in self.cyl[i].items() if hasattr(v, "sym") and v.kind == "state"}
        s = {k: v.sym for k, v in st.items()}
        q = self._q(i)
        w, var = self.w.sym, f"cyl{i}"
        psi = self.theta.sym - s["theta0"] - 2 * math.pi
        dV = geometry.volume_derivative(psi, self.bore, self.stroke, self.rod)
        V = geometry.volume(psi, self.bore, self.stroke, self.rod, self.compression_ratio)
        rates = {k: 0.0 for k in s}
        out = {"p": s["p"], "m_in": 0.0, "m_out": 0.0, "n_no_out": 0.0, "n_co_out": 0.0}
        # in-cylinder charge (Fig. 4.28): filled and emptied in proportion to the displacement
        V_c = geometry.clearance_volume(self.bore, self.stroke, self.compression_ratio)
        share = (V - V_c) / geometry.displaced_volume(self.bore, self.stroke)
        open_stroke = (psi < -math.pi) if mode == "induction" else (psi >= math.pi)
        mass = ca.if_else(open_stroke, q["m"] * share, q["m"]) if mode != "combustion" else q["m"]
        mixture = thermo.GasMixture(q["phi"], q["x_dil"], q["lhv"])
        theta_c0, theta_c1 = self.model.switch_angles(q)
        V_evo = geometry.volume(math.pi, self.bore, self.stroke, self.rod, self.compression_ratio)
        T_burned = self._burned_temperature(s, q, V_evo, mixture)  # the state frozen at EVO
        if mode == "induction":
            # intake stroke (ψ < −π): manifold pressure, the gas drawn in ∝ displacement;
            # the state p follows m R_u T_IVC/V so that it starts the compression at IVC
            comp = self._rates(0, s, q, psi, w)
            # 1 before IVC (BDC), 0 after
            intake = 1.0 - valve_step(psi + math.pi, self.valve_event_width)
            R_u = mixture.R_u
            shadow = -q["m"] * R_u * s["T_ivc"] * dV * w / V**2
            rates["p"] = intake * shadow + (1.0 - intake) * comp["p"]
            out["p"] = intake * self.p_m.sym + (1.0 - intake) * s["p"]
            out["m_in"] = intake * s["m_gas"] * dV * w / V_d
            self._cycle_start(eq, i, st, s, q, V, T_burned)
            eq.guard(theta_c0 - psi, var, "combustion")
        elif mode == "combustion":
            rates |= self._rates(1, s, q, psi, w)
            track_peak(rates, s)
            x2 = self.model.start_of_combustion(q, psi, ca.vertcat(s["p"] / _P_S, 0, 0))
            for key, k in (("p", 0), ("T_u", 1), ("T_b", 2), ("p_peak", 0)):
                eq.reset(var, st[key], x2[k] * (_T_S if key[0] == "T" else _P_S))
            if self.emissions:
                eq.reset(var, st["n_no"], 0.0)
                eq.reset(var, st["n_co"], 0.0)
            eq.guard(theta_c1 - psi, var, "expansion")
        else:
            # expansion to EVO at BDC (ψ = π), then the exhaust stroke with the state frozen
            # at EVO: exhaust pressure, the charge pushed out ∝ displacement at the blowdown
            # temperature of 4.22 (corrected exponent)
            exp_rates = self._rates(2, s, q, psi, w)
            track_peak(exp_rates, s)
            # 0 before EVO (BDC), 1 after
            open_ = valve_step(psi - math.pi, self.valve_event_width)
            for key, value in exp_rates.items():
                rates[key] = (1.0 - open_) * value
            share = -open_ * dV * w / V_d
            out["p"] = open_ * self.p_exh.sym + (1.0 - open_) * s["p"]
            out["m_out"] = q["m"] * share
            if self.emissions:
                out["n_no_out"], out["n_co_out"] = s["n_no"] * share, s["n_co"] * share
            xc = ca.vertcat(s["p"] / _P_S, s["T_u"] / _T_S, s["T_b"] / _T_S, 0, 0)
            x3 = self.model.end_of_combustion(q, psi, xc)
            eq.reset(var, st["p"], x3[0] * _P_S)
            if self.model.burned_gas == "equilibrium":
                eq.reset(var, st["T_b"], x3[1] * _T_S)
            eq.guard(2 * math.pi - psi, var, "induction")
        for key, state in st.items():
            eq.add(eq.der(state) - rates[key])
        eq.add(self.cyl[i]["pressure"].sym - out["p"])
        eq.add(self.cyl[i]["stroke"].sym - ca.floor((psi + 2 * math.pi) / math.pi))
        eq.add(self.cyl[i]["mass"].sym - mass)
        out |= {"psi": psi, "dV": dV, "f_fuel": q["f_fuel"], "x_d": s["x_dil"], "m_gas": s["m_gas"]}
        return out

    def _rates(self, k: int, s: dict, q: dict, psi: ca.SX, w: ca.SX) -> dict[str, ca.SX]:
        """Time derivatives of the thermodynamic states in closed phase ``k`` (and NO/CO)."""
        res = self.model.phase_rates(k, q, psi, self._scaled(k, s))
        d = w * res["rates"]
        out = {"p": d[0] * _P_S}
        if k == 1:
            out["T_u"], out["T_b"] = d[1] * _T_S, d[2] * _T_S
        elif k == 2 and self.model.burned_gas == "equilibrium":
            out["T_b"] = d[1] * _T_S
        if k >= 1 and self.emissions:
            self._kinetics(k, s, q, res, out)
        return out

    def _scaled(self, k: int, s: dict) -> ca.SX:
        """The closed-cycle model's scaled state of phase ``k`` (energy states zero)."""
        if k == 0:
            return ca.vertcat(s["p"] / _P_S, 0, 0)
        if k == 1:
            return ca.vertcat(s["p"] / _P_S, s["T_u"] / _T_S, s["T_b"] / _T_S, 0, 0)
        if self.model.burned_gas == "equilibrium":
            return ca.vertcat(s["p"] / _P_S, s["T_b"] / _T_S, 0, 0)
        return ca.vertcat(s["p"] / _P_S, 0, 0)

    def _burned_temperature(self, s: dict, q: dict, V: ca.SX, mixture: thermo.GasMixture):
        if self.model.burned_gas == "frozen":
            return s["p"] * V / (q["m"] * mixture.R_b)
        return s["T_b"]

    def _blowdown(self, s: dict, T_b: ca.SX, mixture: thermo.GasMixture) -> ca.SX:
        """Exhaust temperature after the blowdown from (p, T_b) to p_exh, eq. 4.22."""
        g = mixture.gamma_b(T_b)
        return T_b * (self.p_exh.sym / s["p"]) ** ((g - 1) / g)

    def _cycle_start(self, eq, i, st, s, q, V, T_burned) -> None:
        """Resets at intake TDC: latch the inputs, the speed and the trapped gas (eq. 5.1)."""
        var, w = f"cyl{i}", self.w.sym
        eta_v = gas.volumetric_efficiency(
            w,
            self.p_m.sym,
            self.p_exh.sym,
            self.compression_ratio,
            self.gamma,
            (self.eta_v_c0, self.eta_v_c1, self.eta_v_c2),
        )
        V_d = geometry.displaced_volume(self.bore, self.stroke)
        m_gas = eta_v * V_d * self.p_m.sym / (self.R_gas * self.T_m.sym)
        phi, x_d, T_ivc = self.phi.sym, self.x_egr.sym, self.T_m.sym + self.dT_intake
        m = m_gas * (1 + phi * (1 - x_d) / thermo.AFR_STOICH)
        mix_new = thermo.GasMixture(phi, x_d * m_gas / m, self.LHV)
        old = thermo.GasMixture(q["phi"], q["x_dil"], q["lhv"])
        for key, value in (
            ("theta0", s["theta0"] + 4 * math.pi),
            ("spark", self.spark_advance.sym),
            ("phi", phi),
            ("x_dil", x_d),
            ("w_cycle", w),
            ("m_gas", m_gas),
            ("T_ivc", T_ivc),
            ("p", m * mix_new.R_u * T_ivc / V),
            ("T_u", T_ivc),
            ("T_exh", self._blowdown(s, T_burned, old)),
        ):
            eq.reset(var, st[key], value)

    def _kinetics(self, k, s, q, res, out) -> None:
        from ptctrl.plant.engine.emissions.kinetics import emission_rates

        T_b, p = res["signals"]["T_b"], s["p"]
        v_b = res["c"]["burned"].properties(T_b, p)[3]
        V_b = res["signals"]["m_b"] * v_b if k == 1 else res["c"]["V"]
        out["n_no"], out["n_co"] = emission_rates(T_b, p, V_b, q["phi"], s["n_no"], s["n_co"])

    def _bypass(self, eq: Equations, w: ca.SX) -> ca.SX:
        """Idle bypass area; with idle control the PI integrator (as MeanValueEngine)."""
        if not self.idle_control:
            return self.bypass_area
        integral = self.idle_integral.sym
        area, rate = gas.idle_bypass(
            w,
            integral,
            nominal_area=self.bypass_area,
            max_area=self.bypass_area_max,
            w_idle=self.w_idle,
            kp=self.idle_kp,
            ki=self.idle_ki,
            tracking_time=self.idle_tracking_time,
        )
        eq.add(eq.der(integral) - rate)
        return area

    def equations(self, eq: Equations) -> None:
        w, p_m, T_m, x, p_x = (v.sym for v in (self.w, self.p_m, self.T_m, self.x_egr, self.p_exh))
        R, gam, pil = self.R_gas, self.gamma, self.pi_lin
        V_d = geometry.displaced_volume(self.bore, self.stroke)  # one cylinder
        cyl = {i: self._cylinder(eq, i, V_d) for i in CYLINDERS}
        psis = [cyl[i]["psi"] for i in CYLINDERS]

        # crank (§4.1.6): gas, inertia and friction torques
        tau_gas = sum(((cyl[i]["p"] - self.p_crankcase) * cyl[i]["dV"] for i in CYLINDERS), 0.0)
        tau_inertia = crank.inertia_torque(self.m_rec, psis, w, self.stroke, self.rod)
        film = {
            "mu": self.oil_viscosity,
            "skirt_length": self.skirt_length,
            "skirt_clearance": self.skirt_clearance,
            "ring_length": self.ring_length,
            "film_a1": self.film_a1,
            "film_a2": self.film_a2,
        }
        tau_piston = sum(
            (
                crank.piston_friction_torque(t, w, self.bore, self.stroke, self.rod, **film)
                for t in psis
            ),
            0.0,
        )
        p_max = sum((self.cyl[i]["p_peak"].sym for i in CYLINDERS), 0.0) / len(CYLINDERS)
        fmep = crank.chen_flynn_fmep(
            p_max,
            gas.mean_piston_speed(self.stroke, w),
            self.fmep_a,
            self.fmep_b,
            self.fmep_c,
            self.fmep_d,
        )
        fade = ca.tanh(w / self.w_friction_reg)
        tau_f = tau_piston + self.joint_damping * w + fmep * 4 * V_d / (4 * math.pi) * fade
        J_eff = crank.effective_inertia(self.J, self.m_rot, self.m_rec, psis, self.stroke, self.rod)
        eq.rigid(self.flange.w, w)
        eq.add(J_eff * eq.der(w) - (tau_gas + tau_inertia - tau_f) - self.flange.tau)
        eq.add(eq.der(self.theta.sym) - w)

        # throttle (4.23, 4.24 corrected) and EGR (4.33 compressible), as the MVEM
        a_bp = self._bypass(eq, w)
        mdot_th, s_th = gas.throttle_flow(
            self.throttle.sym,
            a_bp,
            p_m,
            T_m,
            psi_closed=self.throttle_angle_closed,
            D=self.throttle_bore,
            d=self.throttle_pin,
            leak_area=self.throttle_leak_area,
            cd=self.throttle_cd,
            p_amb=self.p_amb,
            T_amb=self.T_amb,
            gamma=gam,
            R=R,
            pi_lin=pil,
        )
        T_exh = sum((self.cyl[i]["T_exh"].sym for i in CYLINDERS), 0.0) / len(CYLINDERS)
        mdot_egr = gas.orifice_flow(
            self.egr_cd * self.egr_area.sym, p_x, T_exh, p_m, T_m, gam, R, pil
        )
        s_egr = gas.upstream_weight(p_x, p_m, pil)
        T_egr = T_exh - self.egr_cooler_effectiveness * (T_exh - self.T_coolant)
        mdot_exh = gas.restriction_flow(
            self.exhaust_cd * self.exhaust_area,
            p_x,
            T_exh,
            self.p_amb,
            self.T_amb,
            R,
            self.exhaust_dp_reg,
        )

        # cylinders draw from the intake manifold and fill the exhaust manifold
        m_in = sum((cyl[i]["m_in"] for i in CYLINDERS), 0.0)
        m_out = sum((cyl[i]["m_out"] for i in CYLINDERS), 0.0)
        fuel = sum((cyl[i]["m_in"] * cyl[i]["f_fuel"] for i in CYLINDERS), 0.0)
        air = sum((cyl[i]["m_in"] * (1 - cyl[i]["x_d"]) for i in CYLINDERS), 0.0)
        dp_m, dT_m = gas.manifold_derivatives(
            p_m,
            T_m,
            self.V_intake,
            [
                (mdot_th, s_th * self.T_amb + (1 - s_th) * T_m),
                (mdot_egr, s_egr * T_egr + (1 - s_egr) * T_m),
            ],
            m_in,
            gam,
            R,
        )
        m_m = p_m * self.V_intake / (R * T_m)
        dx = (mdot_egr * s_egr * (1 - x) - mdot_th * s_th * x) / m_m
        dp_x = R * T_exh / self.V_exhaust * (m_out - mdot_exh - mdot_egr)  # 4.31
        d = eq.der
        eq.add(d(p_m) - dp_m, d(T_m) - dT_m, d(x) - dx, d(p_x) - dp_x)

        spark_mbt = gas.mbt_spark_advance(
            w,
            p_m,
            x,
            self.p_amb,
            self.spark_mbt_0,
            self.spark_mbt_w,
            self.spark_mbt_load,
            self.spark_mbt_egr,
        )
        tau_b = tau_gas + tau_inertia - tau_f
        for port, value in (
            (self.fuel_rate, fuel),
            (self.air_rate, air),
            (self.torque_indicated, tau_gas),
            (self.torque_brake, tau_b),
            (self.spark_mbt, spark_mbt),
            (self.exhaust_temperature, T_exh),
        ):
            eq.output(port, value)
        if self.emissions:
            eq.output(self.no_rate, sum((cyl[i]["n_no_out"] for i in CYLINDERS), 0.0))
            eq.output(self.co_rate, sum((cyl[i]["n_co_out"] for i in CYLINDERS), 0.0))
        for name_, value in (
            ("mdot_throttle", mdot_th),
            ("mdot_egr", mdot_egr),
            ("mdot_exhaust", mdot_exh),
            ("mdot_cylinders", m_in),
            ("torque_friction", tau_f),
            ("torque_inertia", tau_inertia),
            ("bypass_area", a_bp),
        ):
            eq.add(getattr(self, f"_{name_}").sym - value)
        eq.energy(kinetic=0.5 * J_eff * w**2, supplied=tau_gas * w, dissipated=tau_f * w)
