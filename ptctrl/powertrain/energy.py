"""Energy accounting of a powertrain run, by physical category (issue 5 item 6).

Fuel chemical energy → indicated work → engine friction and pumping → converter loss →
gear losses → brake, tire slip, aerodynamic drag, rolling resistance, climbing (potential
energy) and kinetic energy. The component totals come from the integrator's exact
quadratures; the engine's internal split from its torque signals.
"""

from __future__ import annotations

import numpy as np

from ptctrl.sim.result import SimulationResult

__all__ = ["energy_breakdown"]


def _integral(t: np.ndarray, y: np.ndarray) -> float:
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def energy_breakdown(res: SimulationResult, lhv: float | None = None) -> dict[str, float]:
    """Energy flows [J] of a powertrain run and the relative residual of their balance.

    ``lhv`` [J/kg]: the fuel's lower heating value for the crank-angle engine (default
    that of its parameter ``LHV``); the mean-value engine reports its fuel power itself.

    Keys: ``fuel``, ``indicated``, ``engine_friction``, ``engine_pumping``,
    ``engine_thermal`` (fuel minus indicated), ``converter_loss``, ``gear_loss``
    (gearbox + final drive), ``brake``, ``tire_slip``, ``aero``, ``rolling``,
    ``climbing`` (Δ potential energy of the car), ``kinetic_change`` (all rotating and
    translating masses), ``spring_energy_change`` (drive shaft and tire), ``residual``
    (relative to the fuel energy; the engine split integrates sampled torque signals, so
    the residual reflects the output step, while the component totals are exact).
    """
    balance = res.energy_balance()
    per = dict(zip(balance.components, balance.dissipated, strict=True))
    supplied = dict(zip(balance.components, balance.supplied, strict=True))
    t = res.t
    w = res["engine.w"]
    indicated = _integral(t, res["engine.torque_indicated"] * w)
    friction = _integral(t, res["engine.torque_friction"] * w)
    aero = _integral(t, res["vehicle.F_aero"] * res["vehicle.v"])
    rolling = _integral(t, res["vehicle.F_roll"] * res["vehicle.v"])
    if "engine.torque_pumping" in res.names:
        # mean-value engine: it supplies the fuel's chemical power to the network
        pumping = _integral(t, res["engine.torque_pumping"] * w)
        fuel = supplied.get("engine", 0.0)
    else:
        # crank-angle engine: its gas torque is net of the pumping loops (pumping is part
        # of the indicated work) and it supplies the gas work, so the fuel energy is the
        # burnt fuel at the engine's default lower heating value
        from ptctrl.plant.engine.cylinder.thermo import LHV_ISOOCTANE

        pumping = 0.0
        fuel = (lhv or LHV_ISOOCTANE) * _integral(t, res["engine.fuel_rate"])
    e = res.energy_by_component
    # energy_balance() above has already refused a result recorded without it
    assert e is not None
    vehicle = res.energy_components.index("vehicle")
    kinetic = float(np.sum(e[-1, 0] - e[0, 0]))
    climbing = float(e[-1, 1, vehicle] - e[0, 1, vehicle])
    other_potential = float(np.sum(e[-1, 1] - e[0, 1])) - climbing  # shaft and tire springs
    out = {
        "fuel": fuel,
        "indicated": indicated,
        "engine_thermal": fuel - indicated,
        "engine_friction": friction,
        "engine_pumping": pumping,
        "converter_loss": per.get("converter", 0.0),
        "gear_loss": per.get("gearbox", 0.0) + per.get("final_drive", 0.0),
        "drive_shaft_damping": per.get("drive_shaft", 0.0),
        "brake": per.get("brake", 0.0),
        "tire_slip": per.get("tire", 0.0),
        "aero": aero,
        "rolling": rolling,
        "climbing": climbing,
        "kinetic_change": kinetic,
        "spring_energy_change": other_potential,
    }
    sinks = sum(v for k, v in out.items() if k not in ("fuel", "indicated"))
    out["residual"] = (fuel - sinks) / fuel if fuel > 0 else float("nan")
    return out
