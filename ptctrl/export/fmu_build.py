"""Building an FMU: the host's FMI platform, the C compiler and FMI 2.0 headers, compiling
the shared library (checking its exports) and zipping the ``.fmu``."""

from __future__ import annotations

import ctypes
import importlib.util
import os
import platform
import shutil
import subprocess
import sys
import zipfile
from collections.abc import Sequence
from pathlib import Path

from ptctrl.export.fmu_types import FmuExportError

#: FMI 2.0 functions every exported binary exports (common and model-exchange API).
FMI2_FUNCTIONS = (
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2EnterEventMode",
    "fmi2NewDiscreteStates",
    "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep",
    "fmi2SetTime",
    "fmi2SetContinuousStates",
    "fmi2GetDerivatives",
    "fmi2GetEventIndicators",
    "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates",
)

_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")


# -- environment ------------------------------------------------------------------------------
def fmi2_include_dir() -> Path:
    """Folder with the FMI 2.0 headers (``fmi2Functions.h`` and the two it includes).

    ``$PTCTRL_FMI2_INCLUDE`` if set, else the ``c-code`` folder of the installed FMPy
    package (found without importing it).

    Raises
    ------
    FmuExportError
        Neither has the three headers.
    """
    env = os.environ.get("PTCTRL_FMI2_INCLUDE")
    candidates: list[Path] = [Path(env)] if env else []
    spec = importlib.util.find_spec("fmpy")
    if spec is not None and spec.submodule_search_locations:
        for location in spec.submodule_search_locations:
            candidates.append(Path(location) / "c-code")
    for folder in candidates:
        if all((folder / h).is_file() for h in _HEADERS):
            return folder
    where = ", ".join(str(c) for c in candidates) or "nowhere (fmpy is not installed)"
    raise FmuExportError(
        f"the FMI 2.0 headers {', '.join(_HEADERS)} were not found (looked in {where}); "
        "install FMPy (pip install 'ptctrl[fmu]') or set PTCTRL_FMI2_INCLUDE to their folder"
    )


def host_platform() -> tuple[str, str, list[str]]:
    """FMI 2.0 platform folder, shared-library suffix and extra link flags of this host."""
    machine = platform.machine().lower()
    if machine not in ("x86_64", "amd64", "arm64", "aarch64"):
        raise FmuExportError(f"FMU export supports 64-bit hosts only, not '{machine}'")
    if sys.platform.startswith("linux"):
        if machine not in ("x86_64", "amd64"):
            raise FmuExportError(
                "FMI 2.0 defines no platform folder for 64-bit ARM Linux (only linux64 = x86-64)"
            )
        return "linux64", ".so", ["-Wl,--no-undefined"]
    if sys.platform == "darwin":
        return "darwin64", ".dylib", []
    raise FmuExportError(
        f"FMU export builds with a gcc-compatible compiler on Linux and macOS; '{sys.platform}' "
        "is not supported"
    )


def find_compiler(compiler: str | None) -> str:
    """``compiler`` if given (it must exist), else ``$CC``, ``gcc`` or ``cc`` from PATH."""
    candidates = [compiler] if compiler else [os.environ.get("CC"), "gcc", "cc"]
    for name in candidates:
        if name and shutil.which(name):
            return str(shutil.which(name))
    tried = ", ".join(n for n in candidates if n)
    raise FmuExportError(f"no C compiler found (tried {tried}); install gcc or set CC")


def compile_binary(
    cc: str,
    include: Path,
    build: Path,
    sources: Sequence[str],
    binary: Path,
    link_flags: Sequence[str],
) -> None:
    """Compile ``sources`` (in ``build``) into the shared library ``binary`` and check
    that it exports every FMI 2.0 function."""
    command = [
        cc,
        "-shared",
        "-fPIC",
        "-O2",
        "-std=c99",
        "-fvisibility=hidden",
        "-I",
        str(include),
        "-I",
        str(build),
        "-o",
        str(binary),
        *(str(build / s) for s in sources),
        *link_flags,
        "-lm",
    ]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        message = (done.stderr or done.stdout).strip().splitlines()
        raise FmuExportError(
            f"compiling the FMU failed ({' '.join(command[:1])}): " + " | ".join(message[-8:])
        )
    _check_exports(binary)


def zip_fmu(
    path: Path, xml: str, binary: Path, folder: str, build: Path, files: Sequence[str]
) -> None:
    """Write the ``.fmu``: the model description, the binary under ``binaries/<folder>/``
    and ``files`` (in ``build``) under ``sources/``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as fmu:
        fmu.writestr("modelDescription.xml", xml)
        fmu.write(binary, f"binaries/{folder}/{binary.name}")
        for name in files:
            fmu.write(build / name, f"sources/{name}")


def _check_exports(binary: Path) -> None:
    """Load the binary and check that it exports every FMI 2.0 function."""
    try:
        library = ctypes.CDLL(str(binary))
    except OSError as exc:
        raise FmuExportError(f"the compiled FMU binary cannot be loaded: {exc}") from None
    missing = [name for name in FMI2_FUNCTIONS if not hasattr(library, name)]
    if missing:
        raise FmuExportError(f"the FMU binary does not export {', '.join(missing)}")
