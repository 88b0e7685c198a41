"""`robolang check` and `robolang compile` through a stand-in for the lead's main.py."""

from __future__ import annotations

import argparse
import json

import pytest

from lang.ir_json import program_from_json
from runtime.cli import check_cmd


def run(*argv: str) -> int:
    parser = argparse.ArgumentParser(prog="robolang")
    parser.add_argument("--robot")
    sub = parser.add_subparsers(dest="command", required=True)
    check_cmd.register(sub)
    args = parser.parse_args(argv)
    return args.func(args)


@pytest.fixture
def script(tmp_path):
    def write(text: str, name: str = "s.robot") -> str:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return str(path)
    return write


def test_clean_script_exits_0(script, capsys):
    assert run("check", script("MOVEJ 0, 90, -90, -90, 0\n")) == 0
    assert "no problems in 1 file" in capsys.readouterr().out


def test_problems_exit_1_with_summary(script, capsys):
    assert run("check", script("MOVES pikc\n"), script("HOME\n", "b.robot")) == 1
    out = capsys.readouterr().out
    assert "error[E010]" in out and "1 error in 2 files" in out


def test_warnings_pass_unless_strict(script, capsys):
    path = script("POS spare = XYZPR(350, 0, 100, -90, 0)\nHOME\n")
    assert run("check", path) == 0
    assert run("check", "--strict", path) == 1


def test_concise_and_json_formats(script, capsys):
    path = script("MOVES pikc\n")
    run("check", "--format", "concise", path)
    assert capsys.readouterr().out.strip().endswith("error[E010]: undefined name `pikc`")
    run("check", "--format", "json", path)
    doc = json.loads(capsys.readouterr().out)
    assert doc["summary"]["errors"] == 1


def test_no_color_when_not_a_terminal(script, capsys, monkeypatch):
    monkeypatch.delenv("NO_COLOR", raising=False)
    run("check", script("MOVES pikc\n"))
    assert "\x1b[" not in capsys.readouterr().out


def test_bad_robot_file_exits_2_without_traceback(script, tmp_path, capsys):
    robot = tmp_path / "bad.toml"
    robot.write_text("format = 1\nname = 3\n", encoding="utf-8")
    assert run("--robot", str(robot), "check", script("HOME\n")) == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err and captured.err.strip()


def test_internal_error_exits_2(script, capsys, monkeypatch):
    import lang.compiler as compiler
    monkeypatch.setattr(compiler, "explore", lambda *a, **k: 1 / 0)
    assert run("check", script("HOME\n")) == 2
    assert "E999" in capsys.readouterr().out


def test_compile_emits_ir_json(script, capsys, tmp_path):
    path = script("SPEED 50\nMOVEJ 0, 90, -90, -90, 0\n")
    assert run("compile", path, "--emit", "ir") == 0
    program = program_from_json(json.loads(capsys.readouterr().out))
    assert len(program.instructions) == 2
    out = tmp_path / "out.json"
    assert run("compile", path, "--emit", "ir", "-o", str(out)) == 0
    assert program_from_json(json.loads(out.read_text())) == program


def test_compile_with_errors_prints_diagnostics_and_exits_1(script, capsys):
    assert run("compile", script("MOVES pikc\n"), "--emit", "ir") == 1
    out = capsys.readouterr().out
    assert "E010" in out and '"instructions"' not in out


def test_missing_file_exits_1(capsys):
    assert run("check", "/nonexistent/x.robot") == 1
    assert "E002" in capsys.readouterr().out
