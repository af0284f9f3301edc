"""The control-design notebooks of ``studies/notebooks/`` execute and draw figures.

Each notebook is kept as a jupytext percent-format ``.py`` file. The test converts it
with jupytext, executes it with nbclient in a fresh kernel with ``PTCTRL_QUICK=1`` (the
notebooks' quick settings) and asserts that no cell raised and that at least one cell
displayed an image. The notebooks run two at a time (one kernel per core), so the whole
module takes about half the sum of the notebooks' run times.
"""

from __future__ import annotations

import asyncio
import os
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

os.environ.setdefault("JUPYTER_PLATFORM_DIRS", "1")  # jupyter_core's path migration notice

jupytext = pytest.importorskip("jupytext")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOKS_DIR = Path(__file__).resolve().parents[1] / "studies" / "notebooks"
NOTEBOOKS = sorted(NOTEBOOKS_DIR.glob("*.py"))

#: Seconds one cell may take before the run counts as hung.
CELL_TIMEOUT_S = 300


def _kernel_env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}  # inline figures
    env["PTCTRL_QUICK"] = "1"
    return env


def _execute(path: Path, workdir: Path) -> tuple[object, float]:
    notebook = jupytext.read(path)
    client = nbclient.NotebookClient(
        notebook,
        timeout=CELL_TIMEOUT_S,
        kernel_name="python3",
        resources={"metadata": {"path": str(workdir)}},
    )
    t0 = time.perf_counter()
    try:
        # a private event loop per thread, closed afterwards (asyncio.run)
        asyncio.run(client.async_execute(env=_kernel_env(), cwd=str(workdir)))
    except Exception as exc:  # reported by the test of this notebook
        return exc, time.perf_counter() - t0
    return notebook, time.perf_counter() - t0


@pytest.fixture(scope="module")
def executed(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[object, float]]:
    workdir = tmp_path_factory.mktemp("notebooks")
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {p.stem: pool.submit(_execute, p, workdir) for p in NOTEBOOKS}
        return {name: f.result() for name, f in futures.items()}


def test_the_three_notebooks_exist() -> None:
    names = {p.stem for p in NOTEBOOKS}
    assert {"converter_damping_design", "throttle_mpc_tuning", "shift_mpc_vs_baseline"} <= names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_has_a_quick_parameter_cell(path: Path) -> None:
    notebook = jupytext.read(path)
    tagged = [c for c in notebook.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1, "one cell tagged 'parameters' (papermill's convention)"
    assert "PTCTRL_QUICK" in tagged[0].source
    assert "QUICK" in tagged[0].source


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_executes_and_draws(path: Path, executed: dict[str, tuple[object, float]]) -> None:
    result, seconds = executed[path.stem]
    if isinstance(result, Exception):
        pytest.fail(f"{path.name} failed after {seconds:.1f} s:\n{result}")
    outputs = [o for c in result.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    errors = [o for o in outputs if o.get("output_type") == "error"]
    assert not errors, errors
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert images, f"{path.name} displayed no figure"
