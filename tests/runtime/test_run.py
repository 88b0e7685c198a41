"""`robolang run` and `robolang plot`: the tracking report, saved runs, figures, progress bar."""

from __future__ import annotations

import io
import json
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pytest

from kinematics import default_robot
from runtime.cli.main import main
from runtime.cli.progress import ProgressBar
from runtime.motion.check import check_file, check_source
from runtime.plots import figures
from runtime.report import tracking_report
from runtime.run_result import RunResult, from_plan, load

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "pick_and_place.robot"
ROBOT = default_robot()
SHORT = "MOVEJ XYZPR(300, 0, 200, -90, 0)\nMOVES XYZPR(300, 0, 150, -90, 0) SPEED 80 mm/s\nDELAY 1.5 s\n"


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """One simulated run of the example, saved as .npz and .csv, with its figures."""
    folder = tmp_path_factory.mktemp("run")
    code = main(["run", str(EXAMPLE), "--out", str(folder / "run.npz"), "--plots", str(folder / "plots"),
                 "--format", "json"])
    main(["run", str(EXAMPLE), "--out", str(folder / "run.csv"), "--format", "json"])
    return code, folder


def test_run_passes_the_paper_tolerance(simulated, capsys):
    code, _ = simulated
    assert code == 0


def test_report_numbers(capsys, tmp_path):
    script = tmp_path / "short.robot"
    script.write_text(SHORT)
    assert main(["run", str(script), "--format", "json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["passed"] and 0 < report["max_tip_error_mm"] < 32.5
    assert [j["name"] for j in report["joints"]] == list(ROBOT.joint_names)
    assert all(j["rms_error_deg"] <= j["max_error_deg"] for j in report["joints"])
    assert report["worst_line"] in (1, 2, 3)
    # the MOVES ends, then DELAY holds: the arm has time to settle at that stop point
    moves_stop = [s for s in report["stops"] if s["line"] == 2][0]
    assert moves_stop["settle_time_s"] is not None and moves_stop["settle_time_s"] < 1.0


def test_tight_tolerance_fails_with_exit_1(capsys, tmp_path):
    script = tmp_path / "short.robot"
    script.write_text(SHORT)
    assert main(["run", str(script), "--tolerance", "0.01"]) == 1
    assert "FAIL: max tool-tip deviation" in capsys.readouterr().out


def test_feedforward_tracks_tighter(capsys, tmp_path):
    script = tmp_path / "short.robot"
    script.write_text(SHORT)
    main(["run", str(script), "--format", "json"])
    plain = json.loads(capsys.readouterr().out)["max_tip_error_mm"]
    main(["run", str(script), "--format", "json", "--feedforward"])
    forward = json.loads(capsys.readouterr().out)["max_tip_error_mm"]
    assert forward < plain / 2


def test_report_max_error_is_the_largest_tip_deviation():
    checked = check_source(SHORT, "t.robot", ROBOT)
    planned = from_plan(checked.plan, checked.result.program)
    rng = np.random.default_rng(0)
    offset = rng.normal(0, 1e-3, planned.q_ref.shape)
    offset[40] = 0.02  # one sample far off
    record = RunResult(planned.joint_names, planned.time, planned.q_ref, planned.qd_ref, planned.line,
                       planned.gripper_ref, planned.q_ref + offset, planned.qd_ref, np.zeros_like(offset),
                       planned.gripper_ref)
    report = tracking_report(record, checked.plan, ROBOT, tolerance=0.0325)
    from kinematics import tip_positions

    expected = np.linalg.norm(tip_positions(ROBOT.geometry, record.q) - tip_positions(ROBOT.geometry, record.q_ref), axis=1)
    assert report.max_tip_error == pytest.approx(expected.max())
    assert report.max_tip_time == pytest.approx(record.time[40])
    assert report.joints[0].max_error == pytest.approx(np.abs(offset[:, 0]).max())


@pytest.mark.parametrize("suffix", ["npz", "csv"])
def test_saved_run_loads_back(simulated, suffix):
    _, folder = simulated
    record = load(str(folder / f"run.{suffix}"))
    assert record.simulated and record.torque is not None
    assert record.joint_names == ROBOT.joint_names
    other = load(str(folder / ("run.csv" if suffix == "npz" else "run.npz")))
    for name in ("time", "q_ref", "q", "torque", "gripper"):
        assert np.allclose(getattr(record, name), getattr(other, name), atol=1e-9)


def test_save_and_load_a_planned_record(tmp_path):
    checked = check_file(str(EXAMPLE), ROBOT)
    record = from_plan(checked.plan, checked.result.program)
    record.save(str(tmp_path / "p.npz"))
    again = load(str(tmp_path / "p.npz"))
    assert not again.simulated and np.array_equal(again.q_ref, record.q_ref)


def test_loading_something_else_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "notes.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a saved robolang run"):
        load(str(bad))
    assert main(["plot", str(bad), "-o", str(tmp_path / "out")]) == 2
    assert "not a saved robolang run" in capsys.readouterr().err


@pytest.mark.parametrize("drop", ["shoulder_rad_s", "wrist_roll_rad_s"])
def test_a_dryrun_csv_without_a_joint_column_is_refused_by_name(tmp_path, drop):
    """The loader checks what a file gave before it makes a RunResult (whose setpoint arrays
    are never None): a joint's speed column missing is named, not a crash later."""
    good = tmp_path / "short.csv"
    script = tmp_path / "short.robot"
    script.write_text(SHORT)
    assert main(["dryrun", str(script), "-o", str(good)]) == 0
    assert np.array_equal(load(str(good)).q_ref[:, 2], np.loadtxt(good, delimiter=",", skiprows=1,
                                                                 usecols=6))
    rows = [line.split(",") for line in good.read_text().splitlines()]
    k = rows[0].index(drop)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(",".join(r[:k] + r[k + 1:]) for r in rows) + "\n")
    with pytest.raises(ValueError, match="missing qd_ref"):
        load(str(bad))


def test_plot_files_are_valid_png_and_svg(simulated):
    _, folder = simulated
    plots = folder / "plots"
    names = sorted(p.stem for p in plots.glob("*.png"))
    assert names == sorted(p.stem for p in plots.glob("*.svg"))
    assert set(names) == {"joint_1_base", "joint_2_shoulder", "joint_3_elbow", "joint_4_wrist_pitch",
                          "joint_5_wrist_roll", "tool_xyz", "tool_path_3d", "tracking_error", "gripper"}
    for png in plots.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for svg in plots.glob("*.svg"):
        assert ElementTree.parse(svg).getroot().tag.endswith("svg")


def test_figures_have_the_expected_axes_and_lines(simulated):
    _, folder = simulated
    record = load(str(folder / "run.npz"))
    made = dict(figures(record, ROBOT, tolerance=0.0325))
    for k in range(5):
        figure = made[f"joint_{k + 1}_{ROBOT.joint_names[k]}"]
        assert len(figure.axes) == 3  # angle, speed, and the error, which the two lines above hide
        assert [len(a.get_lines()) for a in figure.axes] == [2, 2, 2]  # expected (red), actual (blue); error, zero
        assert figure.axes[0].get_lines()[0].get_color() == "tab:red"
        assert [a.get_ylabel() for a in figure.axes] == ["angle (deg)", "speed (deg/s)", "error (deg)"]
        error = figure.axes[2].get_lines()[0].get_ydata()
        assert np.allclose(error, np.degrees(record.q[:, k] - record.q_ref[:, k]))
    assert [len(a.get_lines()) for a in made["tool_xyz"].axes] == [2, 2, 2]
    assert [a.get_ylabel() for a in made["tool_xyz"].axes] == ["X (mm)", "Y (mm)", "Z (mm)"]
    assert len(made["tool_path_3d"].axes[0].get_lines()) == 2
    assert len(made["tracking_error"].axes[0].get_lines()) == 2  # deviation and tolerance
    assert len(made["tracking_error"].axes[1].get_lines()) == 6  # each joint's error, and zero
    assert len(made["gripper"].axes[0].get_lines()) == 2


def test_plot_from_a_script_shows_the_planned_motion_only(tmp_path, capsys):
    assert main(["plot", str(EXAMPLE), "-o", str(tmp_path)]) == 0
    assert "planned motion" in capsys.readouterr().out
    assert not (tmp_path / "tracking_error.png").exists()
    checked = check_file(str(EXAMPLE), ROBOT)
    made = dict(figures(from_plan(checked.plan, checked.result.program), ROBOT))
    assert [len(a.get_lines()) for a in made["joint_1_base"].axes] == [1, 1]


def test_script_errors_stop_run_before_simulating(tmp_path, capsys):
    bad = tmp_path / "bad.robot"
    bad.write_text("MOVEJ XYZPR(900, 0, 300, -90, 0)\n")
    assert main(["run", str(bad)]) == 1
    assert "E020" in capsys.readouterr().err


def test_bad_options_are_usage_errors(tmp_path, capsys):
    assert main(["run", str(EXAMPLE), "--out", str(tmp_path / "x.txt")]) == 2
    assert main(["run", str(EXAMPLE), "--tolerance", "-1"]) == 2


def test_robot_without_dynamics_cannot_be_simulated(tmp_path, capsys):
    text = (ROOT / "kinematics" / "data" / "scorbot_er_vplus.toml").read_text()
    cut = text.index("[joints.dynamics]") if "[joints.dynamics]" in text else None
    assert cut is not None
    kinematic = []
    skipping = False
    for line in text.splitlines():
        if line.startswith("[joints."):
            skipping = True
            continue
        if line.startswith("[[joints]]") or (line.startswith("[") and not line.startswith("[joints.")):
            skipping = False
        if not skipping:
            kinematic.append(line)
    robot_file = tmp_path / "kinematic.toml"
    robot_file.write_text("\n".join(kinematic) + "\n")
    assert main(["--robot", str(robot_file), "check", str(EXAMPLE)]) == 0
    capsys.readouterr()
    assert main(["--robot", str(robot_file), "run", str(EXAMPLE)]) == 2
    err = capsys.readouterr().err
    assert "cannot simulate" in err and "Traceback" not in err


def test_progress_bar_is_quiet_off_a_terminal():
    stream = io.StringIO()
    bar = ProgressBar(stream)
    bar(5, 10)
    bar.close()
    assert stream.getvalue() == ""


def test_progress_bar_draws_on_a_terminal(monkeypatch):
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr("runtime.cli.progress.SHOW_AFTER", 0.0)
    stream = Terminal()
    bar = ProgressBar(stream)
    bar(10, 10)
    bar.close()
    assert "100%" in stream.getvalue()
