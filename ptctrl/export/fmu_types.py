"""The FMU export's error and the summary of what it wrote."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ptctrl.errors import PtctrlError


class FmuExportError(PtctrlError):
    """An FMU cannot be exported: a DAE mode, no compiler, no FMI headers, a build error."""


@dataclass(frozen=True)
class FmuExport:
    """What :func:`export_fmu` wrote.

    Attributes
    ----------
    path
        The ``.fmu`` file.
    model_identifier
        Name of the binary and prefix of the generated C symbols.
    guid
        GUID of the model description (a hash of the model: the same plant, mode,
        start values and ptctrl/CasADi versions give the same GUID).
    modes
        The exported mode combination.
    parameters, states, inputs, outputs
        Variable names in value-reference order of each block.
    value_references
        Value reference of every variable by name (derivatives as ``der(<state>)``).
    ignored_guards
        Mode changes the FMU does not make (``"converter.stator -> free"``).
    skipped_outputs
        Signals left out of the default outputs because a parameter has the same path.
    platform
        Binary folder (``"linux64"``).
    """

    path: Path
    model_identifier: str
    guid: str
    modes: dict[str, str]
    parameters: tuple[str, ...]
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    value_references: dict[str, int] = field(repr=False)
    ignored_guards: tuple[str, ...] = ()
    skipped_outputs: tuple[str, ...] = ()
    platform: str = ""

    def to_json_dict(self) -> dict[str, Any]:
        """Plain-data summary (for JSON)."""
        return {
            "path": str(self.path),
            "model_identifier": self.model_identifier,
            "guid": self.guid,
            "fmi_version": "2.0",
            "fmi_type": "ModelExchange",
            "platform": self.platform,
            "modes": dict(self.modes),
            "parameters": list(self.parameters),
            "states": list(self.states),
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "ignored_guards": list(self.ignored_guards),
            "skipped_outputs": list(self.skipped_outputs),
        }
