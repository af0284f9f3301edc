"""Analyses built on assembled plants: steady-state characteristics and sensitivities."""

from ptctrl.analysis.converter_characteristic import (
    DEFAULT_FORWARD_SPEED_RATIOS,
    DEFAULT_REVERSE_SPEED_RATIOS,
    SENSITIVITY_LEVELS,
    SENSITIVITY_PARAMETERS,
    UNSOLVABLE_BAND,
    ConverterCharacteristic,
    SensitivityResult,
    converter_characteristic,
    converter_sensitivity,
)

__all__ = [
    "DEFAULT_FORWARD_SPEED_RATIOS",
    "DEFAULT_REVERSE_SPEED_RATIOS",
    "SENSITIVITY_LEVELS",
    "SENSITIVITY_PARAMETERS",
    "UNSOLVABLE_BAND",
    "ConverterCharacteristic",
    "SensitivityResult",
    "converter_characteristic",
    "converter_sensitivity",
]
