"""Start-up of the ``ptctrl`` command: ``--help``, ``--version`` and ``params validate``.

Each command runs in a fresh interpreter (``python -m ptctrl ...``, what the ``ptctrl``
script does), so the figures include the imports a command pulls in: the command line
imports a command's machinery only when that command runs. Figures per command: the wall
time and the CPU time (user + system, of the child process) of the best of several runs.
The bare interpreter (``python -c pass``) is the baseline measured in the same run; on a
loaded machine wall times vary by several times, CPU times much less.

Run ``python benchmarks/run.py cli_startup`` (or this file directly).
"""

from __future__ import annotations

import resource
import subprocess
import sys
import time
from pathlib import Path

from run import Figure

import ptctrl

#: A shipped parameter file whose tables name their component classes (full validation).
PARAMETER_FILE = Path(ptctrl.__file__).parent / "data" / "params" / "sedan_driveline.toml"

COMMANDS = {
    "python_baseline": ["-c", "pass"],
    "cli_help": ["-m", "ptctrl", "--help"],
    "cli_version": ["-m", "ptctrl", "--version"],
    "cli_params_validate": ["-m", "ptctrl", "params", "validate", str(PARAMETER_FILE)],
}


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def time_command(argv: list[str], repeat: int) -> tuple[float, float]:
    """Smallest wall time and smallest CPU time [s] of ``repeat`` runs of ``python argv``.

    Raises
    ------
    subprocess.CalledProcessError
        If the command exits with a nonzero code.
    """
    best_wall = best_cpu = float("inf")
    for _ in range(repeat):
        cpu0, t0 = _children_cpu(), time.perf_counter()
        subprocess.run([sys.executable, *argv], check=True, capture_output=True)
        wall, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
        best_wall, best_cpu = min(best_wall, wall), min(best_cpu, cpu)
    return best_wall, best_cpu


def run(quick: bool):
    repeat = 3 if quick else 7
    for name, argv in COMMANDS.items():
        wall, cpu = time_command(argv, repeat)
        yield Figure(f"{name}_wall_time", wall, "s")
        yield Figure(f"{name}_cpu_time", cpu, "s")


if __name__ == "__main__":
    for fig in run("--quick" in sys.argv):
        print(fig.line())
