"""The fixed-step ROS2 path (``method="rosenbrock"``) and the deferred compile of modes.

Accuracy is pinned against a tight-tolerance CVODES run of the mean-value powertrain
(``data/mvem_wltc120_tight.json``); the deferred compile against the cache folder: only
modes that took ``jit_after_steps`` steps are compiled (in the foreground or by the
background compiler, ROS2 substeps and CVODES integrators alike), with the same numbers,
and a second run writes nothing.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ptctrl import cache
from ptctrl.cycles import load_cycle
from ptctrl.errors import SimulationError
from ptctrl.powertrain import build_powertrain, run_cycle, solver_defaults
from ptctrl.sim import SolverOptions, simulate

REFERENCE = Path(__file__).parent / "data" / "mvem_wltc120_tight.json"
#: the settings of the fast path (benchmarks/bench_mean_value_wltc.py), without the compile
ROS2 = replace(solver_defaults("mvem"), method="rosenbrock", max_substep=1e-2)


@pytest.fixture(scope="module")
def plant():
    return build_powertrain()


def _kpis(plant, options, duration: float = 120.0):
    return run_cycle(load_cycle("wltc").segment(0.0, duration), plant=plant, options=options).kpis


def test_ros2_is_second_order_on_a_two_mass_shaft(two_mass_shaft) -> None:
    plant, params = two_mass_shaft(damping=2.0)
    period = 2 * np.pi / np.sqrt(1000.0 * 2.5 / 1.0)
    run = dict(params=params, inputs={"T.tau": 3.0}, t_final=3 * period, x0={"J1.w": 1.0})
    exact = simulate(plant, dt=period / 4, options=SolverOptions(1e-12, 1e-12), **run)
    errors = []
    for n in (200, 400):
        options = SolverOptions(method="rosenbrock", max_substep=period / n)
        res = simulate(plant, dt=period / 4, options=options, **run)
        errors.append(np.max(np.abs(res["J1.w"] - exact["J1.w"])))
    # halving the substep quarters the error (second order), give or take the constant
    assert 3.5 < errors[0] / errors[1] < 4.5
    assert errors[1] < 3e-3  # of a 1 rad/s swing, at 400 substeps per period


def test_ros2_agrees_with_the_tight_reference_within_half_a_percent(plant) -> None:
    ref = json.loads(REFERENCE.read_text())
    runs = {name: _kpis(plant, o) for name, o in (("ros2", ROS2), ("bdf", solver_defaults()))}
    for k in runs.values():
        assert k.fuel_g == pytest.approx(ref["fuel_g"], rel=5e-3)
        assert k.speed_rms_error_kmh == pytest.approx(ref["speed_rms_error_kmh"], rel=5e-3)
        assert k.shifts == ref["shifts"]
    # fixed steps: the energy balance closes to the scheme's truncation error (measured
    # 2.6e-5 at 5 ms substeps, 5e-5 at 10 ms) instead of CVODES's 1e-8
    assert abs(runs["bdf"].energy_balance_residual) < 1e-6
    assert abs(runs["ros2"].energy_balance_residual) < 2e-4


@pytest.mark.slow
def test_the_tight_reference_is_what_cvodes_gives(plant) -> None:
    ref = json.loads(REFERENCE.read_text())
    k = _kpis(plant, replace(solver_defaults("mvem"), rtol=1e-10, atol=1e-12))
    assert k.fuel_g == pytest.approx(ref["fuel_g"], rel=1e-8)
    assert k.speed_rms_error_kmh == pytest.approx(ref["speed_rms_error_kmh"], rel=1e-8)


def _listing(folder: Path) -> dict[str, tuple[int, int]]:
    return {p.name: (p.stat().st_size, p.stat().st_mtime_ns) for p in folder.rglob("*")}


@pytest.mark.skipif(not cache.compiler_available(), reason="no C compiler")
@pytest.mark.parametrize("background", [False, True], ids=["foreground", "background"])
@pytest.mark.parametrize("method", ["rosenbrock", "bdf"])
def test_only_modes_that_earned_it_are_compiled_with_the_same_numbers(
    method: str, background: bool, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("PTCTRL_CACHE_DIR", str(tmp_path))
    cache.clear_cache()  # and forget the libraries an earlier case loaded from its folder
    plant = build_powertrain()  # its own step counts
    vm = ROS2 if method == "rosenbrock" else solver_defaults("mvem")
    plain = _kpis(plant, vm, duration=20.0)
    steps = sorted(t.steps for t in plant.solver_cache(("simulator", vm)).values())
    assert len(steps) >= 3  # several modes,
    assert steps[-1] > steps[-2]  # one of them the busiest
    jit = replace(
        vm, jit=True, jit_after_steps=steps[-1], jit_flags=("-O0",), jit_background=background
    )
    first = _kpis(plant, jit, duration=20.0)
    cache.finish_background()
    entries = sorted(p.suffix for p in tmp_path.iterdir() if p.is_file())
    # the busiest mode only: its ROS2 substep or CVODES integrator, its guard observation;
    # in the background the SX functions as shared libraries, the integrator as the
    # foreground keeps it
    expected = {
        ("rosenbrock", False): [".casadi", ".casadi"],
        ("rosenbrock", True): [".so", ".so"],
        ("bdf", False): [".casadi", ".casadi"],
        ("bdf", True): [".casadi", ".so"],
    }
    assert entries == expected[method, background]
    assert not [p for p in tmp_path.iterdir() if p.is_dir()]  # no build folder left
    for a, b in ((first.fuel_g, plain.fuel_g), (first.jerk_rms_m_s3, plain.jerk_rms_m_s3)):
        assert a == pytest.approx(b, rel=1e-12, abs=0.0)
    before = _listing(tmp_path)
    again = _kpis(build_powertrain(), jit, duration=20.0)  # a new plant: loads, compiles nothing
    cache.finish_background()
    assert _listing(tmp_path) == before
    assert again.fuel_g == pytest.approx(first.fuel_g, rel=1e-12, abs=0.0)


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("method", "rk4"),
        ("max_substep", 0.0),
        ("max_substep", float("nan")),
        ("jit_after_steps", -1),
    ],
)
def test_bad_settings_are_named(option: str, value: object) -> None:
    with pytest.raises(SimulationError, match=f"SolverOptions.{option}"):
        SolverOptions(**{option: value})
