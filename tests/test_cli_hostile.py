"""Hostile command lines: every one ends in a clear message and exit code 0, 1 or 2, never a
traceback and never robolang's own "internal error"."""

from __future__ import annotations

from pathlib import Path

import pytest

from runtime.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = str(ROOT / "examples" / "circle_movec.robot")


@pytest.fixture
def scripts(tmp_path):
    (tmp_path / "long.robot").write_text("MOVEJ 0, 90, -90, -90, 0\nDELAY 1e8\n")
    (tmp_path / "slow.robot").write_text("MOVEJ XYZPR(300, 0, 200, -90, 0)\n"
                                         "MOVES XYZPR(300, 0, 150, -90, 0) SPEED 0.000001 mm/s\n")
    deep = "OFFS(" * 600 + "p" + ", 0, 0, 0)" * 600
    (tmp_path / "deep.robot").write_text(f"POS p = XYZPR(300, 0, 200, -90, 0)\nMOVEJ {deep}\n")
    (tmp_path / "garbage.npz").write_bytes(b"not a zip")
    (tmp_path / "folder").mkdir()
    (tmp_path / "table.csv").mkdir()
    return tmp_path


CASES = {
    "check a device": (["check", "/dev/zero"], 1),
    "check a directory": (["check", "{tmp}"], 1),
    "check a missing file": (["check", "{tmp}/missing.robot"], 1),
    "dryrun too long a program": (["dryrun", "{tmp}/long.robot", "-o", "{tmp}/x.npz"], 1),
    "dryrun too slow a move": (["dryrun", "{tmp}/slow.robot"], 1),
    "run too long a program": (["run", "{tmp}/long.robot"], 1),
    "check deep OFFS nesting": (["check", "{tmp}/deep.robot"], 1),
    "dryrun into a directory": (["dryrun", EXAMPLE, "-o", "{tmp}/folder"], 2),
    "dryrun into a directory named .csv": (["dryrun", EXAMPLE, "-o", "{tmp}/table.csv"], 2),
    "dryrun into a missing folder": (["dryrun", EXAMPLE, "-o", "{tmp}/nowhere/x.csv"], 2),
    "run --out a directory": (["run", EXAMPLE, "--out", "{tmp}/folder"], 2),
    "compile into a missing folder": (["compile", EXAMPLE, "-o", "{tmp}/nowhere/ir.json"], 2),
    "plot a file that is not a run": (["plot", "{tmp}/garbage.npz", "-o", "{tmp}/plots"], 2),
    "ik with an overflowing seed": (["ik", "300", "0", "200", "-90", "0", "--seed", "1e308", "0", "0", "0", "0"], 2),
    "ik with a NaN tolerance": (["ik", "--rpy", "300", "0", "200", "0", "90", "0", "--tolerance", "nan"], 2),
    "ik tolerance without --rpy": (["ik", "300", "0", "200", "-90", "0", "--tolerance", "1"], 2),
    "fk with a huge angle": (["fk", "1e308", "0", "0", "0", "0"], 2),
    "controller with a NaN time scale": (["controller", "--time-scale", "nan", "--db", "{tmp}/c.db"], 2),
    "controller with an impossible port": (["controller", "--port", "99999", "--db", "{tmp}/c.db"], 2),
    "controller with a directory as its log": (["controller", "--port", "0", "--db", "{tmp}/folder", "--arm", "ideal"], 2),
    "a robot file that is a directory": (["--robot", "{tmp}/folder", "check", EXAMPLE], 2),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_hostile_command_line(name, scripts, capsys):
    argv, expected = CASES[name]
    code = main([a.replace("{tmp}", str(scripts)) for a in argv])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err + captured.out
    assert "internal error" not in captured.err + captured.out
    assert code == expected, captured.err
