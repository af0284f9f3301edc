"""Mean-value spark-ignition engine as an acausal component (thesis §4.1.2–4.1.3, §4.1.5).

The engine is a crankshaft flange driven by a cycle-averaged torque, fed by an intake
manifold (filling and emptying), speed-density cylinder flow, an exhaust manifold and an
EGR valve. Equation numbers are the thesis's (Chapter 4); "notes" is
``engine-model-notes.md``, whose corrected forms are used where the thesis is wrong. The
gas-exchange relations live in :mod:`ptctrl.plant.engine.gas` so that the crank-angle
engine can reuse them.

Everything is smooth (at least C¹ in states and inputs): no mode switches, saturations by
softplus, direction changes of flows blended, so the plant can be trimmed, linearized and
used in MPC.
"""

from __future__ import annotations

import math

import casadi as ca

from ptctrl.plant.component import Component, Equations, Parameter
from ptctrl.plant.engine import gas
from ptctrl.units import deg_to_rad, rpm_to_rad_s

__all__ = ["MeanValueEngine"]

#: rad/s per rpm and rad per degree; the defaults are ``n * _RPM``, i.e. n·(π/30), as
#: calibrated (``rpm_to_rad_s(n)`` = n·π/30 differs in the last bit for some n, e.g. 6400)
_RPM = rpm_to_rad_s(1.0)
_DEG = deg_to_rad(1.0)
_C1, _C2 = gas.eta_n_coefficients_si()[1:]


def _p(unit: str, default: float, doc: str, **bounds: float | bool) -> Parameter:
    return Parameter(unit, default=default, doc=doc, **bounds)  # type: ignore[arg-type]


class MeanValueEngine(Component):
    """Mean-value SI engine with intake and exhaust manifolds, EGR and idle-speed control.

    **Port.** ``flange``: the crankshaft output (connect it like any shaft, e.g. to a
    torque-converter pump). The crank and flywheel inertia ``J`` is rigidly linked to it:
    ``J ẇ = τ_brake + flange.tau``.

    **Inputs.**

    ``throttle`` [1]
        0 = closed plate (``ψ₀ = throttle_angle_closed``, 7°), 1 = wide open (90°), the
        plate angle linear in between. Not clamped: keeping it in [0, 1] is the user's
        (controller's) job. Above 1 the area stays at its open value; below 0 it falls
        smoothly towards half the leak area (see :func:`~ptctrl.plant.engine.gas.throttle_area`).
    ``spark_advance`` [rad]
        Spark advance before TDC. The output ``spark_mbt`` gives the MBT advance.
    ``phi`` [1]
        Fuel/air equivalence ratio Φ (> 0; the efficiency model is meant for 0.7…1.4).
    ``egr_area`` [m²]
        Open area of the EGR valve (≥ 0; not clamped).

    **States.** ``w`` [rad/s] crank speed (motion state); ``p_m`` [Pa], ``T_m`` [K]
    intake-manifold pressure and temperature (4.26, 4.27); ``x_egr`` [1] mass fraction of
    recirculated exhaust in the intake manifold (needed for the fresh-air share of the
    cylinder flow and the dilution effect; not in the thesis, whose 4.26–4.27 mix EGR into
    one gas); ``p_exh`` [Pa] exhaust-manifold pressure (4.31); with ``idle_control``:
    ``idle_integral`` [s] the idle controller's integrator.

    **Outputs.** ``fuel_rate`` [kg/s], ``air_rate`` [kg/s] (fresh air into the
    cylinders), ``torque_indicated`` [N·m] (gross), ``torque_brake`` [N·m] (indicated −
    pumping − friction, the torque on the crank), ``spark_mbt`` [rad], ``exhaust_temperature``
    [K]. Further signals (algebraic variables): ``mdot_throttle``, ``mdot_egr``,
    ``mdot_exhaust`` [kg/s], ``torque_pumping``, ``torque_friction`` [N·m],
    ``bypass_area`` [m²].

    **Model.**

    - Throttle: area 4.23 (corrected, :func:`~ptctrl.plant.engine.gas.throttle_area`) plus
      the leak and idle-bypass areas; compressible flow 4.24 (corrected, smooth near
      Π = 1, both directions) from ambient ``p_amb``, ``T_amb``.
    - Cylinder flow, speed density 4.28 with the total displacement
      ``V_d = N_cyl·πB²S/4`` and ``n/120 = w/(4π)`` (the printed ``S·π·B²·n`` is that only
      for four cylinders), volumetric efficiency of the notes
      ``η_v = η_n(n)·[r_c − (p_exh/p_m)^(1/γ)]/(r_c − 1)`` (bracket floored smoothly at 0
      for deep overrun, :func:`~ptctrl.plant.engine.gas.volumetric_efficiency`). The gas per cycle
      ``m_cyc = η_v V_d p_m/(R T_m)`` (all cylinders, per 720°) is computed first and
      ``ṁ_cyl = m_cyc·w/(4π)``, so nothing divides by ``w``.
    - Fuel ``ṁ_f = c_fuel·Φ·ṁ_air/AFR_s`` with ``AFR_s = 15.03`` (notes; the thesis's 4.29
      has 14.6 and divides by Φ), ``ṁ_air = (1 − x_egr)·ṁ_cyl``. ``c_fuel`` is the product
      of two smooth fuel cuts: the rev limiter ``½(1 − tanh((w − w_limit)/dw_limit))`` and
      the cranking threshold ``½(1 + tanh((w − w_fuel_on)/dw_fuel_on))`` (no injection
      below cranking speed, so a stopped engine stays stopped). With the defaults their
      product differs from 1 by < 2e-8 between 700 and 5500 rpm and by < 1e-12 between
      900 and 5000 rpm, where ``fuel_rate = Φ·air_rate/15.03``.
    - Indicated torque from fuel per cycle: ``W_i = η_i·m_f,cyc·LHV`` per 720°, so
      ``τ_i = η_i·m_f,cyc·LHV/(4π)`` (finite at ``w → 0``), with
      ``η_i = η_max·f_n·f_σ·f_Φ·f_egr``:
      ``f_n = 1 − c_n(1 − w/w_best)²`` (heat loss per cycle falls with speed);
      ``f_σ = 1 − c_σ(σ − σ_MBT)²`` (Eriksson & Nielsen 2014, §7.9; Guzzella & Onder
      2010, §2.3), with a calibrated linear MBT law
      ``σ_MBT = σ₀ + k_w·w + k_p(1 − p_m/p_amb) + k_egr·x_egr``;
      ``f_Φ = [1 − c_Φ(Φ − Φ_best)²]/[1 − c_Φ(1 − Φ_best)²]`` (1 at Φ = 1): fuel
      conversion efficiency best slightly lean (Φ_best ≈ 0.9) and torque ``∝ Φ·f_Φ`` best
      slightly rich (Φ ≈ 1.1, Heywood 1988 §5.5, Fig. 5-9); ``f_egr = 1 − c_egr·x_egr²``.
      ``f_σ`` and ``f_Φ`` are floored at 0 by a softplus.
    - Pumping ``τ_p = (p_exh − p_m)·V_d/(4π)``; friction of Chen–Flynn type
      ``FMEP = f₀ + f_load·p_m/p_amb + f₁·S̄_p + f₂·S̄_p²`` (the load term stands in for
      the peak-pressure term), ``τ_f = FMEP·V_d/(4π)``; both are multiplied by
      ``tanh(w/w_friction_reg)`` so they vanish at standstill and never drive the crank
      backwards.
    - Exhaust temperature from the energy balance of the charge: the released fuel energy
      ``η_comb·m_f·LHV`` (``η_comb = min(1, 1/Φ)``, smooth: a rich mixture leaves
      chemical energy unburned) minus the indicated work and the wall/coolant heat
      ``q_wall·η_comb·m_f·LHV`` heats the cylinder gas:
      ``T_exh = T_m + (η_comb(1 − q_wall) − η_i)·LHV·m_f/((m_cyc + m_f)·c_p,exh)``.
    - Intake manifold 4.26/4.27 with the throttle and EGR inflows (temperatures blended
      to the manifold's own when a flow reverses); ``x_egr`` from the species balance
      ``m_m ẋ = ṁ_egr·σ_egr·(1 − x) − ṁ_th·σ_th·x``. EGR gas enters at
      ``T_exh − ε_cooler(T_exh − T_coolant)``. One ideal gas (``R``, ``γ``) throughout.
    - Exhaust manifold 4.31 ``ṗ_exh = R T_exh/V_exh·(ṁ_cyl + ṁ_f − ṁ_exh − ṁ_egr)``; tail
      pipe 4.32 (regularised near Δp = 0); EGR valve 4.33 in compressible form (notes).
    - Idle control (``idle_control=True``, default): a PI law on speed sets the bypass
      area ``A_bp = A_bp,max·sat(v)``, ``v = A_bp,nom/A_bp,max + k_p e + k_i I``,
      ``e = (w_idle − w)/w_idle``, ``sat`` a softplus clamp to [0, 1], and
      ``İ = e + (sat(v) − v)/(k_i T_t)`` (back-calculation anti-windup with tracking time
      ``T_t``): the integrator does not wind up while the engine runs above idle. With
      ``idle_control=False`` the bypass is fixed at ``bypass_area``.

    **Energy.** ``kinetic = ½Jw²``; ``supplied = ṁ_f·LHV`` (fuel chemical power);
    ``dissipated = ṁ_f·LHV − τ_brake·w`` (exhaust enthalpy, coolant heat, pumping and
    friction — everything that does not reach the crank), so that
    ``d/dt(½Jw²) = supplied − dissipated + w·flange.tau`` holds identically. The gas in the
    manifolds is a *thermodynamic* store and is deliberately kept out of this mechanical
    balance: all fuel power that does not reach the crank counts as ``dissipated``,
    whatever the gas does with it on the way (so ``dissipated`` is not the heat flow of a
    thermodynamic balance of the manifolds).

    Parameters
    ----------
    name
        Component name.
    idle_control
        Include the idle-speed controller (state ``idle_integral``).
    w_start, p_m_start, T_m_start, p_exh_start, x_egr_start
        Start values of the states (default: a warm engine at idle).
    """

    # -- mechanics and geometry (Table 3.4, Table 4.1)
    J = _p("kg*m^2", 0.42, "crank and flywheel inertia (Table 3.4)", positive=True)
    bore = _p("m", 0.085, "cylinder bore B (Table 4.1)", positive=True)
    stroke = _p("m", 0.1, "stroke S (Table 4.1)", positive=True)
    n_cyl = _p("1", 4.0, "number of cylinders", positive=True)
    compression_ratio = _p("1", 10.0, "compression ratio r_c (Table 4.1)", lower=1.01)
    # -- ambient and gas
    p_amb = _p("Pa", 1.0e5, "ambient pressure P0 (Table 4.1)", positive=True)
    T_amb = _p("K", 293.0, "ambient temperature T0 (Table 4.1)", positive=True)
    R_gas = _p("J/(kg*K)", gas.R_AIR, "specific gas constant", positive=True)
    gamma = _p("1", gas.GAMMA_AIR, "ratio of specific heats of the intake gas", lower=1.01)
    # -- throttle (4.23, 4.24)
    throttle_bore = _p("m", 0.06, "throttle bore D", positive=True)
    throttle_pin = _p("m", 0.01, "throttle pin diameter d", positive=True)
    throttle_angle_closed = _p(
        "rad", 7.0 * _DEG, "plate angle psi_0 of the closed throttle", lower=0.0, upper=1.2
    )
    throttle_cd = _p("1", 0.82, "throttle discharge coefficient", positive=True, upper=1.0)
    throttle_leak_area = _p(
        "m^2", 4.0e-6, "leak area of the closed plate (clearance)", positive=True
    )
    pi_lin = _p(
        "1",
        gas.PI_LIN,
        "pressure ratio above which orifice flows are linearised",
        lower=0.6,
        upper=0.999,
    )
    # -- manifolds, exhaust, EGR (4.26, 4.27, 4.31-4.33)
    V_intake = _p("m^3", 2.5e-3, "intake manifold volume", positive=True)
    V_exhaust = _p("m^3", 3.0e-3, "exhaust manifold volume", positive=True)
    exhaust_cd = _p("1", 0.8, "exhaust (catalyst, tail pipe) discharge coefficient", positive=True)
    exhaust_area = _p("m^2", 1.2e-3, "exhaust outlet flow area", positive=True)
    exhaust_dp_reg = _p(
        "Pa",
        500.0,
        "pressure difference below which the tail-pipe flow is linear",
        positive=True,
    )
    egr_cd = _p("1", 0.8, "EGR valve discharge coefficient", positive=True)
    egr_cooler_effectiveness = _p("1", 0.8, "EGR cooler effectiveness", lower=0.0, upper=1.0)
    T_coolant = _p("K", 363.0, "EGR cooler coolant temperature", positive=True)
    # -- fuel and combustion
    AFR_stoich = _p(
        "1",
        gas.AFR_STOICH_ISOOCTANE,
        "stoichiometric air/fuel ratio (iso-octane)",
        positive=True,
    )
    LHV = _p("J/kg", gas.LHV_ISOOCTANE, "lower heating value (iso-octane)", positive=True)
    cp_exhaust = _p("J/(kg*K)", 1150.0, "specific heat of the exhaust gas", positive=True)
    heat_loss_fraction = _p(
        "1",
        0.40,
        "share of the released fuel energy lost to the walls (zero speed, WOT)",
        lower=0.0,
        upper=0.9,
    )
    heat_loss_speed = _p(
        "s/rad",
        0.18 / (6000 * _RPM),
        "decrease of the wall-heat share per crank speed",
        lower=0.0,
    )
    heat_loss_load = _p(
        "1", 0.15, "increase of the wall-heat share at zero manifold pressure", lower=0.0
    )
    # -- volumetric efficiency (notes): eta_n = c0 + c1 w + c2 w^2
    eta_v_c0 = _p("1", gas.ETA_N_RPM[0], "eta_n constant (notes: 0.72)")
    eta_v_c1 = _p("s/rad", _C1, "eta_n linear coefficient (notes: 1.03e-4 per rpm)")
    eta_v_c2 = _p("s^2/rad^2", _C2, "eta_n quadratic coefficient (notes: -1.47e-8 per rpm^2)")
    # -- indicated efficiency: eta_max, w_best and c_n fitted to the crank-angle engine's WOT
    # brake torque at Phi = 1.1 (see sedan_engine_mvem.toml)
    eta_max = _p(
        "1",
        0.412,
        "indicated efficiency at Phi = 1, MBT, best speed, no EGR",
        positive=True,
        upper=1.0,
    )
    eta_speed_w_best = _p(
        "rad/s", 5100 * _RPM, "speed of the best indicated efficiency", positive=True
    )
    eta_speed_c = _p("1", 0.079, "speed curvature c_n of f_n = 1 - c_n (1 - w/w_best)^2", lower=0.0)
    spark_c = _p(
        "1/rad^2", 1.15, "spark-efficiency curvature: 1 - c (sigma - sigma_MBT)^2", lower=0.0
    )
    spark_mbt_0 = _p("rad", 10.0 * _DEG, "MBT advance at zero speed, full load")
    spark_mbt_w = _p("s", 4.0 * _DEG / (1000 * _RPM), "MBT advance per crank speed")
    spark_mbt_load = _p("rad", 15.0 * _DEG, "MBT advance added at zero manifold pressure")
    spark_mbt_egr = _p("rad", 30.0 * _DEG, "MBT advance per unit EGR fraction")
    phi_best = _p(
        "1", 0.9, "equivalence ratio of the best fuel conversion efficiency", positive=True
    )
    phi_c = _p("1", 1.85, "equivalence-ratio curvature c_Phi", lower=0.0)
    egr_c = _p("1", 1.0, "dilution loss: f_egr = 1 - c x_egr^2", lower=0.0)
    # -- friction (Chen-Flynn type)
    fmep_0 = _p("Pa", 0.55e5, "FMEP constant", lower=0.0)
    fmep_load = _p("Pa", 0.15e5, "FMEP load term (times p_m/p_amb)", lower=0.0)
    fmep_speed = _p("Pa*s/m", 3.0e3, "FMEP per mean piston speed", lower=0.0)
    fmep_speed2 = _p("Pa*s^2/m^2", 200.0, "FMEP per mean piston speed squared", lower=0.0)
    w_friction_reg = _p(
        "rad/s",
        2.0,
        "speed over which friction and pumping fade out at standstill",
        positive=True,
    )
    # -- fuel cuts
    w_limit = _p("rad/s", 6400 * _RPM, "rev limiter: speed of half fuel", positive=True)
    dw_limit = _p("rad/s", 100 * _RPM, "rev limiter transition width", positive=True)
    w_fuel_on = _p("rad/s", 250 * _RPM, "cranking speed above which fuel is injected", lower=0.0)
    dw_fuel_on = _p("rad/s", 40 * _RPM, "fuel-on transition width", positive=True)
    # -- idle air
    bypass_area = _p(
        "m^2",
        8.0e-6,
        "idle bypass area (fixed; nominal opening with idle control)",
        lower=0.0,
    )
    bypass_area_max = _p("m^2", 25.0e-6, "fully open idle bypass area", positive=True)
    w_idle = _p("rad/s", 750 * _RPM, "idle speed target", positive=True)
    idle_kp = _p("1", 3.0, "idle controller gain per relative speed error", lower=0.0)
    idle_ki = _p("1/s", 6.0, "idle controller integral gain", positive=True)
    idle_tracking_time = _p("s", 0.3, "idle controller anti-windup tracking time", positive=True)

    def __init__(
        self,
        name: str,
        *,
        idle_control: bool = True,
        w_start: float = 750 * _RPM,
        p_m_start: float = 0.3e5,
        T_m_start: float = 293.0,
        p_exh_start: float = 1.01e5,
        x_egr_start: float = 0.0,
    ) -> None:
        super().__init__(name)
        self.idle_control = idle_control
        self.flange = self.add_flange("flange")
        self.throttle = self.add_input("throttle", "1")
        self.spark_advance = self.add_input("spark_advance", "rad")
        self.phi = self.add_input("phi", "1")
        self.egr_area = self.add_input("egr_area", "m^2")
        self.fuel_rate = self.add_output("fuel_rate", "kg/s")
        self.air_rate = self.add_output("air_rate", "kg/s")
        self.torque_indicated = self.add_output("torque_indicated", "N*m")
        self.torque_brake = self.add_output("torque_brake", "N*m")
        self.spark_mbt = self.add_output("spark_mbt", "rad")
        self.exhaust_temperature = self.add_output("exhaust_temperature", "K")
        self.w = self.add_state("w", "rad/s", start=w_start, motion=True, doc="crank speed")
        self.p_m = self.add_state("p_m", "Pa", start=p_m_start, doc="intake manifold pressure")
        self.T_m = self.add_state("T_m", "K", start=T_m_start, doc="intake manifold temperature")
        self.x_egr = self.add_state(
            "x_egr", "1", start=x_egr_start, doc="EGR mass fraction in the intake manifold"
        )
        self.p_exh = self.add_state(
            "p_exh", "Pa", start=p_exh_start, doc="exhaust manifold pressure"
        )
        if idle_control:
            self.idle_integral = self.add_state(
                "idle_integral", "s", doc="integral of the relative idle speed error"
            )
        self.mdot_throttle = self.add_algebraic("mdot_throttle", "kg/s", doc="throttle flow")
        self.mdot_egr = self.add_algebraic("mdot_egr", "kg/s", doc="EGR flow into the intake")
        self.mdot_exhaust = self.add_algebraic("mdot_exhaust", "kg/s", doc="tail-pipe flow")
        self.torque_pumping = self.add_algebraic("torque_pumping", "N*m", doc="pumping loss")
        self.torque_friction = self.add_algebraic("torque_friction", "N*m", doc="friction")
        self.bypass_area_open = self.add_algebraic(
            "bypass_area", "m^2", doc="idle bypass area in use"
        )

    # ------------------------------------------------------------------------------------
    def _bypass(self, eq: Equations, w: ca.SX) -> ca.SX:
        """Idle bypass area; with idle control also writes the integrator equation."""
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
        w, p_m, T_m = self.w.sym, self.p_m.sym, self.T_m.sym
        x, p_x = self.x_egr.sym, self.p_exh.sym
        u_th, sigma, phi, a_egr = (
            self.throttle.sym,
            self.spark_advance.sym,
            self.phi.sym,
            self.egr_area.sym,
        )
        R, gam, pil = self.R_gas, self.gamma, self.pi_lin
        four_pi = 4 * math.pi
        V_d = gas.displaced_volume(self.bore, self.stroke, self.n_cyl)

        # throttle: area 4.23 (corrected) + leak + bypass, flow 4.24 (corrected)
        a_bp = self._bypass(eq, w)
        mdot_th, s_th = gas.throttle_flow(
            u_th,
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
        T_th_in = s_th * self.T_amb + (1 - s_th) * T_m

        # cylinder gas per cycle (720 deg, all cylinders) and flows: 4.28 corrected
        eta_v = gas.volumetric_efficiency(
            w, p_m, p_x, self.compression_ratio, gam, (self.eta_v_c0, self.eta_v_c1, self.eta_v_c2)
        )
        m_cyc = eta_v * V_d * p_m / (R * T_m)
        per_s = w / four_pi  # cycles per second
        mdot_cyl = m_cyc * per_s  # = gas.speed_density_flow(eta_v, V_d, w, p_m, T_m, R)

        # fuel (4.29 corrected, notes): m_f = c_fuel * phi * m_air / AFR_s
        c_fuel = gas.smooth_step(self.w_limit - w, self.dw_limit) * gas.smooth_step(
            w - self.w_fuel_on, self.dw_fuel_on
        )
        m_air_cyc = (1 - x) * m_cyc
        m_f_cyc = c_fuel * phi * m_air_cyc / self.AFR_stoich
        mdot_air = m_air_cyc * per_s
        mdot_f = m_f_cyc * per_s

        # indicated efficiency and torque (work per cycle / 4 pi)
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
        f_speed = 1 - self.eta_speed_c * (1 - w / self.eta_speed_w_best) ** 2
        f_spark = gas.softplus(1 - self.spark_c * (sigma - spark_mbt) ** 2, 0.01)
        f_phi = gas.softplus(1 - self.phi_c * (phi - self.phi_best) ** 2, 0.01) / (
            1 - self.phi_c * (1 - self.phi_best) ** 2
        )
        f_egr = 1 - self.egr_c * x**2
        eta_i = self.eta_max * f_speed * f_spark * f_phi * f_egr
        tau_i = eta_i * m_f_cyc * self.LHV / four_pi

        # pumping and friction, faded out at standstill
        fade = ca.tanh(w / self.w_friction_reg)
        s_p = gas.mean_piston_speed(self.stroke, w)
        fmep = (
            self.fmep_0
            + self.fmep_load * p_m / self.p_amb
            + self.fmep_speed * s_p
            + self.fmep_speed2 * s_p**2
        )
        tau_pump = (p_x - p_m) * V_d / four_pi * fade
        tau_fric = fmep * V_d / four_pi * fade
        tau_b = tau_i - tau_pump - tau_fric

        # exhaust temperature from the charge energy balance (replaces 4.22)
        eta_comb = gas.smooth_min(1.0, 1 / phi, 0.02)
        q_wall = gas.softplus(
            self.heat_loss_fraction
            - self.heat_loss_speed * w
            + self.heat_loss_load * (1 - p_m / self.p_amb),
            0.01,
        )
        f_mix = m_f_cyc / (m_cyc + m_f_cyc)
        T_exh = T_m + (eta_comb * (1 - q_wall) - eta_i) * self.LHV * f_mix / self.cp_exhaust

        # EGR valve (4.33, compressible form) and tail pipe (4.32, regularised)
        mdot_egr = gas.orifice_flow(self.egr_cd * a_egr, p_x, T_exh, p_m, T_m, gam, R, pil)
        s_egr = gas.upstream_weight(p_x, p_m, pil)
        T_egr = T_exh - self.egr_cooler_effectiveness * (T_exh - self.T_coolant)
        T_egr_in = s_egr * T_egr + (1 - s_egr) * T_m
        mdot_exh = gas.restriction_flow(
            self.exhaust_cd * self.exhaust_area,
            p_x,
            T_exh,
            self.p_amb,
            self.T_amb,
            R,
            self.exhaust_dp_reg,
        )

        # intake manifold 4.26, 4.27 and EGR fraction; exhaust manifold 4.31
        dp_m, dT_m = gas.manifold_derivatives(
            p_m, T_m, self.V_intake, [(mdot_th, T_th_in), (mdot_egr, T_egr_in)], mdot_cyl, gam, R
        )
        m_m = p_m * self.V_intake / (R * T_m)
        dx = (mdot_egr * s_egr * (1 - x) - mdot_th * s_th * x) / m_m
        dp_x = R * T_exh / self.V_exhaust * (mdot_cyl + mdot_f - mdot_exh - mdot_egr)
        d = eq.der
        eq.add(d(p_m) - dp_m, d(T_m) - dT_m, d(x) - dx, d(p_x) - dp_x)

        # crank: J w' = tau_brake + flange.tau
        eq.rigid(self.flange.w, w)
        eq.add(self.J * d(w) - tau_b - self.flange.tau)

        eq.output(self.fuel_rate, mdot_f)
        eq.output(self.air_rate, mdot_air)
        eq.output(self.torque_indicated, tau_i)
        eq.output(self.torque_brake, tau_b)
        eq.output(self.spark_mbt, spark_mbt)
        eq.output(self.exhaust_temperature, T_exh)
        eq.add(
            self.mdot_throttle.sym - mdot_th,
            self.mdot_egr.sym - mdot_egr,
            self.mdot_exhaust.sym - mdot_exh,
            self.torque_pumping.sym - tau_pump,
            self.torque_friction.sym - tau_fric,
            self.bypass_area_open.sym - a_bp,
        )
        supplied = mdot_f * self.LHV
        eq.energy(
            kinetic=0.5 * self.J * w**2,
            supplied=supplied,
            dissipated=supplied - tau_b * w,
        )
