"""`robolang fk` and `robolang ik` from the shell's point of view."""

import json
import subprocess
import sys

import pytest

from runtime.cli.main import main


def test_fk_home(capsys):
    assert main(["fk", "0", "120.28", "-95.02", "-88.81", "0"]) == 0
    out = capsys.readouterr().out
    assert "x 169.075" in out and "pitch -63.550" in out


def test_ik_json_lists_every_branch(capsys):
    assert main(["ik", "300", "0", "200", "-90", "0", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["ok"] and len(result["branches"]) == 4
    assert result["branch"] == "front, elbow up"


def test_ik_unreachable_exits_1_with_the_reason(capsys):
    assert main(["ik", "900", "0", "500", "-60", "0"]) == 1
    assert "out of reach by" in capsys.readouterr().out


def test_ik_rpy_tolerance(capsys):
    assert main(["ik", "--rpy", "400", "0", "300", "0", "0", "20", "--tolerance", "1"]) == 1
    assert "orientation not reachable with 5 DOF: 20.00 deg" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["ik", "1", "2"], ["fk", "nan", "0", "0", "0", "0"]])
def test_bad_input_is_a_usage_error(argv, capsys):
    assert main(argv) == 2
    assert "error" in capsys.readouterr().err


def test_console_entry_point_runs_as_a_module():
    done = subprocess.run([sys.executable, "-m", "runtime.cli.main", "--help"],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 0 and "robolang" in done.stdout
