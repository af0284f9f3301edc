"""Export assembled plants to other tools: FMI 2.0 model-exchange FMUs
(:func:`export_fmu`, ``ptctrl export fmu``)."""

from ptctrl.export.fmu import export_fmu
from ptctrl.export.fmu_build import fmi2_include_dir
from ptctrl.export.fmu_types import FmuExport, FmuExportError

__all__ = ["FmuExport", "FmuExportError", "export_fmu", "fmi2_include_dir"]
