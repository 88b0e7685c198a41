"""The language server, driven through a real LSP client over stdio (pytest-lsp)."""

from __future__ import annotations

import pytest
import pytest_lsp
from lsprotocol import types
from pytest_lsp import LanguageClient

from lsp_support import (CONFIG, EXAMPLES, Checks, apply_edits, initialize_params, open_document,
                         position_of, replace_text)

pytestmark = pytest.mark.asyncio(loop_scope="function")


@pytest_lsp.fixture(config=CONFIG)
async def client(lsp_client: LanguageClient):
    lsp_client.checks = Checks(lsp_client)
    await lsp_client.initialize_session(initialize_params(motion_delay=0.05))
    yield
    await lsp_client.shutdown_session()


async def test_open_publishes_the_language_diagnostics_of_check(client, tmp_path):
    path = tmp_path / "typo.robot"
    text = "POS pick = XYZPR(350, 0, 120, -90, 0)\nMOVEJ pik\n"
    uri = open_document(client, path, text)
    await client.checks.wait(uri, 1, "language")
    w010, d = client.diagnostics[uri]
    assert (w010.code, w010.severity) == ("W010", types.DiagnosticSeverity.Warning)
    assert d.code == "E010"
    assert d.range == types.Range(start=types.Position(line=1, character=6),
                                  end=types.Position(line=1, character=9))
    assert "did you mean `pick`" in d.message
    assert d.severity == types.DiagnosticSeverity.Error
    replace_text(client, uri, text.replace("pik", "pick"), 2)
    await client.checks.wait(uri, 2, "motion")
    assert list(client.diagnostics[uri]) == []


async def test_motion_diagnostics_come_after_the_language_ones_with_secondary_ranges(client, tmp_path):
    path = tmp_path / "far.robot"
    text = "POS far = XYZPR(2000, 0, 100, -90, 0)\nPROC go\n  MOVEJ far\nEND\nCALL go\n"
    uri = open_document(client, path, text)
    language = await client.checks.wait(uri, 1, "language")
    assert language["diagnostics"] == 0
    await client.checks.wait(uri, 1, "motion")
    (d,) = [d for d in client.diagnostics[uri] if d.code == "E020"]
    messages = [r.message for r in d.related_information]
    assert any("CALL go" in m for m in messages)  # the call chain as related information
    assert d.data["fix"]["position_mm"]  # the fix value travels with the diagnostic
    actions = await client.text_document_code_action_async(types.CodeActionParams(
        text_document=types.TextDocumentIdentifier(uri=uri), range=d.range,
        context=types.CodeActionContext(diagnostics=[d])))
    assert actions and actions[0].title.startswith("move the target to the nearest reachable point")
    fixed = apply_edits(text, actions[0].edit.changes[uri])
    replace_text(client, uri, fixed, 2)
    await client.checks.wait(uri, 2, "motion")
    assert [d.code for d in client.diagnostics[uri] if d.code.startswith("E")] == []


async def test_code_action_speed_from_fix_value(client, tmp_path):
    text = "SPEED 150\nHOME\n"
    uri = open_document(client, tmp_path / "speed.robot", text)
    await client.checks.wait(uri, 1, "language")
    (d,) = client.diagnostics[uri]
    assert d.code == "E050"
    actions = await client.text_document_code_action_async(types.CodeActionParams(
        text_document=types.TextDocumentIdentifier(uri=uri), range=d.range,
        context=types.CodeActionContext(diagnostics=[d])))
    assert [a.title for a in actions] == ["use SPEED 100"]
    assert apply_edits(text, actions[0].edit.changes[uri]) == "SPEED 100\nHOME\n"


async def test_code_action_inserts_the_via_point_of_an_unfollowable_path(client, tmp_path):
    text = ("MOVEJ XYZPR(150, -300, 150, -90, 0)\n"
            "MOVES XYZPR(150, 300, 150, -90, 0) SPEED 50 mm/s\n")
    uri = open_document(client, tmp_path / "detour.robot", text)
    await client.checks.wait(uri, 1, "motion")
    (d,) = client.diagnostics[uri]
    assert d.code in ("E021", "E022")
    actions = await client.text_document_code_action_async(types.CodeActionParams(
        text_document=types.TextDocumentIdentifier(uri=uri), range=d.range,
        context=types.CodeActionContext(diagnostics=[d])))
    (action,) = actions
    assert action.title.startswith("insert the via point: MOVES XYZPR(")
    fixed = apply_edits(text, action.edit.changes[uri])
    assert fixed.count("MOVES") == 2
    replace_text(client, uri, fixed, 2)
    await client.checks.wait(uri, 2, "motion")
    assert [d.code for d in client.diagnostics[uri] if d.code.startswith("E")] == []


async def test_hover_on_a_position_shows_coordinates_joints_margin_and_time(client):
    path = EXAMPLES / "pick_and_place.robot"
    text = path.read_text()
    uri = open_document(client, path)
    await client.checks.wait(uri, 1, "motion")
    hover = await client.text_document_hover_async(types.HoverParams(
        text_document=types.TextDocumentIdentifier(uri=uri),
        position=position_of(text, "MOVES pick", shift=7)))
    value = hover.contents.value
    assert "POS pick  = XYZPR(350, -100, 120, -90, 0)" in value
    assert "position: (350.0, -100.0, 120.0) mm" in value
    assert "joints the arm takes: (" in value
    assert "reach margin:" in value and "time in the cycle:" in value
    command = await client.text_document_hover_async(types.HoverParams(
        text_document=types.TextDocumentIdentifier(uri=uri),
        position=position_of(text, "DELAY 0.5", shift=1)))
    assert "DELAY t" in command.contents.value and "ms" in command.contents.value


async def test_definition_references_and_rename_across_includes(client, tmp_path):
    lib = tmp_path / "lib.robot"
    lib.write_text("POS above = XYZPR(350, 0, 200, -90, 0)\nPROC dip(p, depth)\n"
                   "  MOVES OFFS(p, 0, 0, depth)\n  MOVES p\nEND\n")
    main = tmp_path / "main.robot"
    text = 'INCLUDE "lib.robot"\nMOVEJ above\nCALL dip(above, -50)\nMOVEJ above\n'
    uri = open_document(client, main, text)
    await client.checks.wait(uri, 1, "language")
    at = types.TextDocumentIdentifier(uri=uri)
    where = position_of(text, "above", nth=1, shift=2)
    definition = await client.text_document_definition_async(
        types.DefinitionParams(text_document=at, position=where))
    assert definition.uri.endswith("lib.robot")
    assert definition.range.start == types.Position(line=0, character=4)
    call = await client.text_document_definition_async(types.DefinitionParams(
        text_document=at, position=position_of(text, "dip")))
    assert call.range.start == types.Position(line=1, character=5)
    refs = await client.text_document_references_async(types.ReferenceParams(
        text_document=at, position=where, context=types.ReferenceContext(include_declaration=True)))
    assert sorted((r.uri.endswith("lib.robot"), r.range.start.line) for r in refs) == \
        [(False, 1), (False, 2), (False, 3), (True, 0)]
    prepared = await client.text_document_prepare_rename_async(
        types.PrepareRenameParams(text_document=at, position=where))
    assert prepared.placeholder == "above" and prepared.range.start == types.Position(line=2, character=9)
    edit = await client.text_document_rename_async(types.RenameParams(
        text_document=at, position=where, new_name="hover_point"))
    renamed = apply_edits(text, edit.changes[uri])
    assert renamed.count("hover_point") == 3
    lib_uri = next(u for u in edit.changes if u.endswith("lib.robot"))
    assert apply_edits(lib.read_text(), edit.changes[lib_uri]).startswith("POS hover_point =")
    with pytest.raises(Exception, match="not a robolang name"):
        await client.text_document_rename_async(types.RenameParams(
            text_document=at, position=where, new_name="MOVEJ"))
    symbols = await client.text_document_document_symbol_async(
        types.DocumentSymbolParams(text_document=types.TextDocumentIdentifier(uri=uri)))
    assert symbols == []  # main.robot defines nothing itself; lib.robot's are lib's


async def test_completion_and_signature_help(client):
    path = EXAMPLES / "palletize.robot"
    text = path.read_text()
    uri = open_document(client, path)
    await client.checks.wait(uri, 1, "language")
    at = types.TextDocumentIdentifier(uri=uri)

    async def labels(position):
        result = await client.text_document_completion_async(
            types.CompletionParams(text_document=at, position=position))
        return {i.label for i in result.items}
    start = await labels(types.Position(line=text.count("\n", 0, text.index("SPEED 60")), character=0))
    assert {"MOVEJ", "MOVES", "REPEAT", "CALL"} <= start
    inside = await labels(position_of(text, "  MOVES from SPEED", shift=8))
    assert {"from", "to", "clear", "feeder", "pallet", "safe", "OFFS", "XYZPR"} <= inside
    called = await labels(position_of(text, "CALL transfer", shift=5))
    assert "transfer" in called
    symbols = await client.text_document_document_symbol_async(types.DocumentSymbolParams(text_document=at))
    assert {(s.name, s.detail) for s in symbols} == {
        ("feeder", "POS"), ("pallet", "POS"), ("safe", "JPOS"), ("transfer", "PROC")}
    proc = next(s for s in symbols if s.name == "transfer")
    assert [c.name for c in proc.children] == ["from", "to", "clear"]
    help_ = await client.text_document_signature_help_async(types.SignatureHelpParams(
        text_document=at, position=position_of(text, "OFFS(pallet, column * 50", shift=14)))
    assert help_.signatures[0].label.startswith("OFFS(position")
    assert help_.active_parameter == 1
    proc_help = await client.text_document_signature_help_async(types.SignatureHelpParams(
        text_document=at, position=position_of(text, "CALL transfer(feeder, ", shift=22)))
    assert proc_help.signatures[0].label == "transfer(from, to, clear)"
    assert proc_help.active_parameter == 1


async def test_formatting_returns_the_canonical_layout(client, tmp_path):
    text = "pos a=xyzpr(350,0,120,-90,0)\nrepeat 2\nmovej a speed 20 %   # slow\nend\n"
    uri = open_document(client, tmp_path / "messy.robot", text)
    await client.checks.wait(uri, 1, "language")
    edits = await client.text_document_formatting_async(types.DocumentFormattingParams(
        text_document=types.TextDocumentIdentifier(uri=uri),
        options=types.FormattingOptions(tab_size=2, insert_spaces=True)))
    assert apply_edits(text, edits) == ("POS a = XYZPR(350, 0, 120, -90, 0)\nREPEAT 2\n"
                                        "  MOVEJ a SPEED 20%  # slow\nEND\n")  # the comment keeps its column
    replace_text(client, uri, "MOVEJ (\n", 2)
    await client.checks.wait(uri, 2, "language")
    assert list(await client.text_document_formatting_async(types.DocumentFormattingParams(
        text_document=types.TextDocumentIdentifier(uri=uri),
        options=types.FormattingOptions(tab_size=2, insert_spaces=True)))) == []


def _long_program(lines: int) -> str:
    import random
    rng = random.Random(1)
    out = ["SPEED 50"]
    while len(out) < lines:
        out.append(f"MOVES XYZPR({rng.uniform(300, 380):.1f}, {rng.uniform(-100, 100):.1f}, "
                   f"{rng.uniform(100, 250):.1f}, -90, 0) SPEED 40%")
    return "\n".join(out) + "\n"


async def test_a_stale_motion_check_is_cancelled_when_the_text_changes(client, tmp_path):
    text = _long_program(400)  # a motion check of a second or more on this machine
    uri = open_document(client, tmp_path / "long.robot", text)
    await client.checks.wait(uri, 1, "language")
    await client.checks.wait(uri, 1, "motion-started")  # running in the worker now
    replace_text(client, uri, "HOME\n", 2)
    cancelled = await client.checks.wait(uri, 1, "motion-cancelled")
    assert cancelled["diagnostics"] == 0
    await client.checks.wait(uri, 2, "motion")
    assert not [c for c in client.checks.seen if c["version"] == 1 and c["phase"] == "motion"]
    hover = await client.text_document_hover_async(types.HoverParams(
        text_document=types.TextDocumentIdentifier(uri=uri), position=types.Position(line=0, character=1)))
    assert "time in the cycle" in hover.contents.value  # the fresh worker answered version 2


async def test_hostile_input_gets_an_answer_and_the_server_keeps_serving(client, tmp_path):
    at_path = tmp_path / "hostile.robot"
    huge = "MOVEJ " + "1, " * 350_000 + "1\n"  # a 1 MB line
    uri = open_document(client, at_path, huge)
    await client.checks.wait(uri, 1, "language")
    assert client.diagnostics[uri]  # wrong number of joint values, said as a diagnostic
    replace_text(client, uri, "MOVEJ \udcff\udcfe p\n", 2)  # bytes that were not UTF-8
    await client.checks.wait(uri, 2, "language")
    assert client.diagnostics[uri][0].code == "E001"
    bad_include = tmp_path / "latin1.robot"
    bad_include.write_bytes(b"POS p = XYZPR(350, 0, 120, -90, 0) # caf\xe9\n")
    replace_text(client, uri, 'INCLUDE "latin1.robot"\n', 3)
    await client.checks.wait(uri, 3, "language")
    assert client.diagnostics[uri][0].code == "E002"
    at = types.TextDocumentIdentifier(uri=uri)
    far = types.Position(line=10_000, character=5)
    assert await client.text_document_hover_async(types.HoverParams(text_document=at, position=far)) is None
    assert await client.text_document_definition_async(
        types.DefinitionParams(text_document=at, position=far)) is None
    assert await client.text_document_completion_async(
        types.CompletionParams(text_document=at, position=far)) is None
    unknown = types.TextDocumentIdentifier(uri="file:///nowhere/never-opened.robot")
    assert await client.text_document_hover_async(types.HoverParams(
        text_document=unknown, position=types.Position(line=0, character=0))) is None
    replace_text(client, uri, "HOME\n", 4)
    await client.checks.wait(uri, 4, "motion")
    hover = await client.text_document_hover_async(types.HoverParams(
        text_document=at, position=types.Position(line=0, character=1)))
    assert "HOME" in hover.contents.value
