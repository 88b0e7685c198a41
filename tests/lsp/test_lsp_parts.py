"""The server's pieces on their own: positions, reach margin, fix edits, the symbol index."""

from __future__ import annotations

import math

import numpy as np
import pytest
from lsprotocol import types

from kinematics import Arm, default_robot
from lang.compiler import compile_source
from lang.source import SourceFile
from runtime.lsp import convert
from runtime.lsp.actions import fixes, number
from runtime.lsp.index import build_index
from runtime.lsp.motion import limit_margin, reach_margin


def test_columns_count_utf16_units_and_survive_lone_surrogates():
    source = SourceFile.from_text("t.robot", "# 😀é\nMOVEJ \udcff p\n")
    assert convert.position(source, source.text.index("é"), "utf-16") == types.Position(line=0, character=4)
    assert convert.position(source, source.text.index("é"), "utf-32") == types.Position(line=0, character=3)
    assert convert.position(source, source.text.index("é"), "utf-8") == types.Position(line=0, character=6)
    after = source.text.index("p")
    assert convert.position(source, after, "utf-16").character == 8
    assert convert.offset(source, types.Position(line=1, character=8), "utf-16") == after


def test_out_of_range_positions_have_no_offset_and_long_lines_clamp():
    source = SourceFile.from_text("t.robot", "HOME\n")
    assert convert.offset(source, types.Position(line=7, character=0), "utf-16") is None
    assert convert.offset(source, types.Position(line=0, character=999), "utf-16") == 4


@pytest.mark.parametrize("joints", [(0, 0.5, 0, 0, 0), (0, 0.5, -1.0, 0.3, 0), (0.3, 1.2, -1.6, -0.5, 0)])
def test_reach_margin_matches_the_wrist_centre_from_forward_kinematics(joints):
    robot = default_robot()
    g = robot.geometry
    poses = Arm.from_model(robot).forward(joints)
    pitch, q1 = float(poses.pitch[0]), joints[0]
    approach = np.array([math.cos(pitch) * math.cos(q1), math.cos(pitch) * math.sin(q1), math.sin(pitch)])
    wrist = poses.positions[0] - g.d5 * approach
    shoulder = np.array([g.a1 * math.cos(q1), g.a1 * math.sin(q1), g.d1])
    expected = (g.wrist_reach_max - np.linalg.norm(wrist - shoulder)) * 1000
    assert reach_margin(robot, joints) == pytest.approx(expected, abs=1e-6)


def test_stretched_arm_has_zero_reach_margin_and_limit_margin_names_the_joint():
    robot = default_robot()
    assert reach_margin(robot, (0, 0.5, 0, 0, 0)) == pytest.approx(0, abs=1e-9)
    joints = list(robot.home)
    joints[1] = robot.upper[1] - math.radians(2)
    joint, margin = limit_margin(robot, joints)
    assert joint == 2 and margin == pytest.approx(2, abs=1e-9)


def test_fix_numbers_are_written_plainly():
    assert [number(v) for v in (100, 441.1, -0.0, 2.50, 1e-4)] == ["100", "441.1", "0", "2.5", "0"]


def test_a_named_target_is_fixed_at_its_definition():
    text = "POS far = XYZPR(2000, 0, 100, -90, 0)\nMOVEJ far\n"
    source = SourceFile.from_text("t.robot", text)
    index = build_index({"t.robot": source})
    start = text.rindex("far")
    (fix,) = fixes("E020", {"position_mm": [441.1, 0.0, 325.0]}, source, start, start + 3, None, index)
    (edit,) = fix.edits
    assert text[:edit.start] + edit.text + text[edit.end:] == \
        "POS far = XYZPR(441.1, 0, 325, -90, 0)\nMOVEJ far\n"


def test_a_joint_limit_fix_edits_that_joint_of_a_literal():
    text = "MOVEJ JOINTS(0, 150, -90, -90, 0)\n"
    source = SourceFile.from_text("t.robot", text)
    start, end = text.index("JOINTS"), text.index(")") + 1
    (fix,) = fixes("E023", {"joint": 2, "value_deg": 130.0}, source, start, end, None, None)
    assert fix.edits[0].text == "JOINTS(0, 130, -90, -90, 0)"


def test_the_index_resolves_parameters_before_positions():
    text = "POS p = XYZPR(350, 0, 100, -90, 0)\nPROC go(p)\n  MOVEJ p\nEND\nCALL go(p)\n"
    result = compile_source(text, "t.robot")
    index = build_index(result.sources)
    inside, outside = text.index("MOVEJ p") + 6, text.rindex("p")
    assert index.at("t.robot", inside)[0].kind == "PARAM"
    assert index.at("t.robot", outside)[0].kind == "POS"
    assert [s.line for s in index.uses(index.at("t.robot", outside)[0].key)] == [5]


def test_a_slowed_path_gets_the_tool_speed_the_joints_allow():
    from runtime.motion.check import check_source

    robot = default_robot()
    for text in ("MOVEJ XYZPR(300, 0, 200, -90, 0)\nMOVES XYZPR(300, 0, 100, -90, 0)  # down\n",
                 "MOVEJ XYZPR(300, 0, 200, -90, 0)\nMOVES XYZPR(300, 0, 100, -90, 0) SPEED 90%\n"):
        checked = check_source(text, "t.robot", robot)
        (warning,) = [d for d in checked.diagnostics if d.code == "W033"]
        source = SourceFile.from_text("t.robot", text)
        program = compile_source(text, "t.robot").program
        span = warning.primary.span
        (fix,) = fixes("W033", dict(warning.fix), source, span.start, span.end, program, None)
        (edit,) = fix.edits
        repaired = text[:edit.start] + edit.text + text[edit.end:]
        assert f"SPEED {math.floor(dict(warning.fix)['speed_mm_s'])} mm/s" in repaired
        assert repaired.count("SPEED") == 1 and repaired.endswith("mm/s  # down\n") == text.endswith("# down\n")
        again = check_source(repaired, "t.robot", robot)
        assert not [d for d in again.diagnostics if d.code == "W033"]


def test_the_index_of_a_3000_deep_repeat_and_offs_nest_lists_every_reference_in_order():
    # Fuzzing found a RecursionError (hover, definition, rename) for nests the parser takes.
    depth = 3000
    text = ("POS a = XYZPR(1, 2, 3, 4, 5)\n" + "REPEAT 2\n" * depth
            + "MOVEJ " + "OFFS(" * depth + "a" + ", 0, 0, b)" * depth + "\n" + "END\n" * depth)
    index = build_index({"t.robot": SourceFile.from_text("t.robot", text)})
    assert index is not None
    assert [r.name for r in index.references] == ["a"] + ["b"] * depth
    assert index.references[0].span.line == depth + 2
