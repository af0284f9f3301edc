"""Fast representatives of the slow multi-cycle powertrain acceptance tests.

``test_multicycle_launch.py`` (the 20 s WOT launch against the mean-value car) and
``test_multicycle_closed_loop.py`` (15 s of UDDS under each controller, the command line)
run in the slow selection. The same checks on a few seconds run here, in the default
selection, so that every acceptance point of the crank-angle powertrain is checked by CI's
default run too: a 2.5 s launch (the 1-2 shift, the speed at 2 s), 3 s of UDDS around the
first pull-away and 2 s of it on the command line.
"""

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from ptctrl.analysis.torque_ripple import ripple_by_gear
from ptctrl.controllers import PedalProfile
from ptctrl.controllers.shift_schedule import ShiftSchedule
from ptctrl.cycles import load_cycle
from ptctrl.evaluation.runner import run_closed_loop
from ptctrl.powertrain import default_parameters, solver_defaults
from ptctrl.powertrain.scenarios import run_profile
from ptctrl.study.launch_multicycle import IDLE_RPM, RECORD_DT, agreement, sampled_speed

pytestmark = pytest.mark.integration

RPM = math.pi / 30
#: Long enough for the 1-2 shift (1.3 s) to complete and for the speed check at 2 s.
T_LAUNCH = 2.5
#: UDDS 19-22 s: idle, the brake released, the first 2.6 m/s of the pull-away.
SEGMENT = (19.0, 3.0)
#: The crank-angle plant's settings without JIT: on an empty compile cache a few seconds
#: visit dozens of mode combinations, each compiled for seconds (the slow tests compile
#: them once for 15-20 s runs); plain integrators cost less than compiling here.
PLAIN = replace(solver_defaults("multicycle"), jit=False)


@pytest.fixture(scope="module")
def launches():
    params = {"engine.w_idle": IDLE_RPM * RPM}
    return {
        engine: run_profile(
            PedalProfile(throttle=lambda _t: 1.0),
            T_LAUNCH,
            params=params,
            engine=engine,
            dt=0.1,
            record_dt=RECORD_DT if engine == "multicycle" else None,
            options=PLAIN if engine == "multicycle" else None,
        ).result
        for engine in ("mvem", "multicycle")
    }


def test_short_launch_agrees_with_the_mean_value_car(launches):
    a = agreement(launches["mvem"], launches["multicycle"], after_s=2.0)
    assert a["speed_max_deviation"] < 0.05
    assert abs(a["fuel_deviation"]) < 0.10
    for res in launches.values():
        assert abs(res.energy_balance().residual) < 0.01


def test_short_launch_ripple_shift_and_sampled_speed(launches):
    mc = launches["multicycle"]
    gear = np.array([float(g) for g in mc.mode("gearbox.gear")])
    table = ripple_by_gear(
        mc.t,
        mc["engine.theta"],
        mc["converter.pump.tau"],
        mc["converter.turbine.tau"],
        gear,
        mc["engine.w"],
    )
    assert {r.gear for r in table.rows} >= {1, 2}
    for row in table.rows:
        assert row.attenuation_db >= 10.0, row
    schedule = ShiftSchedule()
    schedule.reset(1)
    expected = []
    for t in np.arange(0.0, T_LAUNCH + 1e-9, 0.1):
        g = schedule.update(float(t), float(np.interp(t, mc.t, mc["vehicle.v"])))
        if g is not None:
            expected.append((round(float(t), 6), str(g)))
    shifts = [(round(e.t, 6), e.after) for e in mc.events if e.path == "gearbox.gear"]
    assert shifts == expected
    assert [g for _, g in shifts] == ["2"]
    locks = [e.t for e in mc.events if e.path == "gearbox.phase" and e.after == "engaged"]
    assert any(shifts[0][0] <= t < shifts[0][0] + 0.5 for t in locks)
    assert np.max(mc["engine.w"]) < default_parameters("mvem")["engine.w_limit"]
    sampled = sampled_speed(mc)
    changes = np.flatnonzero(np.diff(sampled) != 0) + 1
    assert len(changes) > 4 * T_LAUNCH
    err = np.abs(sampled[changes] - mc["engine.w"][changes]) / mc["engine.w"][changes]
    assert np.median(err) < 0.01


@pytest.mark.parametrize("controller", ["baseline", "throttle-mpc", "shift-mpc"])
def test_short_segment_runs_without_fallbacks_and_tracks(controller):
    cycle = load_cycle("udds").segment(*SEGMENT)
    run = run_closed_loop(controller, cycle, plant="multicycle", dt=0.1, solver_options=PLAIN)
    assert run.kpis.fallbacks == 0
    assert run.kpis.speed_rms_error_kmh < 2.0
    res = run.run.result
    assert np.all(res["engine.w"] < 6500 * RPM)
    assert res["vehicle.v"][-1] > 1.0  # the car pulled away


def test_cli_simulates_a_short_segment_with_the_multicycle_engine(capsys, tmp_path):
    from ptctrl.cli.main import main

    # 2 s of the idle before the pull-away: the modes the settling compiled
    argv = ["simulate", "--engine", "multicycle", "--cycle", "udds", "--json"]
    argv += ["--start", "15", "--duration", "2", "--out", str(tmp_path)]
    assert main(argv) == 0
    kpis = json.loads(capsys.readouterr().out)
    assert kpis["speed_rms_error_kmh"] < 2.0
    assert abs(kpis["energy_balance_residual"]) < 0.01
    assert (tmp_path / "cycle.png").stat().st_size > 0
