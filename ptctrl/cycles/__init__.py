"""Drive cycles: the standard speed traces shipped with ptctrl and user CSV files."""

from ptctrl.cycles.cycle import STANDARD_CYCLES, DriveCycle, load_cycle

__all__ = ["STANDARD_CYCLES", "DriveCycle", "load_cycle"]
