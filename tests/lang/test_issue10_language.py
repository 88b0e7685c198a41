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


# --- W033 offers what it says -------------------------------------------------------------------

def test_w033_percentage_gives_at_most_the_speed_the_joints_allow(tmp_path):
    import re

    slowed = ("POS a = XYZPR(300, 0, 300, -90, 0)\nPOS b = XYZPR(400, 50, 250, -90, 0)\n"
              "MOVES a\nMOVES b\n")
    code, found = check_json(tmp_path, slowed)
    (warning,) = [d for d in found if d["code"] == "W033"]
    offer = re.search(r"allow (\d+) mm/s .*`SPEED (\d+) mm/s`.*SPEED ([\d.]+), which is ([\d.]+) mm/s",
                      warning["help"])
    assert offer, warning["help"]
    allowed, asked, percent, gives = (float(g) for g in offer.groups())
    assert asked == allowed and f"slowed to {int(allowed)} mm/s" in warning["message"]
    assert gives == pytest.approx(percent * 600 / 100) and gives <= allowed
    # and either offer, taken, leaves no W033 on that line
    for speed in (f"SPEED {int(asked)} mm/s", f"SPEED {percent:g}"):
        code, again = check_json(tmp_path, slowed.replace("MOVES b", f"MOVES b {speed}"))
        assert "W033" not in [d["code"] for d in again if d["span"]["line"] == 4], speed


# --- E020 at a named position, E002 without a frame, compile's exit code ---------------------

def test_e020_for_a_named_position_labels_its_pos_line(tmp_path):
    code, found = check_json(tmp_path, "POS far = XYZPR(900, 0, 400, -90, 0)\nHOME\nMOVES far\n")
    (e020,) = [d for d in found if d["code"] == "E020"]
    assert e020["span"]["line"] == 3
    assert [(s["span"]["line"], s["label"]) for s in e020["secondary"]][0] == (1, "`far` defined here")


def test_e002_draws_no_empty_code_frame(tmp_path):
    (tmp_path / "folder.robot").mkdir()
    done = robolang("check", str(tmp_path / "folder.robot"))
    assert done.returncode == 1 and "error[E002]" in done.stdout
    assert "|" not in done.stdout and "^" not in done.stdout  # no frame, no caret
    assert f"--> {tmp_path / 'folder.robot'}\n" in done.stdout


def test_compile_of_a_script_with_motion_errors_exits_1_and_prints_no_ir(tmp_path):
    script = tmp_path / "far.robot"
    script.write_text("MOVES 900, 0, 400, 0, 90, 0\n")
    done = robolang("compile", str(script))
    assert done.returncode == 1
    assert "error[E020]" in done.stdout and '"instructions"' not in done.stdout


def test_compile_of_a_clean_script_exits_0_with_ir(tmp_path):
    script = tmp_path / "ok.robot"
    script.write_text("HOME\nMOVEJ 0, 90, -90, -90, 0\n")
    done = robolang("compile", str(script))
    assert done.returncode == 0 and json.loads(done.stdout)["instructions"]


# --- messages read as a user would --------------------------------------------------------------

def test_joints_argument_message_is_not_garbled(tmp_path):
    code, found = check_json(tmp_path, "MOVEJ JOINTS(1, 2)\n")
    assert found[0]["message"] == "JOINTS takes 5 values (j1, j2, j3, j4, j5), got 2"


def test_joints_without_parentheses_note_names_the_joints(tmp_path):
    code, found = check_json(tmp_path, "MOVEJ joints\n")
    assert "JOINTS(j1, j2, j3, j4, j5)" in found[0]["notes"][0]


def test_moves_and_movec_kinds_are_named_apart(tmp_path):
    code, found = check_json(tmp_path, "JPOS j = JOINTS(0, 90, -90, -90, 0)\nMOVES j\nMOVEC j VIA j\n")
    messages = [d["message"] for d in found if d["code"] == "E013"]
    assert any(m.startswith("MOVES moves the tool in a straight line,") for m in messages)
    assert any(m.startswith("MOVEC moves the tool along an arc,") for m in messages)
