"""The one-way imports, read from the source (ast), so a wrong import fails here, not in review:
kinematics <- lang <- runtime.motion <- the rest of runtime."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: package -> the packages of ours it may import (itself included)
ALLOWED = {
    "kinematics": ("kinematics",),
    "lang": ("kinematics", "lang"),
    "runtime.motion": ("kinematics", "lang", "runtime.motion"),
}
OURS = ("kinematics", "lang", "runtime")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported(path: Path) -> set[str]:
    """Every module of ours `path` imports, relative imports resolved, lazy ones included."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{alias.name}" for alias in node.names)
    return {m for m in found if m.split(".")[0] in OURS}


def layer(module: str) -> str | None:
    for name in sorted(ALLOWED, key=len, reverse=True):
        if module == name or module.startswith(name + "."):
            return name
    return None


def within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


FILES = sorted(p for top in ("kinematics", "lang", "runtime") for p in (ROOT / top).rglob("*.py"))


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_flow_one_way(path):
    own = layer(module_name(path))
    if own is None:  # the rest of runtime may import everything below it
        return
    wrong = sorted(m for m in imported(path)
                   if not any(within(m, allowed) for allowed in ALLOWED[own])
                   )
    assert not wrong, f"{module_name(path)} ({own}) imports {wrong}"


def test_the_checker_sees_a_wrong_import(tmp_path, monkeypatch):
    """The rule can fail: a lang module importing the motion is caught."""
    fake = ROOT / "lang" / "_layer_probe.py"
    source = "def f():\n    from runtime.motion.check import check_source\n"
    monkeypatch.setattr(Path, "read_text", lambda self, encoding=None: source)
    assert "runtime.motion.check" in imported(fake)
    assert layer(module_name(fake)) == "lang"
    assert not any(within("runtime.motion.check", a) for a in ALLOWED["lang"])


def test_lang_imports_nothing_of_the_motion():
    lang = [p for p in FILES if module_name(p).startswith("lang")]
    assert lang and not any(m.startswith("runtime") for p in lang for m in imported(p))
