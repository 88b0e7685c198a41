"""What the front end produces: IR values in SI units, origins and chains, the paper's forms."""

from __future__ import annotations

import math

import pytest

from lang import ir

from langtest_support import codes, compile_text

RAD = math.pi / 180


def program(text: str, files=None) -> ir.Program:
    result = compile_text(text, files)
    assert not [d for d in result.diagnostics if d.is_error], result.diagnostics
    return result.program


def test_paper_forms():
    p = program("MOVEJ 0, 90, -90, -90, 0\nMOVES 350, 0, 200, 0, 90, 0\n"
                "MOVEC 300, 0, 150, 0, 90, 0 VIA 350, 0, 200, 0, 90, 0\n")
    movej, moves, movec = p.instructions
    assert movej.target.joints == (0.0, 90 * RAD, -90 * RAD, -90 * RAD, 0.0)
    assert moves.target.position == (0.35, 0.0, 0.2)
    assert moves.target.orientation == ir.RPY(0.0, math.radians(90), 0.0)
    assert movec.target.position == (0.3, 0.0, 0.15) and movec.via.position == (0.35, 0.0, 0.2)


def test_keywords_are_case_insensitive():
    p = program("movej 0, 90, -90, -90, 0\nMoveS XyZpR(350, 0, 100, -90, 0)\nhome\nOpen\n")
    assert [type(i).__name__ for i in p.instructions] == ["MoveJ", "MoveS", "Home", "Grip"]


def test_acl_five_value_form_is_pitch_roll():
    p = program("POS pick = XYZPR(350, 0, 50, -90, 10)\nMOVES pick\n")
    target = p.instructions[0].target
    assert target.orientation == ir.PitchRoll(math.radians(-90), math.radians(10))
    assert target.name == "pick" and target.span.line == 2


def test_units():
    p = program("MOVES 0.35 m, 0 mm, 100, 0 rad, 90 deg, 0°\nDELAY 250 ms\nDELAY 2 s\n"
                "SPEED 40%\nMOVES 350, 0, 100, 0, 90, 0 SPEED 100 mm/s\n"
                "MOVEJ 0, 90, -90, -90, 0 SPEED 20 %\n")
    moves, d1, d2, speed, lin, joint = p.instructions
    assert moves.target.position == (0.35, 0.0, 0.1)
    assert moves.target.orientation == ir.RPY(0.0, math.radians(90), 0.0)
    assert (d1.seconds, d2.seconds) == (0.25, 2.0)
    assert speed.fraction == 0.4
    assert lin.speed == ir.Speed(linear=0.1)
    assert joint.speed == ir.Speed(fraction=0.2)


def test_named_positions_and_offsets():
    p = program("POS pick = XYZPR(350, 0, 50, -90, 0)\nPOS above = OFFS(pick, 0, 0, 100)\n"
                "JPOS park = JOINTS(0, 90, -90, -90, 0)\n"
                "MOVEJ above\nMOVEJ park\nMOVES OFFS(above, 10, -10, 0)\n")
    above, park, shifted = p.instructions
    assert above.target.position == pytest.approx((0.35, 0.0, 0.15), abs=1e-15)
    assert above.target.name == "above"
    assert isinstance(park.target, ir.JointTarget) and park.target.name == "park"
    assert shifted.target.position == pytest.approx((0.36, -0.01, 0.15), abs=1e-15)
    assert shifted.target.name is None


def test_movej_accepts_cartesian_target():
    p = program("POS pick = XYZPR(350, 0, 50, -90, 0)\nMOVEJ pick\n")
    assert isinstance(p.instructions[0].target, ir.PoseTarget)


def test_repeat_and_call_chains():
    text = ("PROC place(target, h)\n  MOVES OFFS(target, 0, 0, h)\nEND\n"
            "POS pick = XYZPR(350, 0, 50, -90, 0)\n"
            "REPEAT 2\n  CALL place(pick, 30)\nEND\n")
    p = program(text)
    assert len(p.instructions) == 2
    first, second = p.instructions
    assert first.origin.span.line == 2
    assert [(f.kind, f.name, f.iteration, f.span.line) for f in second.origin.chain] == \
        [("loop", "REPEAT", 2, 5), ("call", "place", None, 6)]
    assert first.target.position == (0.35, 0.0, 0.08)


def test_numeric_parameters_with_negation_and_loop_count():
    text = ("PROC wave(n, a)\n  REPEAT n\n    MOVEJ a, 90, -90, -90, 0\n"
            "    MOVEJ -a, 90, -90, -90, 0\n  END\nEND\nCALL wave(3, 20)\n")
    p = program(text)
    assert len(p.instructions) == 6
    assert p.instructions[1].target.joints[0] == math.radians(-20)


def test_parameters_shadow_positions():
    text = ("POS t = XYZPR(300, 0, 50, -90, 0)\nPOS u = XYZPR(350, 0, 50, -90, 0)\n"
            "PROC go(t)\n  MOVES t\nEND\nCALL go(u)\nMOVES t\n")
    first, second = program(text).instructions
    assert first.target.position[0] == 0.35 and second.target.position[0] == 0.3


def test_procedure_may_be_called_before_its_definition():
    assert len(program("CALL go()\nPROC go\n  HOME\nEND\n").instructions) == 1


def test_unused_warnings_do_not_stop_the_program():
    result = compile_text("POS spare = XYZPR(350, 0, 50, -90, 0)\nPROC never()\n  HOME\nEND\n")
    assert codes(result) == ["W010", "W011"] and result.program is not None


def test_uncalled_procedure_body_is_still_checked():
    result = compile_text("PROC never(t)\n  MOVES t\n  MOVES missing\n  DELAY 5 mm\nEND\n")
    assert codes(result) == ["W011", "E010", "E017"]


def test_undefined_name_reported_once_per_use_site_not_per_pass():
    result = compile_text("REPEAT 5\n  MOVES pikc\nEND\nMOVES pikc\n")
    assert codes(result) == ["E010", "E010"]


def test_failed_definition_does_not_cascade():
    result = compile_text("POS pick = XYZPR(350, 0, 50, -90)\nMOVES pick\nMOVES OFFS(pick, 0, 0, 1)\n")
    assert codes(result) == ["E012"]


def test_error_in_procedure_shows_the_call_chain():
    result = compile_text("PROC p(x)\n  DELAY x\nEND\nREPEAT 3\n  CALL p(5 mm)\nEND\n")
    (d,) = result.diagnostics
    assert d.code == "E017"
    assert [f.kind for f in d.chain] == ["loop", "call"]


def test_call_argument_count_has_definition_label():
    result = compile_text("PROC p(a, b)\n  HOME\nEND\nCALL p(1)\n")
    (d,) = result.diagnostics
    assert d.code == "E012" and d.secondary[0].span.line == 1


def test_did_you_mean_for_procedures_and_functions():
    result = compile_text("PROC place()\n  HOME\nEND\nCALL plase()\nMOVES XYZRP(1, 2, 3, 4, 5)\n"
                          "CALL place()\n")
    helps = [d.help for d in result.diagnostics if d.code == "E010"]
    assert helps == ["did you mean `place`?", "did you mean `XYZPR` or `XYZRPY`?"]  # a tie: both


def test_habit_commands_get_a_hint():
    result = compile_text("MOVEL 350, 0, 100, 0, 90, 0\nGOSUB x\n")
    assert [d.help for d in result.diagnostics] == ["did you mean `MOVES`?", "did you mean `CALL`?"]


def test_speed_fix_value_in_json():
    (d,) = compile_text("SPEED 150\n").diagnostics
    assert d.to_json()["fix"] == {"speed_percent": 100}
