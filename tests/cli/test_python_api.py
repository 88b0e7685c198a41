"""The `robolang` package (issue 12): `python -m robolang` is the command, `import robolang` is a
cheap, documented API whose worked example (docs/api.md) runs here, and the CLI shares one
module for exit codes, robot loading and colour."""

from __future__ import annotations

import doctest
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import robolang

ROOT = Path(__file__).resolve().parents[2]
SHORT = "SPEED 50\nMOVEJ XYZPR(350, 0, 200, -90, 0)\n"


def _python(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})


def test_the_worked_example_in_docs_api_md_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the example writes figures and a run where it runs
    result = doctest.testfile(str(ROOT / "docs" / "api.md"), module_relative=False,
                              optionflags=doctest.ELLIPSIS, verbose=False)
    assert result.attempted >= 15
    assert result.failed == 0
    assert (tmp_path / "run.npz").is_file() and (tmp_path / "figures" / "tool_xyz.png").is_file()


def test_import_robolang_loads_no_heavy_library():
    probe = "import sys, robolang; print(sorted(m for m in ('scipy', 'mujoco', 'matplotlib') if m in sys.modules))"
    done = _python("-c", probe)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_checking_text_loads_neither_mujoco_nor_matplotlib():
    probe = ("import sys, robolang; c = robolang.check('SPEED 50\\nHOME\\n'); assert c.plan is not None; "
             "print(sorted(m for m in ('mujoco', 'matplotlib') if m in sys.modules))")
    done = _python("-c", probe)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


@pytest.mark.parametrize("argv", [["--version"], ["check", "examples/square_moves.robot"],
                                  ["check", "tests/no_such_file.robot"]])
def test_python_m_robolang_is_the_robolang_command(argv):
    ours = _python("-m", "robolang", *argv)
    cli = _python("-m", "runtime.cli.main", *argv)
    assert (ours.returncode, ours.stdout, ours.stderr) == (cli.returncode, cli.stdout, cli.stderr)
    assert ours.stdout or ours.stderr


def test_a_missing_robot_path_is_e002_not_text():
    checked = robolang.check("no_such_script.robot")
    assert [d.code for d in checked.diagnostics] == ["E002"]
    assert robolang.check(Path("no_such_script")).diagnostics[0].code == "E002"


def test_one_line_text_that_names_no_file_is_program_text():
    checked = robolang.check("HOME")
    assert checked.diagnostics == () and checked.plan is not None
    assert checked.plan.segments[0].instruction.origin.span.file == robolang.TEXT_NAME


def test_check_of_a_path_equals_the_commands_check():
    from runtime.motion.check import check_file

    path = ROOT / "examples" / "pick_and_place.robot"
    ours = robolang.check(path)
    theirs = check_file(str(path), robolang.load_robot())
    assert ours.render(format="json") == theirs.render(format="json")
    assert ours.plan.duration == theirs.plan.duration


def test_plan_of_a_script_with_errors_raises_check_failed_with_the_diagnostics():
    with pytest.raises(robolang.CheckFailed) as caught:
        robolang.plan("MOVEJ nowhere\n")
    assert isinstance(caught.value, ValueError)
    assert "E010" in str(caught.value) and caught.value.checked.plan is None


def test_simulating_a_plan_equals_simulating_its_check():
    checked = robolang.check(SHORT)
    from_check = robolang.simulate(checked)
    from_plan = robolang.simulate(robolang.plan(checked))
    for name in ("time", "q_ref", "q", "torque", "gripper", "line", "file"):
        assert np.array_equal(getattr(from_check, name), getattr(from_plan, name)), name
    assert from_plan.files == from_check.files == (robolang.TEXT_NAME,)


def test_planned_motion_has_no_report_and_plots(tmp_path):
    motion = robolang.planned(SHORT)
    assert not motion.simulated and len(motion) == robolang.plan(SHORT).ticks + 1
    with pytest.raises(ValueError, match="simulated run"):
        motion.report()
    assert motion.plot(tmp_path)  # the joint and tool figures of the plan alone


def test_a_loaded_run_has_no_report(tmp_path):
    result = robolang.simulate(SHORT)
    result.save(tmp_path / "run.csv")
    again = robolang.load_run(tmp_path / "run.csv")
    assert np.allclose(again.q, result.q, rtol=0, atol=1e-11)
    with pytest.raises(ValueError, match="plan and robot"):
        again.report()


def test_load_robot_reads_the_default_and_rejects_a_bad_file(tmp_path):
    from kinematics import RobotFileError

    assert robolang.load_robot().name == robolang.load_robot(None).name
    bad = tmp_path / "bad.toml"
    bad.write_text("this is = not [ toml\n")
    with pytest.raises(RobotFileError):
        robolang.load_robot(bad)


def test_exit_codes_are_defined_once_in_cli_common():
    defined = {}
    for path in sorted((ROOT / "runtime" / "cli").glob("*.py")):
        for match in re.finditer(r"^(EXIT_[A-Z_]+)\s*(?:,|=)", path.read_text(), re.MULTILINE):
            defined.setdefault(match.group(1), []).append(path.name)
    assert defined and all(files == ["common.py"] for files in defined.values()), defined


def test_no_cli_module_loads_the_robot_or_decides_colour_by_itself():
    for path in sorted((ROOT / "runtime" / "cli").glob("*.py")):
        if path.name == "common.py":
            continue
        text = path.read_text()
        assert "NO_COLOR" not in text, path.name
        assert not re.search(r"from kinematics(\.robot_file)? import [^\n]*\bload_robot\b", text), path.name
