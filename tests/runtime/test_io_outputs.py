"""A trace's digital I/O downstream of the interpreter: the planner (SET takes no time, a WAIT
holds for as long as it held in the run), the dry-run summary, the exports and the plots.
Programs without I/O keep every output byte for byte (the goldens in tests/runtime/golden)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from io_support import PICK, io_checked
from lang import ir
from runtime.export import export
from runtime.io_trace import io_trace
from runtime.run_result import from_plan, load
from runtime.summary import render_summary, summarize, summary_json

PERIOD = 0.01


@pytest.fixture(scope="module")
def robot():
    from kinematics import load_robot

    return load_robot(None)


@pytest.fixture(scope="module")
def checked(robot):
    return io_checked(PICK, robot, [(2.5, "met"), (0.0, "assumed")])


def _segments(plan, kind):
    return [s for s in plan.segments if isinstance(s.instruction, kind)]


def test_set_takes_no_time_and_a_wait_holds_its_seconds(checked, robot):
    plan = checked.plan
    sets = _segments(plan, ir.SetOutput)
    waits = _segments(plan, ir.WaitInput)
    assert [s.ticks for s in sets] == [0, 0, 0]
    assert [s.ticks for s in waits] == [250, 0]
    held = waits[0]
    q = plan.at_ticks(np.arange(held.start_tick, held.end_tick + 1)).q
    assert np.ptp(q, axis=0).max() == 0.0  # the arm does not move while it waits
    # the same trace with the first wait assumed is exactly the 2.5 s shorter
    quick = io_checked(PICK, robot, [(0.0, "assumed"), (0.0, "assumed")]).plan
    assert plan.ticks - quick.ticks == 250


def test_a_timeout_holds_the_timeout(robot):
    plan = io_checked(PICK, robot, [(5.0, "timeout"), (0.0, "assumed")]).plan
    assert _segments(plan, ir.WaitInput)[0].ticks == 500


def test_summary_rows_say_how_each_wait_ended(checked, robot):
    summary = summarize(checked.plan, checked.sources)
    rows = {r.line: r for r in summary.rows}
    assert rows[3].command == "SET OUT[1] ON" and rows[3].io == "OUT[1] ON" and rows[3].duration == 0
    assert rows[4].io == "IN[3] ON: met after 2.50 s" and rows[4].duration == pytest.approx(2.5)
    assert rows[9].io == "IN[4] OFF: assumed, no input source"
    text = render_summary(summary)
    assert "[IN[3] ON: met after 2.50 s]" in text
    assert "1 WAIT(s) assumed met at once: no I/O scenario" in text
    document = summary_json(summary)
    wait = next(r for r in document["rows"] if r["line"] == 4)["io"]
    assert wait["outcome"] == "met" and wait["held_s"] == pytest.approx(2.5)
    assert wait["timeout_s"] == 5.0 and wait["channel"] == 3 and wait["on"] is True
    assert "io_note" in document
    timed_out = summarize(io_checked(PICK, robot, [(5.0, "timeout"), (1.0, "met")]).plan,
                          checked.sources)
    assert not timed_out.io_note and "timeout after 5.00 s" in render_summary(timed_out)
    assert all("io" not in r for r in summary_json(timed_out)["rows"] if r["line"] in (2, 5, 6))


def test_named_signals_in_the_summary(robot):
    checked = io_checked(PICK, robot, [(1.0, "met")], names={("OUT", 1): "valve", ("IN", 3): "part"})
    rows = {r.line: r for r in summarize(checked.plan, checked.sources).rows}
    assert rows[3].io == "valve (OUT[1]) ON" and rows[4].io.startswith("part (IN[3]) ON: met")


def test_csv_gains_io_columns(checked, tmp_path):
    path = tmp_path / "io.csv"
    export(str(path), checked.plan, checked.result.program)
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    assert header[-3:] == ["out_1", "out_2", "wait_in"]
    table = np.array([[float(v) for v in line.split(",")[-3:]] for line in lines[1:]])
    io = io_trace(checked.plan)
    first = io.outputs[0].tick
    assert table[first - 1, 0] == 0 and table[first, 0] == 1  # ON from the SET's tick on
    off = io.outputs[1].tick
    assert table[off, 0] == 0 and table[off, 1] == 1
    assert int((table[:, 2] == 3).sum()) == 250 and set(np.unique(table[:, 2])) == {0, 3}


def test_json_gets_a_robolang_io_section_and_ros_stays_a_message(checked, tmp_path):
    export(str(tmp_path / "io.json"), checked.plan, checked.result.program)
    document = json.loads((tmp_path / "io.json").read_text())
    io = document["robolang"]["io"]
    assert [(o["channel"], o["on"], o["line"]) for o in io["outputs"]] == [(1, True, 3), (1, False, 7),
                                                                          (2, True, 8)]
    wait = io["waits"][0]
    assert (wait["channel"], wait["outcome"], wait["timeout_s"], wait["line"]) == (3, "met", 5.0, 4)
    assert wait["seconds"] == pytest.approx(2.5) and io["waits"][1]["outcome"] == "assumed"
    export(str(tmp_path / "io.ros.json"), checked.plan, checked.result.program, "ros")
    ros = json.loads((tmp_path / "io.ros.json").read_text())
    assert set(ros) == {"header", "joint_names", "points"}


def test_npz_gets_io_arrays(checked, tmp_path):
    export(str(tmp_path / "io.npz"), checked.plan, checked.result.program)
    with np.load(tmp_path / "io.npz") as data:
        assert list(data["out_channels"]) == [1, 2]
        assert data["out"].shape == (data["time"].size, 2)
        assert list(data["wait_outcome"]) == ["met", "assumed"]
        assert np.isnan(data["wait_timeout"][1]) and data["wait_timeout"][0] == 5.0
        assert int((data["wait_in"] == 3).sum()) == 250


def test_programs_without_io_export_as_before(robot, tmp_path):
    plain = io_checked("MOVEJ JOINTS(30, 90, -90, -60, 0)\nDELAY 1 s\nHOME\n", robot)
    assert io_trace(plain.plan) is None
    export(str(tmp_path / "p.csv"), plain.plan, plain.result.program)
    assert (tmp_path / "p.csv").read_text().splitlines()[0].endswith(",gripper_m")
    export(str(tmp_path / "p.json"), plain.plan, plain.result.program)
    assert "io" not in json.loads((tmp_path / "p.json").read_text())["robolang"]
    export(str(tmp_path / "p.npz"), plain.plan, plain.result.program)
    with np.load(tmp_path / "p.npz") as data:
        assert "out" not in data.files and "wait_in" not in data.files
    summary = summarize(plain.plan, plain.sources)
    assert not summary.io_note and all(not r.io for r in summary.rows)


@pytest.mark.parametrize("suffix", ["csv", "json", "npz"])
def test_exports_read_back_with_their_io(checked, tmp_path, suffix):
    path = tmp_path / f"io.{suffix}"
    export(str(path), checked.plan, checked.result.program)
    record = load(str(path))
    want = io_trace(checked.plan)
    assert record.io is not None
    assert [(e.tick, e.channel, e.on) for e in record.io.outputs] == \
        sorted([(e.tick, e.channel, e.on) for e in want.outputs])
    held = [(w.start_tick, w.ticks, w.channel) for w in record.io.waits if w.ticks]
    assert held == [(w.start_tick, w.ticks, w.channel) for w in want.waits if w.ticks]
    if suffix != "csv":  # a CSV has no column for how a wait ended
        assert [w.outcome for w in record.io.waits] == ["met", "assumed"]


def test_a_wait_first_and_a_set_at_time_zero(robot, tmp_path):
    checked = io_checked("SET OUT[5] ON\nWAIT IN[2] ON\nMOVEJ JOINTS(30, 90, -90, -60, 0)\n", robot,
                         [(0.5, "met")])
    io = io_trace(checked.plan)
    assert io.outputs[0].tick == 0 and io.waits[0].start_tick == 0 and io.waits[0].ticks == 50
    export(str(tmp_path / "z.csv"), checked.plan, checked.result.program)
    record = load(str(tmp_path / "z.csv"))
    assert [(e.tick, e.channel, e.on) for e in record.io.outputs] == [(0, 5, True)]
    assert [(w.start_tick, w.ticks) for w in record.io.waits] == [(0, 50)]


def test_the_gripper_plot_becomes_an_io_timeline(checked, robot, tmp_path):
    from runtime.plots import figures

    record = from_plan(checked.plan, checked.result.program)
    names = [name for name, _ in figures(record, robot)]
    assert "io_timeline" in names and "gripper" not in names
    figure = dict(figures(record, robot))["io_timeline"]
    lanes = [t.get_text() for t in figure.axes[1].get_yticklabels()]
    assert lanes == ["OUT[1]", "OUT[2]", "IN[3]", "IN[4]"]
    plain = io_checked("MOVEJ JOINTS(30, 90, -90, -60, 0)\nCLOSE\n", robot)
    names = [name for name, _ in figures(from_plan(plain.plan, plain.result.program), robot)]
    assert "gripper" in names and "io_timeline" not in names
    written = record.plot(tmp_path)
    assert (tmp_path / "io_timeline.png").stat().st_size > 10_000 and written


@pytest.mark.parametrize("suffix", ["npz", "csv"])
def test_a_saved_run_keeps_its_io(checked, tmp_path, suffix):
    record = from_plan(checked.plan, checked.result.program)
    record.save(tmp_path / f"run.{suffix}")
    back = load(str(tmp_path / f"run.{suffix}"))
    assert [(e.tick, e.channel, e.on) for e in back.io.outputs] == \
        [(e.tick, e.channel, e.on) for e in sorted(record.io.outputs, key=lambda e: (e.tick, e.channel))]
    assert [(w.start_tick, w.ticks) for w in back.io.waits if w.ticks] == [(315, 250)]


def test_a_simulated_run_carries_the_io_into_its_plots(robot, tmp_path):
    pytest.importorskip("mujoco")
    from runtime.sim import simulate

    checked = io_checked("MOVEJ JOINTS(10, 100, -90, -80, 0)\nSET OUT[1] ON\nWAIT IN[2] ON\nHOME\n",
                         robot, [(0.3, "met")])
    record = simulate(checked.plan, robot, program=checked.result.program)
    assert record.simulated and record.io is not None and record.io.waits[0].ticks == 30
    record.save(tmp_path / "sim.csv")
    header = (tmp_path / "sim.csv").read_text().splitlines()[0].split(",")
    assert header[-2:] == ["out_1", "wait_in"]
    assert (tmp_path / "plots").exists() is False
    record.plot(tmp_path / "plots")
    assert (tmp_path / "plots" / "io_timeline.png").exists()


def test_summary_context_names_the_loop_kind(checked):
    from dataclasses import replace

    from runtime.summary import _context

    instruction = checked.result.program.instructions[1]
    span = instruction.origin.span
    chain = (ir.Frame("loop", "FOR row = 1", span, 2), ir.Frame("loop", "WHILE", span, 3),
             ir.Frame("loop", "REPEAT", span, 1), ir.Frame("call", "pick", span))
    moved = replace(instruction, origin=ir.Origin(span, chain))
    assert _context(moved) == (f"FOR row = 1 at {span.line}; pass 3 of WHILE at {span.line}; "
                               f"pass 1 of REPEAT at {span.line}; in pick from {span.line}")


def test_the_example_scenario_loads_cleanly():
    from pathlib import Path

    from runtime.io_scenario import load_scenario

    inputs, found = load_scenario(Path(__file__).resolve().parents[2] / "examples" / "parts.toml")
    assert inputs is not None and found == []
    assert inputs.value(3, 0.0) is True  # the first part is there
    inputs.output_changed(1, True, 10.0)
    inputs.output_changed(1, False, 20.0)
    assert inputs.value(3, 10.1) is True and inputs.value(3, 10.2) is False
    assert inputs.met_at(3, True, 21.0, None) == 25.0
