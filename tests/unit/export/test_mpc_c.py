"""The exported MPC step (ptctrl.export.mpc_c): what it builds, and that its condensed QP is
the real-time iteration's QP.

The comparison of the generated C with the Python step over recorded closed-loop states
is not here yet: CasADi 3.8's qrqp (the QP solver that generates as C) stalls in its
active-set iterations on many of the recorded QPs (see the module and the session report).
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from ptctrl.errors import PtctrlError
from ptctrl.export.mpc_c import export_mpc, rti_step_function
from ptctrl.mpc.receding_horizon import RecedingHorizon


def test_shift_mpc_is_refused_with_one_line():
    with pytest.raises(PtctrlError, match="only throttle-mpc is exported"):
        export_mpc("unused", controller="shift-mpc")
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "ptctrl",
            "export",
            "mpc",
            "--controller",
            "shift-mpc",
            "--out",
            "x",
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 1
    assert len(proc.stderr.strip().splitlines()) == 1


def test_condensed_qp_reproduces_the_sparse_rti_step(monkeypatch):
    """The step's condensed QP (states eliminated through the linearised gaps), solved by
    qpOASES in CasADi's VM, gives the sparse RTI's (rti-hpipm's) new iterate on states
    recorded from a closed loop (UDDS from 30 s, 3 s): condensing changes the QP's form,
    not its solution (both QPs strictly convex in the inputs). Bound: 1e-6 absolute on
    the scaled iterate (O(1) entries; HPIPM's own tolerance is about 1e-8)."""
    import ptctrl.evaluation.runner as runner
    from ptctrl.cycles import load_cycle

    records: list[tuple[str, np.ndarray, np.ndarray, np.ndarray | None]] = []
    made: dict[str, object] = {}
    make = runner.make_controller

    def recording(name, ctx):
        ctrl = make(name, ctx)
        ctrl.receding_horizon.observers.append(
            lambda v, w0, p, lam: records.append((v, w0.copy(), p.copy(), lam))
        )
        made["ctrl"] = ctrl
        return ctrl

    monkeypatch.setattr(runner, "make_controller", recording)
    runner.run_closed_loop("throttle-mpc", load_cycle("udds"), start=30.0, duration=3.0)
    rh: RecedingHorizon = made["ctrl"].receding_horizon  # type: ignore[attr-defined]
    assert len(records) >= 25
    steps = {}
    worst = 0.0
    for v, w0, p, lam in records:
        var = rh.variant(v)
        tr = var.tr
        if v not in steps:
            steps[v] = rti_step_function(tr, f"check_{v}", "qpoases")
        ref = var.solver.solve(w0, p, lam)
        assert ref.success
        P = tr.stage_parameters(p).T
        out = [np.array(o).ravel() for o in steps[v](p[: tr.nX], P, w0, np.zeros(tr.N * tr.nh))]
        worst = max(worst, float(np.max(np.abs(out[1] - ref.w))))
    assert worst <= 1e-6, worst
