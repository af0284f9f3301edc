"""Options shared by commands: ``--params FILE``, repeated ``--set KEY=VALUE``, cycle segments."""

from __future__ import annotations

import argparse
import difflib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ptctrl.cli.options import MAX_GRADE_PERCENT, number, set_option
from ptctrl.errors import ParameterError

if TYPE_CHECKING:
    from ptctrl.cycles import DriveCycle
    from ptctrl.plant.parameters import ParameterSet

__all__ = [
    "MASS_FACTOR_MAX",
    "MASS_FACTOR_MIN",
    "add_feedback_options",
    "add_parameter_options",
    "add_segment_options",
    "check_overrides_known",
    "cycle_segment",
    "feedback_arguments",
    "load_parameter_file",
    "parameter_overrides",
    "require_parameters",
    "resolve_parameter_file",
]

PARAMS_HELP = (
    "TOML parameter file (overrides); a name without a folder such as "
    "honda_crv_converter names a file shipped with ptctrl (see ptctrl/data/params)"
)


def add_parameter_options(parser: argparse.ArgumentParser) -> None:
    """Add ``--params FILE`` and ``--set KEY=VALUE`` (repeatable) to ``parser``."""
    parser.add_argument("--params", metavar="FILE", help=PARAMS_HELP)
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        type=set_option,
        metavar="KEY=VALUE",
        help="override one parameter [SI unit], e.g. --set converter.A=0.0105 (repeatable)",
    )


#: Range of ``--mass-factor``: from a car 30 % lighter than its model (stripped, no
#: driver) to one carrying its own mass again (a heavy trailer) [1].
MASS_FACTOR_MIN, MASS_FACTOR_MAX = 0.7, 2.0


def add_feedback_options(parser: argparse.ArgumentParser) -> None:
    """Add what a closed loop's controller reads and what it is not told: ``--sensors``,
    ``--road-grade PERCENT`` (the plant's grade, unannounced) and ``--mass-factor F``
    (a payload unknown to the controller)."""
    parser.add_argument(
        "--sensors",
        action="store_true",
        help="run the controller on the [sensors] set's readings behind the road-grade and "
        "mass EKF (default: on the plant's true signals); override values with "
        "--set sensors.KEY=VALUE",
    )
    parser.add_argument(
        "--road-grade",
        type=number(
            "%", ge=-MAX_GRADE_PERCENT, le=MAX_GRADE_PERCENT, why="no car climbs a steeper road"
        ),
        metavar="PERCENT",
        help="the plant's road grade [%%] when it is not the one the controller is told "
        "(--grade, default 0): a hill the controller meets unannounced",
    )
    parser.add_argument(
        "--mass-factor",
        type=number(ge=MASS_FACTOR_MIN, le=MASS_FACTOR_MAX),
        default=1.0,
        metavar="F",
        help="the plant's vehicle mass over the controller model's [1], e.g. 1.2 for a 20 %% "
        f"payload the controller is not told about; within {MASS_FACTOR_MIN:g}..."
        f"{MASS_FACTOR_MAX:g}",
    )


def feedback_arguments(args: argparse.Namespace, params: ParameterSet) -> dict[str, Any]:
    """The keyword arguments of :func:`ptctrl.evaluation.runner.run_closed_loop` the
    options of :func:`add_feedback_options` give (``sensors``, ``road_grade``,
    ``mass_factor``); ``params`` is the run's parameter set (the sensors' values)."""
    from ptctrl.evaluation.runner import grade_rad

    out: dict[str, Any] = {"mass_factor": args.mass_factor}
    if args.sensors:
        from ptctrl.sensors import SensorSet

        out["sensors"] = SensorSet.from_parameters(params)
    if args.road_grade is not None:
        out["road_grade"] = grade_rad(args.road_grade)
    return out


def add_segment_options(
    parser: argparse.ArgumentParser, *, start: float | None = None, duration: float | None = None
) -> None:
    """Add ``--start`` (>= 0) and ``--duration`` (> 0) of a drive-cycle segment [s]."""
    parser.add_argument(
        "--start", type=number("s", ge=0.0), default=start, help="segment start [s]"
    )
    parser.add_argument(
        "--duration", type=number("s", gt=0.0), default=duration, help="segment length [s]"
    )


def cycle_segment(
    cycle: DriveCycle, start: float | None, duration: float | None, *, clip: bool = False
) -> DriveCycle:
    """The segment ``--start``/``--duration`` of ``cycle`` (the whole cycle if neither).

    Parameters
    ----------
    clip
        End a segment that runs past the cycle at the cycle's end (a default duration)
        instead of refusing it.

    Raises
    ------
    ParameterError
        A start at or after the end of the cycle, or (unless ``clip``) a segment that
        runs past it; the message names the option and the cycle's length.
    """
    if start is None and duration is None:
        return cycle
    start = start or 0.0
    length = cycle.duration
    if start >= length:
        raise ParameterError(
            f"--start {start:g} s is at or after the end of cycle '{cycle.name}' ({length:g} s)"
        )
    if duration is None:
        duration = length - start
    elif start + duration > length + 1e-9:
        if not clip:
            raise ParameterError(
                f"--duration {duration:g} s from --start {start:g} s runs past the end of "
                f"cycle '{cycle.name}' ({length:g} s): give at most {length - start:g} s"
            )
        duration = length - start
    return cycle.segment(start, duration)


def resolve_parameter_file(text: str) -> str | Path:
    """The file ``text`` names: itself, or the packaged file of that name.

    A path that exists is used as given; a bare name (no folder) that is not a file in
    the working directory names a file shipped with ptctrl (``honda_crv_converter``).

    Raises
    ------
    ParameterError
        A bare name without suffix that is neither a file nor a packaged file (the
        message lists the packaged ones).
    """
    # imported here: the plant (CasADi) loads only for a command that reads parameters
    from ptctrl.plant.parameters import packaged_parameter_file, packaged_parameter_files

    bare = Path(text)
    if not text or bare.exists() or bare.parent != Path("."):
        return text
    if bare.stem in packaged_parameter_files():
        return packaged_parameter_file(bare.stem)
    if bare.suffix == "":
        available = ", ".join(packaged_parameter_files())
        raise ParameterError(
            f"{text}: parameter file not found (and no packaged parameter file of that "
            f"name; packaged: {available})"
        )
    return text


def require_parameters(values: ParameterSet, text: str) -> ParameterSet:
    """``values`` if it holds a parameter; an empty file is an error naming ``text``."""
    if not len(values):
        raise ParameterError(f"{text}: no parameters (the file is empty or holds only metadata)")
    return values


def load_parameter_file(text: str) -> ParameterSet:
    """The parameter set of file ``text`` (see :func:`resolve_parameter_file`).

    Raises
    ------
    ParameterError
        Missing, unreadable, malformed or empty file (no parameters).
    """
    from ptctrl.plant.parameters import load_parameters

    return require_parameters(load_parameters(resolve_parameter_file(text)), text)


def check_overrides_known(
    values: ParameterSet, overrides: list[tuple[str, float]], file: str
) -> None:
    """Refuse a ``--set`` of a parameter that ``file`` (``values``) does not have.

    A path is known if the file has it, or if the file names the class of its component
    (the class's declarations then check the name).

    Raises
    ------
    ParameterError
        Naming the unknown path and suggesting close ones.
    """
    for key, value in overrides:
        instance = key.split(".")[0]
        if key in values or instance in values.components:
            continue
        close = difflib.get_close_matches(key, list(values), n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise ParameterError(
            f"--set {key}={value:g}: unknown parameter '{key}': {file} has no such "
            f"parameter{hint}; its parameters: {', '.join(values)}"
        )


def parameter_overrides(args: argparse.Namespace) -> ParameterSet:
    """The parameter set given by ``--params`` and ``--set`` (empty if neither)."""
    from ptctrl.plant.parameters import ParameterSet

    base = load_parameter_file(args.params) if getattr(args, "params", None) else ParameterSet()
    sets = list(getattr(args, "overrides", []))
    return base.with_overrides(dict(sets), source="--set") if sets else base
