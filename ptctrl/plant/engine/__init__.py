"""Spark-ignition engines: shared gas-exchange relations, the mean-value engine and the
four-cylinder crank-angle (multi-cycle) engine; both have one output flange ``flange``."""

from ptctrl.plant.engine import gas
from ptctrl.plant.engine.mean_value import MeanValueEngine
from ptctrl.plant.engine.multicycle import MultiCycleEngine

__all__ = ["MeanValueEngine", "MultiCycleEngine", "gas"]
