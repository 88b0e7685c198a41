"""The corpus of bad scripts in bad/: each one's diagnostics against its golden files.

`NAME.expected` holds the concise form; `NAME.human` (for a few) the full code frame.
Regenerate after an intended change with ROBOLANG_UPDATE_GOLDENS=1 and review the diff;
a missing golden fails, it is never written silently.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from lang.compiler import compile_file
from lang.render import render

from langtest_support import assert_spans_inside

BAD = Path(__file__).parent / "bad"
UPDATE = os.environ.get("ROBOLANG_UPDATE_GOLDENS") == "1"
HUMAN = {"undefined_name", "duplicate_position", "error_in_loop_call", "syntax_unclosed_repeat",
         "wrong_kind", "include_cycle_a", "tabs", "syntax_multiple", "recursion_indirect"}
SCRIPTS = sorted(p.stem for p in BAD.glob("*.robot"))


def _compile(name: str, monkeypatch):
    monkeypatch.chdir(BAD)  # so file names in the output are stable and relative
    return compile_file(f"{name}.robot")


def _compare(actual: str, golden: Path) -> None:
    if UPDATE:
        golden.write_text(actual, encoding="utf-8")
        return
    assert golden.exists(), f"missing golden {golden.name}; run with ROBOLANG_UPDATE_GOLDENS=1"
    assert actual == golden.read_text(encoding="utf-8")


@pytest.mark.parametrize("name", SCRIPTS)
def test_concise_golden(name, monkeypatch):
    result = _compile(name, monkeypatch)
    assert result.diagnostics, "every script in bad/ must produce a diagnostic"
    assert result.program is None or not any(d.is_error for d in result.diagnostics)
    assert not any(d.code == "E999" for d in result.diagnostics)
    assert_spans_inside(result)
    _compare(render(result.diagnostics, result.sources, format="concise"),
             BAD / f"{name}.expected")


@pytest.mark.parametrize("name", sorted(HUMAN))
def test_human_golden(name, monkeypatch):
    result = _compile(name, monkeypatch)
    _compare(render(result.diagnostics, result.sources, format="human"), BAD / f"{name}.human")


def test_every_golden_has_a_script():
    stems = set(SCRIPTS)
    orphans = [p.name for p in BAD.iterdir() if p.suffix in (".expected", ".human")
               and p.stem not in stems]
    assert not orphans
