"""Spark-ignition engines: shared gas-exchange relations and the mean-value engine."""

from ptctrl.plant.engine import gas
from ptctrl.plant.engine.mean_value import MeanValueEngine

__all__ = ["MeanValueEngine", "gas"]
