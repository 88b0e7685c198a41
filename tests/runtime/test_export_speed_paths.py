"""The fast export paths (issue 17) write exactly what value-by-value formatting wrote."""

import dataclasses
import io
import json
import zipfile

import numpy as np
import pytest
from hypothesis import given, strategies as st

from kinematics import default_robot
from runtime.export import _point_template, _point_values, _points_text, csv_text, write_csv
from runtime.row_cache import TEXT_BUDGET, RowTexts
from runtime.npz import write_npz
from runtime.motion.check import check_source
from runtime.provenance import provenance
from runtime.motion.setpoints import iter_blocks

PROGRAM = "HOME\nMOVEJ JOINTS(10, 100, -80, -80, 20)\nCLOSE\nMOVES XYZPR(300, 0, 200, -90, 0)\nDELAY 0.3\n"
# passes that replay the same blocks of joint values (what the row cache formats once)
REPEATED = ("POS a = XYZPR(300, -150, 100, -90, 0)\nPOS b = XYZPR(330, 120, 250, -90, 0)\n"
            "REPEAT 3\n  MOVEJ a\n  MOVES b\n  OPEN\n  DELAY 0.2\n  CLOSE\nEND\n")


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_printf_g_equals_format_g_for_every_finite_float(x):
    assert "%.12g" % x == format(x, ".12g")


@pytest.mark.parametrize("program", [PROGRAM, REPEATED])
@pytest.mark.parametrize("budget", [0, TEXT_BUDGET])
def test_csv_block_template_equals_value_by_value_formatting(program, budget, monkeypatch):
    """With the row cache and without it (budget 0: nothing kept), REPEATs included."""
    import runtime.row_cache as row_cache

    monkeypatch.setattr(row_cache, "TEXT_BUDGET", budget)
    checked = check_source(program, "prog.robot", default_robot())
    plan, program = checked.plan, checked.result.program
    out = io.StringIO()
    write_csv(out, plan, program)
    where = provenance(program)
    lines = [out.getvalue().split("\n", 1)[0]]
    for block in iter_blocks(plan):
        for k in range(len(block)):
            i = int(block.instruction[k])
            values = np.concatenate((block.q[k], block.qd[k], block.qdd[k]))
            lines.append(",".join([format(float(block.time[k]), ".12g"), csv_text(where.files[where.file[i]]),
                                   str(where.line[i]), str(i)] + [format(float(v), ".12g") for v in values]
                                  + [format(float(block.gripper[k]), ".12g")]))
    assert out.getvalue() == "\n".join(lines) + "\n"


def test_npz_same_arrays_same_bytes_and_loadable():
    arrays = {"q": np.linspace(0.0, 1.0, 3000).reshape(-1, 5), "line": np.arange(600)}
    first, second = io.BytesIO(), io.BytesIO()
    write_npz(first, arrays)
    write_npz(second, arrays)
    assert first.getvalue() == second.getvalue()
    with zipfile.ZipFile(io.BytesIO(first.getvalue())) as archive:
        assert all(info.compress_type == zipfile.ZIP_DEFLATED for info in archive.infolist())
    loaded = np.load(io.BytesIO(first.getvalue()))
    assert np.array_equal(loaded["q"], arrays["q"]) and np.array_equal(loaded["line"], arrays["line"])


def _points_by_json(block, nanos_per_tick):
    points = []
    for k in range(len(block)):
        seconds, nanos = divmod(int(block.tick[k]) * nanos_per_tick, 1_000_000_000)
        points.append(json.dumps({"positions": block.q[k].tolist(), "velocities": block.qd[k].tolist(),
                                  "accelerations": block.qdd[k].tolist(), "effort": [],
                                  "time_from_start": {"sec": seconds, "nanosec": nanos}}))
    return ",".join(points)


@pytest.mark.parametrize("program", [PROGRAM, REPEATED])
def test_trajectory_points_template_equals_json_dumps_per_point(program):
    plan = check_source(program, "prog.robot", default_robot()).plan
    head, stamp = _point_template(plan.robot.dof)
    values = RowTexts(_point_values(head))
    for block in iter_blocks(plan):
        assert _points_text(block, 10_000_000, stamp, values) == _points_by_json(block, 10_000_000)
    if program == REPEATED:  # the passes' blocks were kept once
        assert len(values._kept) < sum(1 for _ in iter_blocks(plan))


def test_row_cache_keeps_identical_values_only_and_stops_at_its_budget():
    calls = []

    def render(arrays):
        calls.append(1)
        return [repr(v) for v in arrays[0].tolist()]
    cache = RowTexts(render, budget=200)
    a = np.array([0.0, 1.5])
    assert cache.rows(a) == ["0.0", "1.5"] and cache.rows(a.copy()) == ["0.0", "1.5"] and len(calls) == 1
    assert cache.rows(np.array([-0.0, 1.5])) == ["-0.0", "1.5"] and len(calls) == 2  # -0.0 is its own
    big = np.arange(100.0)
    assert cache.rows(big) == [repr(v) for v in big.tolist()]
    cache.rows(big)
    assert len(calls) == 4  # over the budget: formatted each time, never kept


def test_trajectory_points_with_non_finite_values_are_spelled_as_json_does():
    plan = check_source(PROGRAM, "prog.robot", default_robot()).plan
    block = next(b for b in iter_blocks(plan) if len(b) > 3)
    q = block.q.copy()
    q[1, 2], q[2, 0], q[3, 4] = np.nan, np.inf, -0.0
    broken = dataclasses.replace(block, q=q)
    head, stamp = _point_template(5)
    text = _points_text(broken, 10_000_000, stamp, RowTexts(_point_values(head)))
    assert text == _points_by_json(broken, 10_000_000) and "NaN" in text and "Infinity" in text
