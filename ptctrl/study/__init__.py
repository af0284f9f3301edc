"""Studies: reproducible computations behind ``ptctrl study run NAME``.

Each study lives in its own module and is listed in :data:`STUDIES` (an explicit, immutable
catalogue: adding a study means adding its module here). The scripts in the repository's
``studies/`` folder are thin wrappers around :func:`run_study`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

from ptctrl.errors import PtctrlError
from ptctrl.study.base import Study, StudyContext, StudyOutput

__all__ = [
    "Study",
    "StudyContext",
    "StudyOutput",
    "all_studies",
    "get_study",
    "run_study",
    "script_main",
]


def _catalogue() -> tuple[Study, ...]:
    from ptctrl.study import (
        control_robustness,
        driveline_modes,
        engine_braking,
        engine_dyno,
        engine_maps,
        engine_sensitivity,
        launch_multicycle,
        lockup,
        mpc_cycles,
        multi_cycle_spark,
        powertrain_launch,
        tc_dyno,
        tc_sensitivity,
        wiebe_identification,
    )

    return (
        tc_sensitivity.STUDY,
        tc_dyno.STUDY,
        lockup.STUDY,
        engine_braking.STUDY,
        powertrain_launch.STUDY,
        launch_multicycle.STUDY,
        driveline_modes.STUDY,
        engine_dyno.STUDY,
        engine_maps.STUDY,
        wiebe_identification.STUDY,
        engine_sensitivity.STUDY,
        multi_cycle_spark.STUDY,
        mpc_cycles.STUDY,
        control_robustness.STUDY,
    )


def get_study(name: str) -> Study:
    """The study called ``name``; the error lists the known ones."""
    for study in all_studies():
        if study.name == name:
            return study
    known = ", ".join(s.name for s in all_studies())
    raise PtctrlError(f"unknown study '{name}'; known studies: {known}")


def all_studies() -> tuple[Study, ...]:
    """Every registered study, in catalogue order."""
    return _catalogue()


def run_study(
    name: str,
    out: Path,
    *,
    quick: bool = False,
    params: Mapping[str, float] | None = None,
    progress: Callable[[str], object] = print,
) -> StudyOutput:
    """Run study ``name`` into folder ``out`` (created)."""
    study = get_study(name)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    context = StudyContext(out=out, quick=quick, params=dict(params or {}), progress=progress)
    return study.run(context)


def script_main(
    name: str, argv: list[str] | None = None, *, description: str, quick_help: str
) -> int:
    """Command line of a ``studies/`` wrapper script: ``--out DIR`` (default
    ``out/NAME``) and ``--quick`` (``quick_help`` says what it shortens); runs the study
    and returns the exit code."""
    import argparse

    parser = argparse.ArgumentParser(description=description.strip().splitlines()[0])
    parser.add_argument(
        "--out", type=Path, default=Path("out") / name, help="output folder (created)"
    )
    parser.add_argument("--quick", action="store_true", help=quick_help)
    args = parser.parse_args(argv)
    output = run_study(name, args.out, quick=args.quick)
    print(f"wrote {len(output.files)} files to {args.out}")
    return 0
