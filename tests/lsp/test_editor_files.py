"""The VS Code extension folder: manifest, grammar and the robolang/Robot Framework detection."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
VSCODE = ROOT / "editors" / "vscode"
NODE = shutil.which("node")


def manifest() -> dict:
    return json.loads((VSCODE / "package.json").read_text())


def test_the_manifest_never_claims_every_robot_file():
    (language,) = manifest()["contributes"]["languages"]
    assert language["id"] == "robolang"
    assert "extensions" not in language  # Robot Framework owns .robot too
    assert re.search(language["firstLine"], "# robolang")
    for path in (language["configuration"], manifest()["main"],
                 manifest()["contributes"]["grammars"][0]["path"]):
        assert (VSCODE / path).is_file(), path
    json.loads((VSCODE / "language-configuration.json").read_text())


def _rules(grammar: dict):
    for rule in grammar["repository"].values():
        yield from rule.get("patterns", [rule])


def scopes(line: str) -> dict[str, str]:
    """Which scope the grammar gives each word of a line (first rule that matches wins,
    left to right, as a TextMate engine does for these single-line rules)."""
    grammar = json.loads((VSCODE / "syntaxes" / "robolang.tmLanguage.json").read_text())
    order = [grammar["repository"][p["include"][1:]] for p in grammar["patterns"]]
    found: dict[str, str] = {}
    pos = 0
    while pos < len(line):
        best = None
        for rule in order:
            for sub in rule.get("patterns", [rule]):
                m = re.compile(sub["match"]).search(line, pos)
                if m and (best is None or m.start() < best[0].start()):
                    best = (m, sub)
        if best is None:
            break
        m, rule = best
        if "name" in rule:
            found[m.group()] = rule["name"]
        for k, capture in rule.get("captures", {}).items():
            if m.group(int(k)):
                found[m.group(int(k))] = capture["name"]
        pos = max(m.end(), pos + 1)
    return found


def test_the_grammar_highlights_keywords_names_functions_numbers_and_comments():
    words = scopes("POS pick = XYZPR(350, -100, 120 mm, -90, 0)  # above the part")
    assert words["POS"] == "storage.type.robolang"
    assert words["pick"] == "variable.other.constant.robolang"
    assert words["XYZPR"] == "support.function.builtin.robolang"
    assert words["350"] == "constant.numeric.robolang" and words["mm"] == "keyword.other.unit.robolang"
    assert words["# above the part"] == "comment.line.robolang"
    moves = scopes("  moves p1 SPEED 20%")
    assert moves["moves"] == "keyword.other.motion.robolang" and moves["%"] == "keyword.other.unit.robolang"
    assert scopes("CALL transfer(a, b)")["transfer"] == "entity.name.function.robolang"
    assert "p2" not in scopes("MOVEJ p2")  # a plain name is not a number or keyword


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_detection_takes_robolang_and_leaves_robot_framework_alone():
    cases = {
        "# robolang\n*** this would be odd ***\n": True,
        "; robolang arm script\n": True,
        "*** Settings ***\nLibrary    SeleniumLibrary\n": False,
        "# Robot Framework suite\n\n*** Test Cases ***\nOpen Page\n    Open Browser\n": False,
        "*** Variables ***\n${POS}    1\n": False,
        "": False,
    }
    for path in sorted((ROOT / "examples").glob("*.robot")):
        cases[path.read_text()] = True
    script = ("const { isRobolang } = require(process.argv[1]);"
              "const texts = JSON.parse(require('fs').readFileSync(0, 'utf8'));"
              "process.stdout.write(JSON.stringify(texts.map(isRobolang)));")
    run = subprocess.run([NODE, "-e", script, str(VSCODE / "detect.js")],
                         input=json.dumps(list(cases)), capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout) == list(cases.values())


@pytest.mark.skipif(NODE is None, reason="node is not installed")
def test_the_client_extension_is_valid_javascript():
    run = subprocess.run([NODE, "--check", str(VSCODE / "extension.js")], capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == 0, run.stderr
