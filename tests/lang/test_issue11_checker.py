"""Issue 11, "The checker": hostile input meets a diagnostic, in bounded time and memory.

Nothing here asserts on wall time; the cases that used to take minutes and gigabytes are run
at the size that did, and their results are asserted (a quadratic version would not finish).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from kinematics import load_robot
from lang.compiler import MAX_SOURCE_BYTES, MAX_STATEMENT_LINES, compile_source
from runtime.motion.check import check_source

from langtest_support import compile_text

ROOT = Path(__file__).resolve().parents[2]
ROBOT = load_robot(None)


def robolang(*argv: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "runtime.cli.main", *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout,
                          env={"PATH": "/usr/bin:/bin", "PYTHONPATH": str(ROOT)})


# --- tiny speeds -----------------------------------------------------------------------------------

@pytest.mark.parametrize("script, column", [
    ("SPEED 4.9e-324\nMOVEJ 0, 90, -90, -90, 0\n", 7),
    ("MOVES 300, 0, 400, 0, 90, 0 SPEED 1e-300 mm/s\n", 35),
    ("SPEED 1e-300\nMOVEJ 0, 80, -90, -90, 0\n", 7),
    ("MOVEJ 0, 80, -90, -90, 0 SPEED 0.001%\n", 32),
])
def test_tiny_positive_speed_is_e050_at_its_span_and_stderr_stays_empty(tmp_path, script, column):
    path = tmp_path / "tiny.robot"
    path.write_text(script)
    done = robolang("check", "--format", "json", str(path))
    assert done.stderr == ""  # no numpy warning, no traceback
    assert done.returncode == 1
    (found,) = json.loads(done.stdout)["diagnostics"]
    assert found["code"] == "E050" and found["span"]["line"] == 1
    assert found["span"]["column"] == column


def test_slowest_allowed_speeds_plan_without_warnings_on_stderr(tmp_path):
    path = tmp_path / "slow.robot"
    path.write_text("SPEED 0.1\nMOVEJ 0, 80, -90, -90, 0\nMOVES 300, 0, 400, 0, 90, 0 SPEED 0.1 mm/s\n")
    done = robolang("check", str(path))
    assert (done.returncode, done.stderr) == (0, "")


# --- files that are not regular files ----------------------------------------------------------

def _special_files(tmp_path: Path) -> dict[str, str]:
    fifo = tmp_path / "f.robot"
    os.mkfifo(fifo)
    (tmp_path / "d.robot").mkdir()
    found = {"a FIFO": str(fifo), "a directory": str(tmp_path / "d.robot")}
    if os.path.exists("/dev/zero"):
        found["a character device"] = "/dev/zero"
    return found


def test_fifo_directory_and_device_scripts_are_e002_not_a_hang(tmp_path):
    for kind, path in _special_files(tmp_path).items():
        done = robolang("check", "--format", "json", path, timeout=60)
        (found,) = json.loads(done.stdout)["diagnostics"]
        assert done.returncode == 1 and found["code"] == "E002", kind
        assert "regular file" in found["message"] or "directory" in found["message"], kind


def test_include_of_a_fifo_directory_or_device_is_e015_not_a_hang(tmp_path):
    special = _special_files(tmp_path)
    lines = "".join(f'INCLUDE "{os.path.relpath(p, tmp_path)}"\n' for k, p in special.items()
                    if k != "a character device")
    main = tmp_path / "main.robot"
    main.write_text(lines + "HOME\n")
    args = ["check", "--format", "json", str(main)]
    if "a character device" in special:
        main.write_text(lines + 'INCLUDE "/dev/zero"\nHOME\n')
        args[1:1] = ["--include-path", "/dev"]
    done = robolang(*args, timeout=60)
    found = json.loads(done.stdout)["diagnostics"]
    assert done.returncode == 1
    assert [d["code"] for d in found] == ["E015"] * len(special)
    assert all("cannot be read" == d["label"] for d in found)


# --- recursion check: linear -----------------------------------------------------------------

def _chain(n: int, ring: bool) -> str:
    procs = "".join(f"PROC p{i}\n  CALL p{(i + 1) % n if ring else i + 1}\nEND\n" for i in range(n - 1))
    last = f"PROC p{n - 1}\n  CALL p0\nEND\n" if ring else f"PROC p{n - 1}\n  OPEN\nEND\n"
    return procs + last + "CALL p0\n"


def test_chain_of_18000_procedures_is_one_e016():
    # 518 KB, the size the controller accepts; the quadratic check took 68 s and 4.4 GB.
    result = compile_source(_chain(18_000, ring=False), "chain.robot")
    assert [d.code for d in result.diagnostics] == ["E016"]
    assert "100 deep" in result.diagnostics[0].message


def test_ring_of_18000_procedures_is_one_e014_with_a_short_message():
    result = compile_source(_chain(18_000, ring=True), "ring.robot")
    (e014,) = [d for d in result.diagnostics if d.code == "E014"]
    assert e014.message.startswith("recursive call: p0 -> p1 -> p2")
    assert e014.message.endswith("-> p17999 -> p0") and "(17991 more)" in e014.message
    assert len(e014.message) < 200


def test_every_call_inside_a_cycle_is_cut_and_each_cycle_reported_once():
    result = compile_text("PROC a()\n  CALL b()\n  CALL a()\nEND\nPROC b()\n  CALL c()\nEND\n"
                          "PROC c()\n  CALL a()\nEND\nPROC d()\n  CALL a()\nEND\nCALL d()\n")
    messages = sorted(d.message for d in result.diagnostics if d.code == "E014")
    assert messages == ["procedure `a` calls itself", "recursive call: a -> b -> c -> a"]
    assert not [d for d in result.diagnostics if d.code in ("E016", "E999")]


# --- REPEAT passes from the same state are checked once ----------------------------------------

REPEATED = ("POS a = XYZPR(300, 0, 300, -90, 0)\nPOS b = XYZPR(400, 50, 250, -90, 0)\n"
            "REPEAT 20000\n  MOVES a\n  MOVES b\nEND\n")


def test_repeat_20000_around_two_moves_is_checked_to_its_real_result():
    checked = check_source(REPEATED, "loop.robot", ROBOT)
    codes = [d.code for d in checked.diagnostics]
    assert codes == ["E053"]  # 40,000 slowed moves: longer than the 8-hour limit, said once


def test_passes_that_start_elsewhere_are_still_checked():
    # Pass 1 moves home -> a; pass 2 starts at a, so `MOVES a` there is a zero-length move.
    checked = check_source("POS a = XYZPR(300, 0, 300, -90, 0)\nREPEAT 3\n  MOVES a\nEND\n",
                           "loop.robot", ROBOT)
    (w060,) = [d for d in checked.diagnostics if d.code == "W060"]
    assert w060.chain[-1].iteration == 2
    assert len(checked.plan.segments) == 3


def test_replayed_passes_give_the_same_steps_as_checked_ones():
    from runtime.motion.targets import resolve_motion

    program = compile_source("POS a = XYZPR(300, 0, 300, -90, 0)\nPOS b = XYZPR(400, 50, 250, -90, 0)\n"
                             "REPEAT 4\n  MOVES a\n  MOVEJ b\n  MOVES b\nEND\n", "t.robot").program
    steps = resolve_motion(program, ROBOT).steps
    moves = [s for s in steps if s.instruction.__class__.__name__ in ("MoveS", "MoveJ")]
    # passes 2, 3 and 4 start where pass 1 ended and produce the same joints
    per_pass = [tuple((s.start, s.end) for s in moves[i:i + 3]) for i in range(0, 12, 3)]
    assert per_pass[1] == per_pass[2] == per_pass[3]
    assert per_pass[0][0][0] != per_pass[1][0][0]  # the first pass starts at home


# --- size ------------------------------------------------------------------------------------------

def test_blank_lines_up_to_the_size_limit_are_cheap_and_accepted():
    text = "\n" * (MAX_SOURCE_BYTES - 5) + "HOME\n"  # one _NL token, not four million
    result = compile_source(text, "blank.robot")
    assert result.diagnostics == () and len(result.program.instructions) == 1
    assert result.program.instructions[0].origin.span.line == MAX_SOURCE_BYTES - 4


def test_blank_lines_beyond_the_size_limit_are_refused_at_once():
    result = compile_source("\n" * 7_500_000 + "HOME\n", "blank.robot")  # 7.5 MB: was 28.5 s
    (found,) = result.diagnostics
    assert found.code == "E016" and "4 MiB" in found.message


def test_more_statement_lines_than_the_limit_is_e016_at_the_first_line_beyond():
    text = "OPEN\n" * (MAX_STATEMENT_LINES + 5)
    result = compile_source(text, "open.robot")
    (found,) = result.diagnostics
    assert found.code == "E016" and found.primary.span.line == MAX_STATEMENT_LINES + 1


def test_file_beyond_the_size_limit_is_refused_without_reading_it(tmp_path):
    path = tmp_path / "huge.robot"
    with open(path, "w") as handle:  # 16 MiB of OPEN lines, as in the report
        handle.write("OPEN\n" * (16 * 1024 * 1024 // 5))
    assert path.stat().st_size > MAX_SOURCE_BYTES
    done = robolang("check", "--format", "json", str(path))
    (found,) = json.loads(done.stdout)["diagnostics"]
    assert done.returncode == 1 and found["code"] == "E002" and "4 MiB" in found["message"]


# --- INCLUDE stays inside the script's folder tree ---------------------------------------------

def test_include_outside_the_folder_tree_is_refused_and_prints_nothing_of_it(tmp_path):
    main = tmp_path / "main.robot"
    main.write_text('INCLUDE "/etc/passwd"\nHOME\n')
    done = robolang("check", str(main))
    assert done.returncode == 1 and "error[E015]" in done.stdout
    assert "outside the script's folder" in done.stdout and "--include-path /etc" in done.stdout
    assert "root:" not in done.stdout


def test_include_through_a_symlink_out_of_the_tree_is_refused(tmp_path):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret.robot").write_text("POS p = XYZPR(300, 0, 300, -90, 0)\n")
    cell = tmp_path / "cell"
    cell.mkdir()
    (cell / "link.robot").symlink_to(outside / "secret.robot")
    (cell / "main.robot").write_text('INCLUDE "link.robot"\nMOVES p\n')
    done = robolang("check", "--format", "json", str(cell / "main.robot"))
    assert [d["code"] for d in json.loads(done.stdout)["diagnostics"]] == ["E015"]
    allowed = robolang("check", "--include-path", str(outside), str(cell / "main.robot"))
    assert allowed.returncode == 0, allowed.stdout


def test_includes_inside_the_tree_still_work(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "stations.robot").write_text("POS p = XYZPR(300, 0, 300, -90, 0)\n")
    (tmp_path / "main.robot").write_text('INCLUDE "lib/stations.robot"\nMOVES p\n')
    done = robolang("check", str(tmp_path / "main.robot"))
    assert done.returncode == 0, done.stdout


def test_an_allowed_include_that_is_not_a_script_shows_one_line_of_it(tmp_path):
    main = tmp_path / "main.robot"
    main.write_text('INCLUDE "/etc/passwd"\nHOME\n')
    done = robolang("check", "--include-path", "/etc", str(main))
    if not os.path.exists("/etc/passwd"):
        pytest.skip("no /etc/passwd on this system")
    shown = [line for line in done.stdout.splitlines() if line[:1].isdigit() and " | " in line]
    assert len(shown) == 1  # the one line the one diagnostic points at
    assert done.stdout.count("error[E001]") == 1 and "not shown" in done.stdout


def test_many_undefined_names_among_many_procedures_stay_linear():
    from lang.resolver import MAX_SUGGESTION_WORK

    n = 3000
    text = "".join(f"PROC p{i}\n  OPEN\nEND\n" for i in range(n)) + \
        "".join(f"CALL q{i}\n" for i in range(n))
    errors = [d for d in compile_source(text, "many.robot").diagnostics if d.code == "E010"]
    assert len(errors) == n
    assert errors[0].help == "did you mean `p0`?"
    # suggestions stop at a budget of comparisons instead of growing with n * n
    assert sum(1 for d in errors if d.help) <= MAX_SUGGESTION_WORK // n + 1


@pytest.mark.parametrize("command", [["dryrun"], ["run", "--tolerance", "100"],
                                     ["plot", "-o", "PLOTS"]])
def test_include_path_is_accepted_by_every_command_that_reads_a_script(tmp_path, command):
    """A script that `check --include-path` passes can be planned, run and plotted the same way."""
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "stations.robot").write_text("POS q = XYZPR(350, 0, 100, -90, 0)\n")
    cell = tmp_path / "cell"
    cell.mkdir()
    (cell / "main.robot").write_text('INCLUDE "../lib/stations.robot"\nMOVEJ q\n')
    argv = [str(tmp_path / "plots") if a == "PLOTS" else a for a in command]
    refused = robolang(*argv, str(cell / "main.robot"))
    assert refused.returncode == 1 and "E015" in refused.stdout + refused.stderr
    allowed = robolang(*argv, "--include-path", str(lib), str(cell / "main.robot"))
    assert allowed.returncode == 0, allowed.stdout + allowed.stderr
