"""The package's layers: every softarm module imports only modules of layers below its own, and
none is longer than :data:`MAX_LINES`."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

LAYERS = (
    {"atomic", "config", "streams", "metrics", "stats", "significance", "paper_data"},
    {"budgets", "configfile", "sim", "tracking", "lake"},
    {"envs"},
    {"rl"},
    {"evaluation", "layout", "configcheck"},
    {"report", "physics_study", "publish", "progress", "bench"},
    {"regeneration"},
    {"commands"},
    {"cli"},
)
"""Bottom to top. A unit is a top-level module or subpackage of softarm."""

MAX_LINES = 350
"""The longest a module under softarm/ may be: past it, it is split along a seam."""

LAYER_OF = {unit: level for level, units in enumerate(LAYERS) for unit in units}


def unit_of(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def softarm_imports(path: Path) -> set[str]:
    """The softarm modules ``path`` imports, at its top or inside a function alike."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            base = node.module
            names |= {f"{base}.{alias.name}" for alias in node.names} if base == "softarm" else {base}
    return {name for name in names if name.split(".")[0] == "softarm" and name != "softarm"}


MODULES = sorted(
    path for path in (ROOT / "softarm").rglob("*.py") if path.name != "__init__.py" or path.parent.name != "softarm"
)


def test_every_unit_has_a_layer():
    units = {unit_of(".".join(path.relative_to(ROOT).with_suffix("").parts)) for path in MODULES}
    assert units == set(LAYER_OF), (
        f"not in LAYERS: {sorted(units - set(LAYER_OF))}; gone: {sorted(set(LAYER_OF) - units)}"
    )


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT / "softarm")))
def test_imports_point_down(path):
    unit = unit_of(".".join(path.relative_to(ROOT).with_suffix("").parts))
    upward = sorted(
        name for name in softarm_imports(path) if unit_of(name) != unit and LAYER_OF[unit_of(name)] >= LAYER_OF[unit]
    )
    assert not upward, f"{path.relative_to(ROOT)} (layer {LAYER_OF[unit]}) imports {upward}"


def test_an_upward_import_is_caught(tmp_path):
    module = tmp_path / "probe.py"
    module.write_text("def f():\n    from softarm.rl.rundir import RunDir\n")
    assert {unit_of(name) for name in softarm_imports(module)} == {"rl"}
    assert LAYER_OF["rl"] > LAYER_OF["tracking"]


def test_no_module_is_longer_than_max_lines():
    long = {
        str(path.relative_to(ROOT)): lines
        for path in sorted((ROOT / "softarm").rglob("*.py"))
        if (lines := len(path.read_text().splitlines())) > MAX_LINES
    }
    assert not long, f"modules over {MAX_LINES} lines (split each along a seam): " + ", ".join(
        f"{name} ({lines} lines)" for name, lines in long.items()
    )
