"""Issue 10, "The language": what a new user tripped over, each through `robolang` itself."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from lang.suggest import closest, distance

ROOT = Path(__file__).resolve().parents[2]
HOME_JOINTS = "0, 90, -90, -90, 0"


def robolang(*argv: str, cwd: Path | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "runtime.cli.main", *argv], cwd=cwd or ROOT,
                          capture_output=True, text=True, timeout=timeout,
                          env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT)})


def check_json(tmp_path: Path, text: str, name: str = "s.robot") -> tuple[int, list[dict]]:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    done = robolang("check", "--format", "json", str(path))
    assert done.stderr == ""
    return done.returncode, json.loads(done.stdout)["diagnostics"]


# --- keywords end at a word boundary -------------------------------------------------------------

@pytest.mark.parametrize("line, word, help_text", [
    ("SPEED50", "SPEED50", "did you mean `SPEED 50`?"),
    ("MOVEJpick", "MOVEJpick", "did you mean `MOVEJ pick`?"),
    ("DELAY2", "DELAY2", "did you mean `DELAY 2`?"),
    ("HOMESPEED 20", "HOMESPEED", "did you mean `HOME SPEED`?"),
    ("MOVEJX " + HOME_JOINTS, "MOVEJX", "did you mean `MOVEJ`?"),
])
def test_keyword_glued_to_a_word_is_one_unknown_word(tmp_path, line, word, help_text):
    code, found = check_json(tmp_path, "POS pick = XYZPR(300, 0, 300, -90, 0)\nMOVES pick\n"
                                       + line + "\n")
    assert code == 1
    assert [d["code"] for d in found] == ["E001"]
    assert found[0]["message"] == f"unknown command `{word}`"
    assert found[0]["help"].startswith(help_text)
    assert found[0]["span"]["line"] == 3 and found[0]["span"]["column"] == 1


def test_speedl_is_a_known_habit_not_an_undefined_name(tmp_path):
    code, found = check_json(tmp_path, "SPEEDL\n")
    assert code == 1 and [d["code"] for d in found] == ["E001"]
    assert "mm/s" in found[0]["help"] and "undefined" not in found[0]["message"]


def test_glued_speed_after_a_move_suggests_the_space(tmp_path):
    code, found = check_json(tmp_path, f"MOVEJ {HOME_JOINTS} SPEED50\n")
    assert code == 1 and found[0]["help"].startswith("did you mean `SPEED 50`?")


def test_keywords_still_end_at_spaces_and_names_may_start_with_keywords(tmp_path):
    code, found = check_json(tmp_path, "POS speedy = XYZPR(300, 0, 300, -90, 0)\n"
                                       "movej 0, 90, -90, -90, 0 speed 50\nMOVES speedy SPEED 100 mm/s\n")
    assert (code, found) == (0, [])


# --- did you mean: Damerau distance, ties named -----------------------------------------------

def test_damerau_distance_counts_a_swap_as_one_edit():
    assert distance("movje", "movej") == 1
    assert distance("movje", "moves") == 2
    assert distance("", "abc") == 3 and distance("abc", "abc") == 0


def test_swapped_letters_suggest_the_same_move_type(tmp_path):
    code, found = check_json(tmp_path, f"MOVJE {HOME_JOINTS}\n")
    assert code == 1 and found[0]["help"] == "did you mean `MOVEJ`?"


def test_a_tie_names_every_closest_move_type():
    assert closest("MOVEX", ["MOVEJ", "MOVES", "MOVEC", "HOME"]) == ["MOVEJ", "MOVES", "MOVEC"]
    assert closest("MOVSE", ["MOVEJ", "MOVES", "MOVEC"]) == ["MOVES"]


def test_tie_in_cli_help(tmp_path):
    code, found = check_json(tmp_path, "MOVEX 1, 2\n")
    assert found[0]["help"] == "did you mean `MOVEJ`, `MOVES` or `MOVEC`?"


# --- tool speed above the arm's maximum is an error ---------------------------------------------

def test_tool_speed_above_the_arms_maximum_is_e050(tmp_path):
    code, found = check_json(tmp_path, "MOVES 300, 0, 400, 0, 90, 0 SPEED 900 mm/s\n")
    assert code == 1 and [d["code"] for d in found] == ["E050"]
    assert "600 mm/s" in found[0]["message"]
    assert found[0]["span"]["column"] == 35  # at the speed value, not the move
    assert found[0]["fix"] == {"speed_mm_s": 600.0}


def test_tool_speed_at_the_arms_maximum_is_allowed(tmp_path):
    code, found = check_json(tmp_path, "MOVES 300, 0, 400, 0, 90, 0 SPEED 0.6 m/s\n")
    assert code == 0 and "E050" not in [d["code"] for d in found]
