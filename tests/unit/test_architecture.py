"""The package's layering, checked on its import graph.

The README promises that layers import downwards only: the plant knows nothing of the
simulator, the simulator and the linearization nothing of control, the controllers nothing
of the evaluation harness, and nothing in the package imports the command line, the
``studies/`` scripts or the tests. No module imports another module's private (``_name``)
names either: what two modules share is public in the module that owns it.

The check is a walk over the abstract syntax trees of ``ptctrl/`` (every ``import`` and
``from … import``, also those inside functions and ``TYPE_CHECKING`` blocks, since a lazy
import is still a dependency). ``test_planted_*`` show that it fails on violations.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "ptctrl"

#: Base modules: below the plant, importable from anywhere.
BASE = frozenset({"", "errors", "units", "cache", "progress", "cycles", "data", "buffered"})

#: Which units (the first name under ``ptctrl.``) each unit may import, besides itself.
#: Read bottom-up, this is the README's architecture table.
ALLOWED: dict[str, frozenset[str]] = {
    "": frozenset(),  # ptctrl/__init__.py: the version only
    "errors": frozenset(),
    "units": frozenset({"errors"}),
    "cache": frozenset({"errors", "progress"}),
    "progress": frozenset({"errors"}),
    "buffered": frozenset(),
    "data": frozenset(),
    "cycles": frozenset({"errors", "units", "data"}),
    "plant": BASE,
    "sim": BASE | {"plant"},
    "linearize": BASE | {"plant"},
    "controllers": BASE | {"plant", "sim"},
    "sensors": BASE | {"plant", "sim", "controllers"},
    "powertrain": BASE | {"plant", "sim", "linearize", "controllers"},
    "mpc": BASE | {"plant", "sim", "linearize", "controllers", "powertrain"},
    "evaluation": BASE | {"plant", "sim", "linearize", "controllers", "powertrain", "mpc"},
    "analysis": BASE | {"plant", "sim", "linearize", "controllers", "powertrain"},
    "examples": BASE | {"plant", "sim", "linearize"},
    "export": BASE | {"plant", "sim", "linearize", "controllers", "powertrain", "mpc"},
}
#: Above the analyses: everything but the command line (and the demo for the others).
_BELOW_CLI = frozenset(ALLOWED) | {"reports", "sweep", "study"}
ALLOWED |= {
    "reports": _BELOW_CLI - {"reports", "sweep", "study"} | {"examples"},
    "sweep": _BELOW_CLI - {"sweep", "study"},
    "study": _BELOW_CLI - {"study"},
    "demo": _BELOW_CLI,
    "cli": _BELOW_CLI | {"demo"},
    "__main__": frozenset({"cli"}),
}

#: Top-level names outside the package that it must never import.
FORBIDDEN_OUTSIDE = ("studies", "tests", "benchmarks")


@dataclass(frozen=True)
class Violation:
    """One import that breaks the contract."""

    module: str
    line: int
    imported: str
    rule: str

    def __str__(self) -> str:
        return f"{self.module}:{self.line} imports {self.imported} ({self.rule})"


def module_name(path: Path, root: Path) -> str:
    """Dotted name of the module in ``path`` under the package folder ``root``."""
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def unit_of(module: str, package: str) -> str:
    """The layering unit of ``module``: the first name below the package, '' for the root."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == package else ""


def _absolute(node: ast.ImportFrom, module: str, is_package: bool) -> str:
    if not node.level:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[: len(base) - node.level + 1]
    return ".".join([*base, node.module] if node.module else base)


def check_imports(root: Path) -> list[Violation]:
    """Every import in the package folder ``root`` that breaks the layering or privacy rules."""
    package = root.name
    found: list[Violation] = []
    for path in sorted(root.rglob("*.py")):
        module = module_name(path, root)
        unit = unit_of(module, package)
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            targets: list[tuple[str, list[str]]] = []
            if isinstance(node, ast.Import):
                targets = [(alias.name, []) for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                source = _absolute(node, module, path.name == "__init__.py")
                targets = [(source, [alias.name for alias in node.names])]
            for imported, names in targets:
                top = imported.split(".")[0]
                if top in FORBIDDEN_OUTSIDE:
                    found.append(Violation(module, node.lineno, imported, "outside the package"))
                    continue
                if top != package:
                    continue
                target_unit = unit_of(imported, package)
                if target_unit not in {unit} | ALLOWED.get(unit, frozenset()):
                    rule = f"'{unit or package}' may not import '{target_unit}'"
                    found.append(Violation(module, node.lineno, imported, rule))
                for name in names:
                    private = name.startswith("_") and not name.startswith("__")
                    if private and imported != module:
                        found.append(
                            Violation(module, node.lineno, f"{imported}.{name}", "private name")
                        )
    return found


def test_every_unit_has_a_rule() -> None:
    units = {unit_of(module_name(p, PACKAGE), PACKAGE.name) for p in PACKAGE.rglob("*.py")}
    assert units <= set(ALLOWED), f"units without a layering rule: {sorted(units - set(ALLOWED))}"


def test_layers_import_downwards_only() -> None:
    violations = [v for v in check_imports(PACKAGE) if v.rule != "private name"]
    assert not violations, "\n".join(map(str, violations))


def test_no_module_imports_another_modules_private_names() -> None:
    violations = [v for v in check_imports(PACKAGE) if v.rule == "private name"]
    assert not violations, "\n".join(map(str, violations))


def _plant_package(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "ptctrl"
    for name, text in {"__init__.py": "", **files}.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return root


@pytest.mark.parametrize(
    ("files", "rule"),
    [
        # the plant reaching up into the simulator, even lazily inside a function
        (
            {
                "plant/__init__.py": "",
                "plant/engine.py": "def f():\n    from ptctrl.sim.compiled import cache_dir\n",
            },
            "'plant' may not import 'sim'",
        ),
        # the simulator importing control through a relative import
        (
            {"sim/__init__.py": "", "sim/loop.py": "from ..mpc import problem\n"},
            "'sim' may not import 'mpc'",
        ),
        # a controller reaching into the evaluation harness
        (
            {"mpc/__init__.py": "", "mpc/shift.py": "import ptctrl.evaluation.registry\n"},
            "'mpc' may not import 'evaluation'",
        ),
        # control reaching up into the analyses
        (
            {"mpc/__init__.py": "", "mpc/qs.py": "from ptctrl.analysis import x\n"},
            "'mpc' may not import 'analysis'",
        ),
        # anything but the entry point importing the command line
        (
            {"study/__init__.py": "", "study/run.py": "from ptctrl.cli import main\n"},
            "'study' may not import 'cli'",
        ),
        # the package importing the test tree or the studies
        ({"reports/__init__.py": "from tests.closed_loop import golden\n"}, "outside the package"),
        ({"demo.py": "import studies.tc_dyno\n"}, "outside the package"),
        # a private name of another module, relative or absolute
        (
            {
                "sweep/__init__.py": "",
                "sweep/spec.py": "from .entries import _hint\n",
                "sweep/entries.py": "def _hint(): ...\n",
            },
            "private name",
        ),
    ],
)
def test_planted_violation_is_caught(tmp_path: Path, files: dict[str, str], rule: str) -> None:
    violations = check_imports(_plant_package(tmp_path, files))
    assert [v.rule for v in violations] == [rule], violations


def test_planted_clean_package_passes(tmp_path: Path) -> None:
    files = {
        "plant/__init__.py": "from ptctrl.errors import PtctrlError\nfrom . import _own\n",
        "plant/_own.py": "",
        "errors.py": "",
        "sim/__init__.py": "from ptctrl.plant import PtctrlError\n",
        "mpc/__init__.py": "from ptctrl.sim import PtctrlError\nfrom ptctrl.powertrain import x\n",
        "powertrain/__init__.py": "x = 1\n",
        "cli/__init__.py": "from ptctrl.mpc import x\n",
        "__main__.py": "from ptctrl.cli import x\n",
    }
    assert check_imports(_plant_package(tmp_path, files)) == []
