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


def test_ik_lists_every_branch_marked_valid_or_with_its_reason(capsys):
    assert main(["ik", "300", "0", "200", "-90", "0"]) == 0
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line.startswith("  ")]
    assert len(lines) == 4
    assert sum("valid, chosen" in line for line in lines) == 1
    assert all("valid" in line or "would pass its" in line or "out of reach" in line for line in lines)
    assert main(["ik", "300", "0", "200", "-90", "0", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert [b["chosen"] for b in result["branches"]].count(True) == 1
    for entry in result["branches"]:
        assert entry["valid"] == (entry["reason"] is None)
        if entry["chosen"]:
            assert entry["joints_deg"] == result["joints_deg"]
    assert any(not b["valid"] and "limit" in b["reason"] for b in result["branches"])


def test_ik_unreachable_lists_each_branch_out_of_reach(capsys):
    assert main(["ik", "900", "0", "500", "-60", "0", "--json"]) == 1
    result = json.loads(capsys.readouterr().out)
    assert all(not b["valid"] and b["reason"].startswith("out of reach by") for b in result["branches"])


def test_ik_rpy_on_the_base_axis_takes_the_base_angle_from_the_frame(capsys):
    assert main(["ik", "--rpy", "0", "0", "755.52", "0", "0", "60", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["joints_deg"][0] == pytest.approx(60.0, abs=1e-9)
    assert result["orientation_residual_deg"] < 1e-9
    assert result["check"]["orientation_error_deg"] < 1e-9


def test_ik_stretched_elbow_on_the_wrist_limit_is_solved(capsys):
    assert main(["ik", "365.4167264094805", "0", "240.0519706934022", "95", "0", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["joints_deg"][2] == 0.0 and result["joints_deg"][3] == pytest.approx(130.0, abs=1e-9)
