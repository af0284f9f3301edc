"""The crank-angle closed loop's cold start, as a new user meets it (issue 16).

Runs the issue's command in a fresh process with an empty ``PTCTRL_CACHE_DIR``::

    ptctrl closed-loop --plant multicycle --cycle udds --duration 60 --controller shift-mpc

(``--quick``: ``--duration 10``) and prints its wall time to exit, the CPU time of it and
of every compiler it ran, the largest resident set of any of those processes and the
functions it compiled into the cache. Targets: <= 120 s wall and <= 2 GB on the 2-core
machine. A run that has not ended after ``TIMEOUT_S`` is stopped and reported as not
finished, with the time it was given.

Run ``python benchmarks/run.py multicycle_cold_start [--quick]``.
"""

from __future__ import annotations

from collections.abc import Iterator

from run import Figure, cold_command

#: Time the cold start is given before it is stopped [s] (15 times the target).
TIMEOUT_S = 1800.0


def run(quick: bool) -> Iterator[Figure]:
    duration = "10" if quick else "60"
    argv = ["closed-loop", "--plant", "multicycle", "--cycle", "udds", "--duration", duration]
    cold = cold_command([*argv, "--controller", "shift-mpc", "--json"], TIMEOUT_S)
    how = "" if cold.finished else f", DID NOT FINISH (stopped at {TIMEOUT_S:g} s)"
    yield Figure("multicycle_cold_wall", cold.wall_s, f"s (target <= 120{how})")
    yield Figure("multicycle_cold_cpu", cold.cpu_s, "s (the process and its compilers)")
    yield Figure("multicycle_cold_peak_rss", cold.peak_rss_mb, "MB (target <= 2048)")
    yield Figure("multicycle_cold_compiled_functions", cold.entries, "functions")
