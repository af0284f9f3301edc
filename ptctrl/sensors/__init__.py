"""Sensors between the plant and the controller (:mod:`ptctrl.sensors.models`)."""

from ptctrl.sensors.models import CHANNELS, ECU_SIGNALS, CrankToothSensor, SampledSensor, SensorSet

__all__ = ["CHANNELS", "ECU_SIGNALS", "CrankToothSensor", "SampledSensor", "SensorSet"]
