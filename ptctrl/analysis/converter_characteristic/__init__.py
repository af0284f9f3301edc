"""Steady-state characteristic and parameter sensitivity of the torque converter.

Everything here is computed from the *assembled plant*
(:func:`~ptctrl.plant.converter.benches.converter_between_torque_sources`): for each speed
ratio ``SR = w_t/w_p`` the pump and turbine speeds are held and the shaft torques
``pump_torque.tau`` and ``turbine_torque.tau`` are trimmed
(:class:`~ptctrl.linearize.operating_point.TrimProblem`), once with the stator locked and
once with it free. The one-way clutch then chooses: the locked solution holds if its
clutch reaction ``converter.tau_s >= 0``, otherwise the free one must have
``converter.w_s >= 0`` (thesis §3.1, eq. 3.5, with the clutch's ``w_s >= 0``).

All points of a study are solved together: one batched CasADi ``map`` call of a Newton
rootfinder per stator mode, with per-column parameter vectors, so a sensitivity study of
6 parameters × 6 levels × ~100 speed ratios costs two calls (plus small batched retries
and the coupling-point refinement).

Initial guesses are closed form. At held speeds the flow equation of each flow branch
(:func:`~ptctrl.plant.converter.hydrodynamics.forward_branch`,
:func:`~ptctrl.plant.converter.hydrodynamics.reverse_branch`) is a quadratic in ``Q``
(with the free stator's zero-torque speed, which is affine in ``Q``, substituted), whose
coefficients are taken symbolically from those functions; the root on the side of the
flow direction gives ``Q``, ``w_s`` and the torques. The guesses scale with ``w_p`` like
the model does (``Q ∝ w_p``, ``τ ∝ w_p²``). Points that still do not converge are seeded
from converged neighbours of the same case (scaled to their pump speed) in a second
batched pass.

Definitions (SI): torque ratio ``TR = −τ_t/τ_p``; capacity factor
``K = w_p/√|τ_p|`` [rad/s/√(N·m)] (``|τ_p|`` so that it is defined in overrun, where
``τ_p < 0``); efficiency = output/input power, i.e. ``η = TR·SR`` in drive (``SR < 1``)
and ``η = 1/(TR·SR)`` in overrun (``SR > 1``, the turbine drives the pump).
"""

from __future__ import annotations

# this package's public names (``__all__``), and its constants used by the studies and
# benchmarks (re-exported ``as`` themselves)
from ptctrl.analysis.converter_characteristic.characteristic import converter_characteristic
from ptctrl.analysis.converter_characteristic.constants import (
    CONVERTER as CONVERTER,
)
from ptctrl.analysis.converter_characteristic.constants import (
    DEFAULT_FORWARD_SPEED_RATIOS,
    DEFAULT_REVERSE_SPEED_RATIOS,
    SENSITIVITY_LEVELS,
    SENSITIVITY_PARAMETERS,
    UNSOLVABLE_BAND,
)
from ptctrl.analysis.converter_characteristic.constants import (
    PARAMETER_LABELS as PARAMETER_LABELS,
)
from ptctrl.analysis.converter_characteristic.constants import (
    PUMP_SPEED as PUMP_SPEED,
)
from ptctrl.analysis.converter_characteristic.constants import (
    STATOR_MODE as STATOR_MODE,
)
from ptctrl.analysis.converter_characteristic.constants import (
    STATOR_MODES as STATOR_MODES,
)
from ptctrl.analysis.converter_characteristic.constants import (
    THESIS_FIGURES as THESIS_FIGURES,
)
from ptctrl.analysis.converter_characteristic.constants import (
    TURBINE_SPEED as TURBINE_SPEED,
)
from ptctrl.analysis.converter_characteristic.results import (
    ConverterCharacteristic,
    ModeSolution,
    SteadyStates,
)
from ptctrl.analysis.converter_characteristic.sensitivity import (
    SensitivityResult,
    converter_sensitivity,
)
from ptctrl.analysis.converter_characteristic.trim import (
    ConverterTrimBatch,
    clear_trim_cache,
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
