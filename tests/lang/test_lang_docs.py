"""The documentation stays true: every code documented, every example in language.md parses."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from lang.codes import CODES

from langtest_support import compile_text

DOCS = Path(__file__).resolve().parents[2] / "docs"
PRELUDE = ("POS pick = XYZPR(350, 0, 50, -90, 0)\nPOS west = XYZPR(290, 0, 150, -90, 0)\n"
           "POS north = XYZPR(350, 60, 150, -90, 0)\nPOS a = XYZPR(300, 0, 150, -90, 0)\n"
           "POS b = XYZPR(400, 0, 150, -90, 0)\nJPOS park = JOINTS(0, 90, -90, -90, 0)\n"
           "PROC home_all\n  HOME\nEND\n")


STATIONS = "PROC place(target, clear)\n  MOVES OFFS(target, 0, 0, clear)\nEND\n"


def _blocks(name: str) -> list[str]:
    return re.findall(r"```\n(.*?)```", (DOCS / name).read_text(encoding="utf-8"), re.S)


@pytest.mark.parametrize("code", sorted(CODES))
def test_every_code_is_documented(code):
    assert code in (DOCS / "diagnostics.md").read_text(encoding="utf-8")


def test_language_examples_compile():
    blocks = [b for b in _blocks("language.md") if ":=" not in b]
    assert len(blocks) > 10
    for block in blocks:
        own = {m for m in re.findall(r"^\s*(?:POS|JPOS|PROC)\s+(\w+)", block, re.M)}
        prelude = "".join(line + "\n" for line in _prelude_lines() if _defines(line) not in own)
        result = compile_text(prelude + block, {"stations.robot": STATIONS})
        errors = [d for d in result.diagnostics if d.is_error]
        assert not errors, (block, errors)


def _prelude_lines():
    lines = PRELUDE.splitlines()
    return [l for l in lines if not l.startswith(("PROC", "  HOME", "END"))] + \
        ["PROC home_all\n  HOME\nEND"]


def _defines(line: str) -> str:
    match = re.match(r"(?:POS|JPOS|PROC)\s+(\w+)", line)
    return match.group(1) if match else ""
