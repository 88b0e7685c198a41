"""Exports and plots as a new user met them (issue 10): every export names each setpoint's file,
an exact ROS JointTrajectory shape, `plot` reads what robolang writes, one exit code for a
missing file, equal 3D scales, titles with the script, labels that do not overlap, the error per
joint, and a `run` report that says what was simulated."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from kinematics import default_robot
from runtime.cli.main import main
from runtime.motion.check import check_file
from runtime.plots import equal_cube, figures
from runtime.run_result import RunResult, from_plan, load

ROOT = Path(__file__).resolve().parents[2]
ROBOT = default_robot()
CIRCLE = ROOT / "examples" / "circle_movec.robot"

STATIONS = "POS a = XYZPR(350, -50, 150, -90, 0)\nMOVEJ XYZPR(300, 0, 200, -90, 0)\n"
MAIN = 'INCLUDE "stations.robot"\nMOVES a SPEED 80 mm/s\nDELAY 0.2\nMOVEJ XYZPR(300, 60, 200, -90, 0)\n'


@pytest.fixture
def included(tmp_path):
    (tmp_path / "stations.robot").write_text(STATIONS)
    (tmp_path / "main.robot").write_text(MAIN)
    return tmp_path


def _dryrun(capsys, *argv) -> int:
    code = main(["dryrun", *argv])
    capsys.readouterr()
    return code


def _sources_of_each_setpoint(folder, capsys) -> dict[str, list[tuple[str, int]]]:
    """(file name, line) of every setpoint, read back from each export format."""
    got = {}
    for fmt in ("csv", "json", "npz"):
        out = folder / f"sp.{fmt}"
        assert _dryrun(capsys, str(folder / "main.robot"), "-o", str(out)) == 0
        if fmt == "csv":
            rows = list(csv.DictReader(io.StringIO(out.read_text())))
            got[fmt] = [(Path(r["file"]).name, int(r["line"])) for r in rows]
        elif fmt == "json":
            extras = json.loads(out.read_text())["robolang"]
            got[fmt] = [(Path(extras["files"][f]).name, n) for f, n in zip(extras["file"], extras["line"])]
        else:
            with np.load(out) as data:
                got[fmt] = [(Path(str(data["files"][f])).name, int(n)) for f, n in zip(data["file"], data["line"])]
    return got


def test_every_export_names_the_file_of_each_setpoint(included, capsys):
    got = _sources_of_each_setpoint(included, capsys)
    assert got["csv"] == got["json"] == got["npz"]
    sources = set(got["csv"])
    # line 2 exists in both files: only the file tells the MOVEJ in stations.robot from the MOVES in main
    assert ("stations.robot", 2) in sources and ("main.robot", 2) in sources
    assert ("main.robot", 4) in sources


# ROS 2 message definitions (ros2/common_interfaces, trajectory_msgs/msg/JointTrajectory.msg and
# JointTrajectoryPoint.msg; std_msgs/msg/Header.msg; builtin_interfaces Time and Duration: int32
# sec, uint32 nanosec). A message loader (rosidl_runtime_py.set_message_fields) rejects any key
# that is not a field, so the shape must match exactly.
DURATION = {"sec": int, "nanosec": int}
ROS_SHAPE = {
    "header": {"stamp": DURATION, "frame_id": str},
    "joint_names": [str],
    "points": [{"positions": [float], "velocities": [float], "accelerations": [float],
                "effort": [float], "time_from_start": DURATION}],
}


def _conforms(value, shape, where="msg") -> None:
    if isinstance(shape, dict):
        assert isinstance(value, dict) and set(value) == set(shape), f"{where}: keys {sorted(value)}"
        for key, inner in shape.items():
            _conforms(value[key], inner, f"{where}.{key}")
    elif isinstance(shape, list):
        assert isinstance(value, list), where
        for k, item in enumerate(value):
            _conforms(item, shape[0], f"{where}[{k}]")
    elif shape is float:
        assert isinstance(value, (int, float)) and not isinstance(value, bool) and np.isfinite(value), where
    else:
        assert isinstance(value, shape) and not isinstance(value, bool), where


def test_ros_format_is_exactly_a_joint_trajectory_message(included, capsys):
    out = included / "traj.json"
    assert _dryrun(capsys, str(included / "main.robot"), "-o", str(out), "--output-format", "ros") == 0
    message = json.loads(out.read_text())
    _conforms(message, ROS_SHAPE)
    assert message["joint_names"] == list(ROBOT.joint_names)
    points = message["points"]
    for point in points:
        assert len(point["positions"]) == len(point["velocities"]) == len(point["accelerations"]) == 5
        assert point["effort"] == []
        assert 0 <= point["time_from_start"]["nanosec"] < 1_000_000_000
        assert 0 <= point["time_from_start"]["sec"] < 2 ** 31
    times = [p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9 for p in points]
    assert np.allclose(np.diff(times), ROBOT.controller_period)
    docs = (ROOT / "docs" / "dryrun.md").read_text()
    assert "--output-format ros" in docs and "time_from_start" in docs


def test_ros_to_stdout(included, capsys):
    assert main(["dryrun", str(included / "main.robot"), "-o", "-", "--output-format", "ros"]) == 0
    captured = capsys.readouterr()
    _conforms(json.loads(captured.out), ROS_SHAPE)
    assert "cycle time" in captured.err


@pytest.mark.parametrize("fmt", ["csv", "json", "ros", "npz"])
def test_plot_reads_every_dryrun_export(included, capsys, fmt):
    suffix = "json" if fmt == "ros" else fmt
    out = included / f"sp.{suffix}"
    assert _dryrun(capsys, str(included / "main.robot"), "-o", str(out), "--output-format", fmt) == 0
    assert main(["plot", str(out), "-o", str(included / "plots")]) == 0
    captured = capsys.readouterr()
    assert "planned motion" in captured.out and "E001" not in captured.err
    record = load(str(out))
    planned = from_plan(check_file(str(included / "main.robot"), ROBOT).plan,
                        check_file(str(included / "main.robot"), ROBOT).result.program)
    assert np.allclose(record.q_ref, planned.q_ref, atol=1e-9)
    assert np.allclose(record.time, planned.time, atol=1e-9)
    if fmt != "ros":  # the ROS message carries no source lines
        assert np.array_equal(record.line, planned.line)
        assert [record.files[f] for f in record.file] == [planned.files[f] for f in planned.file]


def test_plot_recognises_an_export_by_its_content(included, capsys):
    out = included / "setpoints"
    assert _dryrun(capsys, str(included / "main.robot"), "-o", str(out), "--output-format", "npz") == 0
    assert main(["plot", str(out), "-o", str(included / "plots")]) == 0
    assert "planned motion" in capsys.readouterr().out


@pytest.mark.parametrize("name", ["missing.robot", "missing.npz", "missing.csv", "missing.json", "missing"])
def test_a_missing_file_gives_one_exit_code_whatever_its_extension(tmp_path, capsys, name):
    assert main(["plot", str(tmp_path / name), "-o", str(tmp_path / "plots")]) == 1
    assert "cannot read" in capsys.readouterr().err
    assert main(["check", str(tmp_path / name)]) == 1


def test_plot_refuses_stdout_as_its_folder(capsys):
    assert main(["plot", str(CIRCLE), "-o", "-"]) == 2
    assert "folder" in capsys.readouterr().err


def _base_sweep() -> RunResult:
    """A planned record that only turns the base: the tool tip sweeps an arc at one height."""
    n = 200
    q = np.tile(np.array(ROBOT.home, dtype=float), (n, 1))
    q[:, 0] = np.linspace(-1.0, 1.0, n)
    return RunResult(ROBOT.joint_names, np.arange(n) * 0.01, q, np.zeros_like(q), np.ones(n, int),
                     np.zeros(n), script="flat.robot")


def _spans(axes) -> list[float]:
    return [np.ptp(axes.get_xlim()), np.ptp(axes.get_ylim()), np.ptp(axes.get_zlim())]


def test_3d_tool_path_has_equal_scales_for_a_circle(capsys):
    checked = check_file(str(CIRCLE), ROBOT)
    record = from_plan(checked.plan, checked.result.program)
    space = dict(figures(record, ROBOT))["tool_path_3d"].axes[0]
    spans = _spans(space)
    assert np.allclose(spans, spans[0])
    assert np.allclose(space.get_box_aspect(), space.get_box_aspect()[0])


def test_3d_tool_path_does_not_stretch_a_flat_path():
    record = _base_sweep()
    space = dict(figures(record, ROBOT))["tool_path_3d"].axes[0]
    spans = _spans(space)
    assert np.allclose(spans, spans[0]) and spans[2] > 100  # the z axis is not blown up to ±0.04 mm


def test_equal_cube_edge_cases():
    centre, half = equal_cube(np.array([[1.0, 2.0, 3.0]]))  # a still tip: the minimum cube
    assert np.allclose(centre, [1, 2, 3]) and half == pytest.approx(5.0)
    centre, half = equal_cube(np.array([[np.nan, 0, 0], [0, 0, 0], [100, 0, 0]]))
    assert np.allclose(centre, [50, 0, 0]) and half == pytest.approx(52.5)
    assert equal_cube(np.full((3, 3), np.inf))[1] == pytest.approx(5.0)


LONG = 'INCLUDE "stations.robot"\n' + "".join(
    f"MOVES XYZPR({300 + k % 5 * 10}, {-40 + k % 7 * 12}, 150, -90, 0) SPEED 150 mm/s\n" for k in range(60))


@pytest.fixture(scope="module")
def long_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("long")
    (folder / "stations.robot").write_text(STATIONS)
    (folder / "long.robot").write_text(LONG)
    assert main(["run", str(folder / "long.robot"), "--out", str(folder / "run.npz"), "--format", "json"]) == 0
    return folder


def test_tracking_error_labels_do_not_overlap_in_a_long_program(long_run):
    record = load(str(long_run / "run.npz"))
    figure = dict(figures(record, ROBOT, 0.0325))["tracking_error"]
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    labels = [t for t in figure.axes[0].texts if t.get_gid() == "source-label"]
    assert len(labels) >= 10
    boxes = [t.get_window_extent(renderer) for t in labels]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not a.overlaps(b), (a, b)
    texts = {t.get_text() for t in labels}
    assert any(t.startswith("stations.robot:") for t in texts) and any(t.startswith("long.robot:") for t in texts)


def test_every_title_names_the_script(long_run, capsys):
    record = load(str(long_run / "run.npz"))
    for name, figure in figures(record, ROBOT, 0.0325):
        titles = [a.get_title() for a in figure.axes if a.get_title()]
        assert titles and all("long.robot" in t for t in titles), name


def test_saved_run_csv_names_files_too(long_run, capsys):
    assert main(["run", str(long_run / "long.robot"), "--out", str(long_run / "run.csv"), "--format", "json"]) == 0
    capsys.readouterr()
    a, b = load(str(long_run / "run.csv")), load(str(long_run / "run.npz"))
    assert [a.files[f] for f in a.file] == [b.files[f] for f in b.file]
    assert np.allclose(a.q, b.q, atol=1e-9)


@pytest.mark.parametrize("feedforward", [False, True])
def test_run_says_what_was_simulated_and_what_settled_means(tmp_path, capsys, feedforward):
    script = tmp_path / "short.robot"
    script.write_text("MOVEJ XYZPR(300, 0, 200, -90, 0)\nDELAY 0.5\n")
    assert main(["run", str(script)] + (["--feedforward"] if feedforward else [])) == 0
    out = capsys.readouterr().out.splitlines()
    first = out[0]
    assert first.startswith(f"simulated {script} on the {ROBOT.name} for ")
    duration = check_file(str(script), ROBOT).plan.duration
    assert f"for {duration:.2f} s" in first and "PID" in first
    assert ("feedforward" in first) and (("no feedforward" in first) != feedforward)
    assert any(line.startswith("settled: the tool tip stays within 0.5 mm") for line in out)
    assert main(["run", str(script), "--format", "json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["simulated"]["script"] == str(script) and document["settle_band_mm"] == 0.5
