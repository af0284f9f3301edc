"""Names, default grids, thesis labels and solver tolerances of the converter studies."""

from __future__ import annotations

import numpy as np

from ptctrl.plant.converter.benches import PUMP_TORQUE, TURBINE_TORQUE

#: Component name of the converter in the test plant.
CONVERTER = "converter"
PUMP_SPEED = "converter.w_p"
TURBINE_SPEED = "converter.w_t"
STATOR_MODE = "converter.stator"
STATOR_MODES = ("locked", "free")

#: Speed ratios where the free-stator steady state is not unique (fold of the flow
#: equation and a band of zero-flow equilibria around SR = 1, Table 3.1 converter): no
#: characteristic point is computed there.
UNSOLVABLE_BAND = (0.975, 1.02)

#: Default drive-range speed ratios (96 points, 0..0.95).
DEFAULT_FORWARD_SPEED_RATIOS = np.round(np.linspace(0.0, 0.95, 96), 12)
#: Default overrun (reverse-flow) speed ratios (30 points, 1.05..2.5).
DEFAULT_REVERSE_SPEED_RATIOS = np.round(np.linspace(1.05, 2.5, 30), 12)

#: Parameters and relative levels of the thesis's sensitivity study (§3.2).
SENSITIVITY_PARAMETERS = ("A", "r_p", "r_t", "r_s", "alpha_t", "alpha_s")
SENSITIVITY_LEVELS = (-0.5, -0.2, -0.1, 0.1, 0.2, 0.5)

#: Labels of the sensitivity parameters for plots.
PARAMETER_LABELS = {
    "A": "flow area A",
    "r_p": "pump radius r_p",
    "r_t": "turbine radius r_t",
    "r_s": "stator radius r_s",
    "alpha_t": "turbine exit angle α_t",
    "alpha_s": "stator exit angle α_s",
}

#: Thesis figure numbers (efficiency, capacity factor) of each sensitivity parameter.
THESIS_FIGURES = {
    "A": (13, 14),
    "r_p": (15, 16),
    "r_t": (17, 18),
    "r_s": (19, 20),
    "alpha_t": (21, 22),
    "alpha_s": (23, 24),
}

# signals read from the plant at every solution: short name -> signal path
_SIGNALS = {
    "w_p": PUMP_SPEED,
    "w_t": TURBINE_SPEED,
    "w_s": "converter.w_s",
    "Q": "converter.Q",
    "tau_s": "converter.tau_s",
    "P_loss": "converter.P_loss",
    "tau_p": PUMP_TORQUE,
    "tau_t": TURBINE_TORQUE,
}

_W_REF = 100.0  # rad/s: pump speed at which tolerances are stated (they scale with w_p)
_COUPLING_XTOL = 1e-10  # speed-ratio tolerance of the coupling-point refinement
_COUPLING_MAX_ITER = 60
_NEWTON_ABSTOL = 1e-12
