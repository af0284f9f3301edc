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

Modules: :mod:`~ptctrl.powertrain.converter_steady_state` (the batched steady states,
with the converter below the analyses: the MPC's quasi-static model uses them too),
:mod:`~ptctrl.analysis.converter_characteristic.characteristic` (one converter's
characteristic) and :mod:`~ptctrl.analysis.converter_characteristic.sensitivity` (many
converters' characteristics, one parameter scaled at a time).
"""

from __future__ import annotations

from ptctrl.analysis.converter_characteristic.characteristic import (
    DEFAULT_FORWARD_SPEED_RATIOS,
    DEFAULT_REVERSE_SPEED_RATIOS,
    UNSOLVABLE_BAND,
    ConverterCharacteristic,
    converter_characteristic,
)
from ptctrl.analysis.converter_characteristic.sensitivity import (
    PARAMETER_LABELS,
    SENSITIVITY_LEVELS,
    SENSITIVITY_PARAMETERS,
    THESIS_FIGURES,
    SensitivityResult,
    converter_sensitivity,
)

__all__ = [
    "DEFAULT_FORWARD_SPEED_RATIOS",
    "DEFAULT_REVERSE_SPEED_RATIOS",
    "PARAMETER_LABELS",
    "SENSITIVITY_LEVELS",
    "SENSITIVITY_PARAMETERS",
    "THESIS_FIGURES",
    "UNSOLVABLE_BAND",
    "ConverterCharacteristic",
    "SensitivityResult",
    "converter_characteristic",
    "converter_sensitivity",
]
