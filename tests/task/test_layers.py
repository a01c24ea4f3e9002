"""The layers: data flows robot -> motion -> task -> sim/kinematic and report; only lattebot/sim
imports MuJoCo; no module in lattebot/ grows past about 600 lines."""

import ast
from pathlib import Path

import lattebot

ROOT = Path(lattebot.__file__).resolve().parent
LOWER = ("robot", "motion", "latte", "task", "kinematic")
#: Modules owned elsewhere that are still above the line budget (tracked in their own issues).
OVER_BUDGET_ELSEWHERE = {"robot/_fast.py"}


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


def test_only_the_sim_package_imports_mujoco():
    bad = [str(p.relative_to(ROOT)) for p in ROOT.rglob("*.py")
           if p.parent.name != "sim" and any(m == "mujoco" or m.startswith("mujoco.") for m in _imports(p))]
    assert not bad, bad


def test_lower_layers_never_import_a_backend():
    bad = []
    for layer in LOWER:
        for p in (ROOT / layer).rglob("*.py"):
            for m in _imports(p):
                if m.startswith("lattebot.sim") or (layer != "kinematic" and m.startswith("lattebot.kinematic")):
                    bad.append(f"{p.relative_to(ROOT)} imports {m}")
    assert not bad, bad


def test_the_recipe_talks_to_a_cell_not_to_a_simulator():
    for p in (ROOT / "task").glob("*.py"):
        assert not any(m.startswith(("lattebot.sim", "mujoco")) for m in _imports(p)), p


def test_modules_stay_under_about_600_lines():
    long = {str(p.relative_to(ROOT)): n for p in ROOT.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 620}
    assert set(long) <= OVER_BUDGET_ELSEWHERE, long
