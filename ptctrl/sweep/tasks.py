"""The sweep tasks: their base (validated options, the variables a case may set, outputs),
the tasks and their registry.

Tasks
-----
A task is a named evaluator that maps the values of one case to a fixed set of output
columns (:data:`TASKS`):

``converter-characteristic``
    Steady-state characteristic of the converter between two torque sources
    (:func:`ptctrl.analysis.converter_characteristic`). Variables: the converter's
    parameters (``converter.A``, ``converter.alpha_t``, ...) and ``w_p`` [rad/s].
    Options: ``w_p`` (200), ``speed_ratios`` (the characteristic's default grid),
    ``friction``, ``reverse_angles``, ``tol``. Outputs: stall torque ratio and capacity
    factor, coupling point, peak efficiency and its speed ratio.
``operating-point`` (alias ``trim``)
    A steady state (:class:`ptctrl.linearize.operating_point.TrimProblem`) of the
    converter bench (``plant = "converter"``) or the powertrain (``"powertrain"``).
    Options: ``plant``, ``variant``, ``engine``, ``modes``, ``hold`` (held states and
    inputs with their values), ``free`` (inputs solved for), ``guess``, ``steady``,
    ``outputs`` (signals reported; default the unknowns), ``tol``. Variables: the plant's
    parameters and the held names. Outputs: the requested signals and ``residual``.
``cycle``
    A drive-cycle run of the powertrain with the baseline controller
    (:func:`ptctrl.powertrain.run_cycle`). Options: ``cycle`` (a standard name or a CSV
    file), ``start``, ``duration``, ``engine``, ``dt``, ``rtol``, ``atol``. Variables:
    the powertrain's parameters and the controller weights ``driver.*``
    (:class:`~ptctrl.controllers.DriverGains`), ``shift.*``, ``lockup.*`` and
    ``calibration.*``. Outputs: the KPIs of :class:`~ptctrl.powertrain.CycleKpis` except
    the wall-clock figures (so that tables are reproducible).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

from ptctrl.errors import PtctrlError
from ptctrl.sweep.results import STATUS_COLUMNS
from ptctrl.sweep.spec_types import SweepSpecError

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

    from ptctrl.plant.plant import Plant

_Dataclass = TypeVar("_Dataclass", bound="DataclassInstance")


@dataclass(frozen=True)
class TaskVariable:
    """A variable a task accepts: its SI unit (``None``: no unit conversion) and a doc."""

    unit: str | None
    doc: str = ""


class SweepTask:
    """Base of the sweep tasks: validated options, variables, outputs, ``evaluate``.

    Parameters
    ----------
    options
        The spec's ``[options]`` table.
    source
        Spec file name for error messages.

    Raises
    ------
    SweepSpecError
        Unknown or invalid options (naming ``[options] <key>`` and the file).
    """

    #: Task name used in specs.
    name: ClassVar[str] = ""
    #: Known options and their defaults.
    option_defaults: ClassVar[dict[str, Any]] = {}
    #: Options that may name a file (resolved against the spec's folder).
    path_options: ClassVar[tuple[str, ...]] = ()

    def __init__(self, options: Mapping[str, Any], source: str = "<sweep spec>") -> None:
        self.source = source
        for key in options:
            if key not in self.option_defaults:
                import difflib

                close = difflib.get_close_matches(key, list(self.option_defaults), n=3)
                hint = f" (did you mean {', '.join(close)}?)" if close else ""
                raise SweepSpecError(
                    f"{source}: [options] unknown option '{key}' of task '{self.name}'{hint}; "
                    f"known: {', '.join(self.option_defaults) or 'none'}"
                )
        self.options = {**self.option_defaults, **options}

    @classmethod
    def resolve_paths(cls, options: dict[str, Any], base: Path) -> dict[str, Any]:
        """Options with relative file names of :attr:`path_options` made absolute
        against ``base`` (when such a file exists there)."""
        out = dict(options)
        for key in cls.path_options:
            value = out.get(key)
            if isinstance(value, str) and not Path(value).is_absolute():
                candidate = base / value
                if candidate.is_file():
                    out[key] = str(candidate.resolve())
        return out

    def variables(self) -> dict[str, TaskVariable]:
        """Variables a case may set, by name."""
        raise NotImplementedError

    def outputs(self) -> tuple[str, ...]:
        """Output columns, in table order."""
        raise NotImplementedError

    def evaluate(self, values: Mapping[str, float]) -> dict[str, float]:
        """Outputs of one case (``values``: variables by name, SI)."""
        raise NotImplementedError

    # -- option helpers ---------------------------------------------------------------------
    def _error(self, key: str, message: str) -> SweepSpecError:
        return SweepSpecError(f"{self.source}: [options] {key}: {message}")

    def _float(self, key: str, *, positive: bool = False) -> float:
        value = self.options[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self._error(key, f"must be a number, not {value!r}")
        value = float(value)
        if not math.isfinite(value) or (positive and value <= 0.0):
            raise self._error(key, f"must be {'positive and ' if positive else ''}finite")
        return value

    def _str(self, key: str, choices: Sequence[str] | None = None) -> str:
        value = self.options[key]
        if not isinstance(value, str):
            raise self._error(key, f"must be a string, not {value!r}")
        if choices is not None and value not in choices:
            raise self._error(key, f"{value!r} is not one of {', '.join(choices)}")
        return value

    def _table(self, key: str) -> dict[str, Any]:
        value = self.options[key]
        if not isinstance(value, Mapping):
            raise self._error(key, f"must be a table, not {value!r}")
        return _flatten(value)

    def _names(self, key: str) -> list[str] | None:
        value = self.options[key]
        if value is None:
            return None
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise self._error(key, f"must be a list of names, not {value!r}")
        return list(value)


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested TOML tables of dotted keys as one level of ``"a.b.c"`` keys."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        if isinstance(value, Mapping):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _plant_variables(plant: Plant) -> dict[str, TaskVariable]:
    return {
        p.path: TaskVariable(p.unit, p.declaration.doc or "plant parameter")
        for p in plant.parameters
    }


class ConverterCharacteristicTask(SweepTask):
    """Stall TR and K, coupling point and peak efficiency of the converter per case."""

    name = "converter-characteristic"
    option_defaults: ClassVar[dict[str, Any]] = {
        "w_p": 200.0,
        "speed_ratios": None,
        "friction": "deur",
        "reverse_angles": "physical",
        "tol": 1e-9,
    }
    OUTPUTS = (
        "stall_torque_ratio",
        "stall_capacity_factor",
        "coupling_point",
        "peak_efficiency",
        "peak_efficiency_speed_ratio",
    )

    def __init__(self, options: Mapping[str, Any], source: str = "<sweep spec>") -> None:
        super().__init__(options, source)
        from ptctrl.plant.converter.benches import converter_between_torque_sources

        self.w_p = self._float("w_p", positive=True)
        self.tol = self._float("tol", positive=True)
        self.friction = self._str("friction", ("deur", "hrovat_tobler"))
        self.reverse_angles = self._str("reverse_angles", ("physical", "thesis"))
        ratios = self.options["speed_ratios"]
        if ratios is not None:
            if not isinstance(ratios, list) or not ratios:
                raise self._error("speed_ratios", "must be a non-empty list of speed ratios")
            for value in ratios:
                if isinstance(value, bool) or not isinstance(value, int | float):
                    raise self._error("speed_ratios", f"{value!r} is not a number")
            ratios = [float(v) for v in ratios]
        self.speed_ratios = ratios
        self.plant = converter_between_torque_sources(
            friction=self.friction, reverse_angles=self.reverse_angles
        )

    def variables(self) -> dict[str, TaskVariable]:
        out = _plant_variables(self.plant)
        out["w_p"] = TaskVariable("rad/s", "pump speed held at every speed ratio")
        return out

    def outputs(self) -> tuple[str, ...]:
        return self.OUTPUTS

    def evaluate(self, values: Mapping[str, float]) -> dict[str, float]:
        from ptctrl.analysis.converter_characteristic import converter_characteristic

        params = {k: v for k, v in values.items() if k != "w_p"}
        ch = converter_characteristic(
            params,
            self.speed_ratios,
            w_p=float(values.get("w_p", self.w_p)),
            friction=self.friction,
            reverse_angles=self.reverse_angles,
            tol=self.tol,
        )
        return {name: float(getattr(ch, name)) for name in self.OUTPUTS}


def _build_plant(kind: str, variant: str, engine: str) -> tuple[Plant, dict[str, float]]:
    """The task plant and its base parameter values (the powertrain's data files)."""
    if kind == "converter":
        from ptctrl.plant.converter.benches import converter_between_torque_sources

        return converter_between_torque_sources(variant=variant), {}
    from ptctrl.powertrain import build_powertrain, default_parameters

    return build_powertrain(engine, converter_variant=variant), default_parameters(engine).to_dict()


class OperatingPointTask(SweepTask):
    """A steady state of the converter bench or the powertrain per case."""

    name = "operating-point"
    option_defaults: ClassVar[dict[str, Any]] = {
        "plant": "converter",
        "variant": "hybrid",
        "engine": "mvem",
        "modes": {},
        "hold": {},
        "free": [],
        "guess": {},
        "steady": None,
        "outputs": None,
        "tol": 1e-9,
    }
    PLANTS = ("converter", "powertrain")

    def __init__(self, options: Mapping[str, Any], source: str = "<sweep spec>") -> None:
        super().__init__(options, source)
        from ptctrl.linearize.operating_point import TrimProblem

        kind = self._str("plant", self.PLANTS)
        variant = self._str("variant", ("hybrid", "smooth"))
        engine = self._str("engine")
        self.tol = self._float("tol", positive=True)
        modes = {k: str(v) for k, v in self._table("modes").items()}
        self.hold = {}
        for key, value in self._table("hold").items():
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise self._error("hold", f"{key}: {value!r} is not a number")
            self.hold[key] = float(value)
        self.guess = {}
        for key, value in self._table("guess").items():
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise self._error("guess", f"{key}: {value!r} is not a number")
            self.guess[key] = float(value)
        free = self._names("free") or []
        steady = self._names("steady")
        try:
            self.plant, self.base = _build_plant(kind, variant, engine)
            self.problem = TrimProblem(
                self.plant, modes=modes, fix=list(self.hold), free=free, steady=steady
            )
        except PtctrlError as exc:
            raise SweepSpecError(f"{source}: [options] {exc}") from None
        dae = self.problem.dae
        available = {*dae.x_names, *dae.z_names, *dae.u_names, *dae.y_names, *dae.signal_names}
        outputs = self._names("outputs")
        if outputs is None:
            outputs = list(self.problem.unknown_names)
        for name in outputs:
            if name not in available:
                raise self._error("outputs", f"'{name}' is not a signal of mode {dae.mode}")
            if name in ("residual", "case", *STATUS_COLUMNS):
                raise self._error("outputs", f"'{name}' is a reserved column name")
        self.signal_outputs = tuple(outputs)

    def variables(self) -> dict[str, TaskVariable]:
        out = _plant_variables(self.plant)
        for name in self.hold:
            out[name] = TaskVariable(self.plant.unit_of(name), "held state or input")
        return out

    def outputs(self) -> tuple[str, ...]:
        return (*self.signal_outputs, "residual")

    def evaluate(self, values: Mapping[str, float]) -> dict[str, float]:
        held = dict(self.hold)
        params = dict(self.base)
        for name, value in values.items():
            if name in held:
                held[name] = float(value)
            else:
                params[name] = float(value)
        p = self.plant.parameter_vector(params, source="sweep case")
        point = self.problem.solve(held, p, self.guess, self.tol)
        out = {name: float(point[name]) for name in self.signal_outputs}
        out["residual"] = float(point.residual)
        return out


def _with_floats(obj: _Dataclass, values: Mapping[str, float]) -> _Dataclass:
    """``obj`` with the float fields named in ``values`` replaced.

    The names come from :func:`_controller_fields` (the fields with a float default), so
    each value lands in a float field; a dataclass's other fields (ShiftSchedule's gear
    tuples, its ints and flags) are left as they are.
    """
    return dataclasses.replace(obj, **values)


def _controller_fields() -> dict[str, tuple[type, tuple[str, ...]]]:
    from ptctrl.controllers import DriverGains, EngineCalibration, LockupSchedule, ShiftSchedule

    groups: dict[str, tuple[type, tuple[str, ...]]] = {}
    for prefix, cls in (
        ("driver", DriverGains),
        ("shift", ShiftSchedule),
        ("lockup", LockupSchedule),
        ("calibration", EngineCalibration),
    ):
        names = tuple(
            f.name
            for f in dataclasses.fields(cls)
            if not f.name.startswith("_") and isinstance(f.default, float)
        )
        groups[prefix] = (cls, names)
    return groups


class CycleTask(SweepTask):
    """KPIs of a drive-cycle run with parameter and controller-weight overrides."""

    name = "cycle"
    option_defaults: ClassVar[dict[str, Any]] = {
        "cycle": "udds",
        "start": 0.0,
        "duration": None,
        "engine": "mvem",
        "dt": 0.1,
        "rtol": 1e-6,
        "atol": 1e-8,
    }
    path_options = ("cycle",)
    OUTPUTS = (
        "distance_km",
        "fuel_g",
        "fuel_l_per_100km",
        "speed_rms_error_kmh",
        "speed_max_error_kmh",
        "within_2kmh_fraction",
        "shifts",
        "jerk_rms_m_s3",
        "energy_balance_residual",
    )
    #: Units of the controller weights that have an SI unit (the others take none).
    CONTROLLER_UNITS: ClassVar[dict[str, str]] = {
        "driver.preview_s": "s",
        "driver.force_full_pedal": "N",
        "driver.brake_force_full": "N",
        "driver.coast_force": "N",
        "shift.min_dwell_s": "s",
        "lockup.capacity": "N*m",
        "calibration.spark_offset": "rad",
        "calibration.egr_area": "m^2",
    }

    def __init__(self, options: Mapping[str, Any], source: str = "<sweep spec>") -> None:
        super().__init__(options, source)
        from ptctrl.cycles import load_cycle
        from ptctrl.powertrain import ENGINES, build_powertrain

        engine = self._str("engine", ENGINES)
        self.engine = engine
        self.dt = self._float("dt", positive=True)
        self.rtol = self._float("rtol", positive=True)
        self.atol = self._float("atol", positive=True)
        start = self._float("start")
        cycle_name = self._str("cycle")
        try:
            cycle = load_cycle(cycle_name)
            if self.options["duration"] is not None or start != 0.0:
                duration = (
                    self._float("duration", positive=True)
                    if self.options["duration"] is not None
                    else cycle.duration - start
                )
                cycle = cycle.segment(start, duration)
        except PtctrlError as exc:
            raise SweepSpecError(f"{source}: [options] cycle: {exc}") from None
        self.cycle = cycle
        self.plant = build_powertrain(engine)
        self.groups = _controller_fields()

    def variables(self) -> dict[str, TaskVariable]:
        out = _plant_variables(self.plant)
        for prefix, (cls, names) in self.groups.items():
            for name in names:
                path = f"{prefix}.{name}"
                out[path] = TaskVariable(
                    self.CONTROLLER_UNITS.get(path), f"{cls.__name__}.{name} (controller)"
                )
        return out

    def outputs(self) -> tuple[str, ...]:
        return self.OUTPUTS

    def evaluate(self, values: Mapping[str, float]) -> dict[str, float]:
        from ptctrl.powertrain import baseline_controller, default_parameters, run_cycle
        from ptctrl.sim import SolverOptions

        params: dict[str, float] = {}
        overrides: dict[str, dict[str, float]] = {prefix: {} for prefix in self.groups}
        for name, value in values.items():
            prefix, _, rest = name.partition(".")
            if prefix in self.groups and rest in self.groups[prefix][1]:
                overrides[prefix][rest] = float(value)
            else:
                params[name] = float(value)
        merged = default_parameters(self.engine, params)
        base = baseline_controller(self.cycle, merged)
        controller = dataclasses.replace(
            base,
            gains=_with_floats(base.gains, overrides["driver"]),
            shift=_with_floats(base.shift, overrides["shift"]),
            lockup=(
                _with_floats(base.lockup, overrides["lockup"]) if base.lockup is not None else None
            ),
            calibration=_with_floats(base.calibration, overrides["calibration"]),
        )
        run = run_cycle(
            self.cycle,
            params=params,
            engine=self.engine,
            controller=controller,
            plant=self.plant,
            dt=self.dt,
            options=SolverOptions(rtol=self.rtol, atol=self.atol),
        )
        kpis = run.kpis.to_dict()
        return {name: float(kpis[name]) for name in self.OUTPUTS}


#: Tasks by name.
TASKS: dict[str, type[SweepTask]] = {
    ConverterCharacteristicTask.name: ConverterCharacteristicTask,
    OperatingPointTask.name: OperatingPointTask,
    CycleTask.name: CycleTask,
}

#: Other names of tasks.
TASK_ALIASES = {"trim": OperatingPointTask.name}

_TASK_CACHE: dict[tuple[str, str], SweepTask] = {}


def make_task(name: str, options: Mapping[str, Any], *, source: str = "<sweep spec>") -> SweepTask:
    """The task ``name`` with ``options``, built once per process and cached.

    Raises
    ------
    SweepSpecError
        Unknown task or invalid options.
    """
    name = TASK_ALIASES.get(name, name)
    if name not in TASKS:
        raise SweepSpecError(f"{source}: task: unknown task '{name}'; known: {', '.join(TASKS)}")
    key = (name, json.dumps(options, sort_keys=True, default=str))
    if key not in _TASK_CACHE:
        _TASK_CACHE[key] = TASKS[name](options, source)
    return _TASK_CACHE[key]
