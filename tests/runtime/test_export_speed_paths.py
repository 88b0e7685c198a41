"""The fast export paths (issue 17) write exactly what value-by-value formatting wrote."""

import io
import zipfile

import numpy as np
from hypothesis import given, strategies as st

from kinematics import default_robot
from runtime.export import csv_text, write_csv
from runtime.npz import write_npz
from runtime.pipeline import check_source
from runtime.provenance import provenance
from runtime.setpoints import iter_blocks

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
