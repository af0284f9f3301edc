"""Analyses built on assembled plants: steady-state characteristics and sensitivities."""

from ptctrl.analysis.converter_characteristic import (
    DEFAULT_FORWARD_SPEED_RATIOS,
    DEFAULT_REVERSE_SPEED_RATIOS,
    SENSITIVITY_LEVELS,
    SENSITIVITY_PARAMETERS,
    UNSOLVABLE_BAND,
    ConverterCharacteristic,
    ConverterTrimBatch,
    ModeSolution,
    SensitivityResult,
    SteadyStates,
    clear_trim_cache,
    converter_characteristic,
    converter_sensitivity,
    trim_batch,
)

__all__ = [
    "DEFAULT_FORWARD_SPEED_RATIOS",
    "DEFAULT_REVERSE_SPEED_RATIOS",
    "SENSITIVITY_LEVELS",
    "SENSITIVITY_PARAMETERS",
    "UNSOLVABLE_BAND",
    "ConverterCharacteristic",
    "ConverterTrimBatch",
    "ModeSolution",
    "SensitivityResult",
    "SteadyStates",
    "clear_trim_cache",
    "converter_characteristic",
    "converter_sensitivity",
    "trim_batch",
]
