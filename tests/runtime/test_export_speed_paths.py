"""The fast export paths (issue 17) write exactly what value-by-value formatting wrote."""

import dataclasses
import io
import json
import zipfile

import numpy as np
from hypothesis import given, strategies as st

from kinematics import default_robot
from runtime.export import _point_template, _points_text, csv_text, write_csv
from runtime.npz import write_npz
from runtime.motion.check import check_source
from runtime.provenance import provenance
from runtime.motion.setpoints import iter_blocks

PROGRAM = "HOME\nMOVEJ JOINTS(10, 100, -80, -80, 20)\nCLOSE\nMOVES XYZPR(300, 0, 200, -90, 0)\nDELAY 0.3\n"


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_printf_g_equals_format_g_for_every_finite_float(x):
    assert "%.12g" % x == format(x, ".12g")


def test_csv_block_template_equals_value_by_value_formatting():
    checked = check_source(PROGRAM, "prog.robot", default_robot())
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


def test_trajectory_points_template_equals_json_dumps_per_point():
    plan = check_source(PROGRAM, "prog.robot", default_robot()).plan
    template = _point_template(plan.robot.dof)
    for block in iter_blocks(plan):
        assert _points_text(block, 10_000_000, template) == _points_by_json(block, 10_000_000)


def test_trajectory_points_with_non_finite_values_are_spelled_as_json_does():
    plan = check_source(PROGRAM, "prog.robot", default_robot()).plan
    block = next(b for b in iter_blocks(plan) if len(b) > 3)
    q = block.q.copy()
    q[1, 2], q[2, 0], q[3, 4] = np.nan, np.inf, -0.0
    broken = dataclasses.replace(block, q=q)
    text = _points_text(broken, 10_000_000, _point_template(5))
    assert text == _points_by_json(broken, 10_000_000) and "NaN" in text and "Infinity" in text
