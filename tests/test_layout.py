"""The layout the package docstrings state (issue 12) is the layout the imports have: each
package's `__init__` says what it owns and, on a `May import:` line, which of our packages it
may import; every import of ours in its modules must be one of those."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OURS = ("kinematics", "lang", "runtime", "robolang")
SUBPACKAGES = ("runtime.cli", "runtime.sim", "runtime.controller", "runtime.lsp", "runtime.panel",
               "runtime.interpreter")
MOTION = "runtime.motion"  # part of the runtime core, and the one part a package may import alone
DOCUMENTED = ("kinematics", "runtime", MOTION, *SUBPACKAGES, "robolang")


def _unit(module: str) -> str:
    """The layer an imported module belongs to: a top-level package, a runtime subpackage,
    `runtime.motion`, or `runtime` for the rest of the runtime core (its top-level modules)."""
    parts = module.split(".")
    if parts[0] == "runtime" and ".".join(parts[:2]) in (*SUBPACKAGES, MOTION):
        return ".".join(parts[:2])
    return parts[0]


def _imports(package: str) -> set[tuple[str, str]]:
    """(file, imported module) for every import of ours in the package's own modules."""
    found = set()
    for path in sorted((ROOT / package.replace(".", "/")).glob("*.py")):
        here = package.split(".") if path.stem == "__init__" else [*package.split("."), path.stem]
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.ImportFrom):
                base = here[:-1] if path.stem != "__init__" else here
                base = base[:len(base) - node.level + 1] if node.level else []
                names = [".".join(base + ([node.module] if node.module else []))]
            elif isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            found |= {(path.name, n) for n in names if n.split(".")[0] in OURS}
    return found


def _allowed(package: str) -> tuple[str, set[str]]:
    import importlib

    doc = importlib.import_module(package).__doc__ or ""
    match = re.search(r"May import: (.+?)\.(?:\s|$)", " ".join(doc.split()))
    assert match, f"{package}: no `May import:` line in its docstring"
    text = match.group(1)
    allowed = {name for name in re.findall(r"[a-z]+(?:\.[a-z]+)?", text) if _unit(name) == name
               and name.split(".")[0] in OURS}
    if "runtime" in allowed or package == "runtime":  # the core includes the motion layer
        allowed.add(MOTION)
    return doc, allowed


@pytest.mark.parametrize("package", DOCUMENTED)
def test_package_docstring_says_what_it_owns_and_may_import(package):
    doc, allowed = _allowed(package)
    assert re.search(r"\bOwns[:,]", doc), f"{package}: the docstring does not say what it owns"
    allowed.add(package)
    wrong = sorted((f, m) for f, m in _imports(package) if _unit(m) not in allowed)
    assert not wrong, f"{package} may import {sorted(allowed)}, but imports {wrong}"


def test_the_interpreter_may_import_the_motion_layer_but_not_the_rest_of_the_core():
    """The rule can fail: what runtime.interpreter may import is narrower than `runtime`."""
    _, allowed = _allowed("runtime.interpreter")
    assert allowed == {"kinematics", "lang", MOTION}
    assert _unit("runtime.motion.planner") in allowed
    for other in ("runtime.run_result", "runtime.arm_state", "runtime.sim.simulator", "runtime.cli.main"):
        assert _unit(other) not in allowed, other


def test_nothing_of_ours_imports_robolang_but_itself():
    for package in ("kinematics", "lang", "runtime", *SUBPACKAGES):
        assert not [m for _, m in _imports(package) if m.split(".")[0] == "robolang"], package
