"""Export assembled plants to other tools: FMI 2.0 model-exchange FMUs
(:func:`export_fmu`, ``ptctrl export fmu``)."""

from ptctrl.export.fmu import FmuExport, FmuExportError, export_fmu, fmi2_include_dir

__all__ = ["FmuExport", "FmuExportError", "export_fmu", "fmi2_include_dir"]
