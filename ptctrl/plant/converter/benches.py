"""Standard converter test plants: the converter between two ideal torque sources."""

from __future__ import annotations

from ptctrl.plant.builder import PlantBuilder
from ptctrl.plant.converter.torque_converter import TorqueConverter
from ptctrl.plant.library import TorqueSource
from ptctrl.plant.plant import Plant

__all__ = ["PUMP_TORQUE", "TURBINE_TORQUE", "converter_between_torque_sources"]

#: Input names of :func:`converter_between_torque_sources`.
PUMP_TORQUE = "pump_torque.tau"
TURBINE_TORQUE = "turbine_torque.tau"


def converter_between_torque_sources(
    *, variant: str = "hybrid", friction: str = "deur", reverse_angles: str = "physical"
) -> Plant:
    """Converter ``converter`` with torques ``pump_torque.tau`` and ``turbine_torque.tau``
    applied to its pump and turbine shafts: the plant of thesis §3.1 and §3.3 (the shaft
    torques are the inputs ``τ_p``, ``τ_t``)."""
    b = PlantBuilder()
    tc = b.add(
        TorqueConverter(
            "converter", variant=variant, friction=friction, reverse_angles=reverse_angles
        )
    )
    tp, tt = b.add(TorqueSource("pump_torque")), b.add(TorqueSource("turbine_torque"))
    b.connect(tp.flange, tc.pump)
    b.connect(tt.flange, tc.turbine)
    return b.build()
