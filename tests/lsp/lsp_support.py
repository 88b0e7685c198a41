"""Driving the real `robolang lsp` over stdio with pytest-lsp's client."""

from __future__ import annotations

import asyncio
import os
import sys
from pathlib import Path

from lsprotocol import types
from pygls.uris import from_fs_path
from pytest_lsp import ClientServerConfig

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
CONFIG = ClientServerConfig(
    server_command=[sys.executable, "-m", "runtime.cli.main", "lsp"],
    server_env={**os.environ, "PYTHONPATH": str(ROOT)})
TIMEOUT = 120.0  # s: generous, the machine is shared; never a timing assertion


def initialize_params(motion_delay: float) -> types.InitializeParams:
    return types.InitializeParams(
        capabilities=types.ClientCapabilities(), root_uri=from_fs_path(str(ROOT)),
        initialization_options={"motionDelay": motion_delay})


class Checks:
    """Collects the server's robolang/checked notifications."""

    def __init__(self, client):
        self.seen: list[dict] = []
        self.event = asyncio.Event()

        @client.feature("robolang/checked")
        def checked(*args):  # pygls passes (params) or (client, params)
            self.seen.append(_plain(args[-1]))
            self.event.set()

    async def wait(self, uri: str, version: int, phase: str) -> dict:
        async def until():
            while True:
                for item in self.seen:
                    if item["uri"] == uri and item["version"] == version and item["phase"] == phase:
                        return item
                self.event.clear()
                await self.event.wait()
        return await asyncio.wait_for(until(), TIMEOUT)


def _plain(params) -> dict:
    if isinstance(params, dict):
        return params
    return {k: getattr(params, k) for k in ("uri", "version", "phase", "diagnostics", "seconds")}


def open_document(client, path: Path, text: str | None = None, version: int = 1) -> str:
    uri = from_fs_path(str(path))
    client.text_document_did_open(types.DidOpenTextDocumentParams(
        text_document=types.TextDocumentItem(uri=uri, language_id="robolang", version=version,
                                             text=path.read_text() if text is None else text)))
    return uri


def replace_text(client, uri: str, text: str, version: int) -> None:
    client.text_document_did_change(types.DidChangeTextDocumentParams(
        text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=version),
        content_changes=[types.TextDocumentContentChangeWholeDocument(text=text)]))


def position_of(text: str, needle: str, nth: int = 0, shift: int = 0) -> types.Position:
    """The LSP position of the nth occurrence of `needle` (ASCII text), plus `shift` columns."""
    offset = -1
    for _ in range(nth + 1):
        offset = text.index(needle, offset + 1)
    offset += shift
    line = text.count("\n", 0, offset)
    return types.Position(line=line, character=offset - (text.rfind("\n", 0, offset) + 1))


def apply_edits(text: str, edits) -> str:
    """Apply LSP text edits (ASCII text) from the last to the first."""
    lines = text.splitlines(keepends=True)
    starts = [0]
    for line in lines:
        starts.append(starts[-1] + len(line))

    def offset(p):
        return starts[min(p.line, len(lines))] + p.character
    for edit in sorted(edits, key=lambda e: offset(e.range.start), reverse=True):
        text = text[:offset(edit.range.start)] + edit.new_text + text[offset(edit.range.end):]
    return text
