"""The pygls wiring: documents in, diagnostics and answers out.

On every change the language phase of the one check (runtime.motion.check: parse, names, units)
runs at once and its diagnostics are published. If it found no errors, the motion phase (the
rest of the same check as `robolang check`) is scheduled after a pause in a worker process (motion.py); a newer
change cancels it. Each phase ends with a `robolang/checked` notification {uri, version, phase,
diagnostics, seconds} (phase: language, motion-started, motion or motion-cancelled), which
tests and the benchmark wait for. Every request answers with a result, an empty result or an error; no input
stops the server.
"""

from __future__ import annotations

import asyncio
import functools
import os
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from lsprotocol import types
from pygls.exceptions import JsonRpcInvalidParams
from pygls.lsp.server import LanguageServer
from pygls.uris import from_fs_path, to_fs_path

from lang.compiler import CompileResult
from lang.format import format_source
from lang.incremental import ParseCache
from lang.parser import KEYWORDS
from lang.source import SourceFile
from runtime.motion.check import check_source

from . import convert
from .actions import fixes
from .complete import completions, signature_help
from .hover import hover_text
from .index import Index, build_index
from .motion import MotionReport, MotionRequest, MotionWorker, gc_paused, overlay_loader

if TYPE_CHECKING:
    from kinematics.robot import RobotModel

DEFAULT_MOTION_DELAY = 0.4  # s of quiet typing before the motion check starts
CHECKED = "robolang/checked"


@dataclass
class Document:
    """What the server knows about one open document: replaced on every change; mutable only
    to fill in what is computed later for the same version (index, motion report)."""

    uri: str
    path: str
    version: int
    text: str
    result: CompileResult
    index: Index | None = None  # built on first use for this version
    last_index: Index | None = None  # the last one that parsed, for completion while typing
    motion: MotionReport | None = None  # for this version only
    published: set = field(default_factory=set)  # URIs we sent diagnostics to
    cache: ParseCache = field(default_factory=ParseCache)  # parse trees by chunk, kept across versions

    @property
    def source(self) -> SourceFile:
        return self.result.sources.get(self.path) or SourceFile.from_text(self.path, self.text)


class RobolangServer(LanguageServer):
    def __init__(self, robot_path: str | None = None, motion_delay: float = DEFAULT_MOTION_DELAY):
        super().__init__("robolang", "0.1.0", text_document_sync_kind=types.TextDocumentSyncKind.Incremental)
        self.robot_path = robot_path
        self.motion_delay = motion_delay
        self.documents: dict[str, Document] = {}
        self.tasks: dict[str, asyncio.Task] = {}
        self.motion_lock = asyncio.Lock()
        self._worker: MotionWorker | None = None
        self._robot: RobotModel | None = None

    @property
    def worker(self) -> MotionWorker:
        if self._worker is None:
            self._worker = MotionWorker(self.robot_path)
        return self._worker

    @property
    def robot(self) -> RobotModel:
        if self._robot is None:
            from kinematics import load_robot
            self._robot = load_robot(self.robot_path)
        return self._robot

    @property
    def encoding(self) -> str:
        return str(self.workspace.position_encoding or "utf-16")

    def uri_of(self, path: str) -> str:
        for document in self.documents.values():
            if document.path == path:
                return document.uri
        return from_fs_path(path) if os.path.isabs(path) else path

    def overlay(self) -> dict[str, str]:
        return {d.path: d.text for d in self.documents.values()}

    # --- the two phases ---------------------------------------------------------------------

    def update(self, uri: str) -> None:
        """Language diagnostics now, motion diagnostics after a pause."""
        started = time.perf_counter()
        text_document = self.workspace.get_text_document(uri)
        path = to_fs_path(uri) or uri
        text = text_document.source
        old = self.documents.get(uri)
        cache = old.cache if old else ParseCache()
        with gc_paused():
            # the one check, its language phase only (the motion follows after a pause)
            result = check_source(text, path, self.robot, loader=overlay_loader(self.overlay()),
                                  parser=cache.parse, motion=False).result
        document = Document(uri, path, text_document.version or 0, text, result,
                            last_index=(old.index or old.last_index) if old else None,
                            published=old.published if old else set(), cache=cache)
        self.documents[uri] = document
        self.cancel_motion(uri)
        self.publish(document, result.diagnostics, result.sources)
        self.notify(document, "language", len(result.diagnostics), time.perf_counter() - started)
        if result.program is not None and not result.has_errors:
            self.tasks[uri] = asyncio.ensure_future(self.motion_later(document))

    def cancel_motion(self, uri: str) -> None:
        task = self.tasks.pop(uri, None)
        if task is not None and not task.done():
            task.cancel()

    async def motion_later(self, document: Document) -> None:
        started = time.perf_counter()
        request = MotionRequest(document.version, document.text, document.path, self.overlay())
        try:
            await asyncio.sleep(self.motion_delay)
            async with self.motion_lock:  # one check at a time, in the one worker
                self.notify(document, "motion-started", 0, time.perf_counter() - started)
                loop = asyncio.get_running_loop()
                try:
                    report = await loop.run_in_executor(None, self.worker.check, request)
                except asyncio.CancelledError:
                    self.worker.cancel()
                    raise
        except asyncio.CancelledError:
            self.notify(document, "motion-cancelled", 0, time.perf_counter() - started)
            raise
        current = self.documents.get(document.uri)
        if report is None or current is not document:
            self.notify(document, "motion-cancelled", 0, time.perf_counter() - started)
            return
        document.motion = report
        self.publish(document, report.diagnostics, report.sources)
        self.notify(document, "motion", len(report.diagnostics), time.perf_counter() - started)

    def publish(self, document: Document, diagnostics, sources) -> None:
        by_uri: dict[str, list] = {document.uri: []}
        for path in sources:
            by_uri.setdefault(self.uri_of(path), [])
        for d in diagnostics:
            uri = self.uri_of(d.primary.span.file)
            by_uri.setdefault(uri, []).append(
                convert.diagnostic(d, sources, self.encoding, self.uri_of))
        for uri in document.published - set(by_uri):
            by_uri[uri] = []
        for uri, found in by_uri.items():
            version = document.version if uri == document.uri else None
            self.text_document_publish_diagnostics(
                types.PublishDiagnosticsParams(uri=uri, diagnostics=found, version=version))
        document.published = set(by_uri)

    def notify(self, document: Document, phase: str, count: int, seconds: float) -> None:
        self.protocol.notify(CHECKED, {"uri": document.uri, "version": document.version,
                                       "phase": phase, "diagnostics": count, "seconds": seconds})

    # --- helpers for requests ----------------------------------------------------------------

    def document(self, uri: str) -> Document | None:
        return self.documents.get(uri)

    def index(self, document: Document) -> Index | None:
        if document.index is None:
            document.index = build_index(document.result.sources, document.cache.parse)
            if document.index is not None:
                document.last_index = document.index
        return document.index

    def offset(self, document: Document, where: types.Position) -> int | None:
        return convert.offset(document.source, where, self.encoding)

    def line_before(self, uri: str, where: types.Position):
        """(document, offset, the text of its line up to the position), or Nones if outside."""
        document = self.document(uri)
        offset = self.offset(document, where) if document else None
        if document is None or offset is None:
            return None, None, ""
        source = document.source
        line, _ = source.position(offset)
        return document, offset, source.text[source.line_starts[line - 1]:offset]

    def location(self, span) -> types.Location | None:
        for document in self.documents.values():
            source = document.result.sources.get(span.file)
            if source is not None:
                return types.Location(uri=self.uri_of(span.file),
                                      range=convert.span_range(span, source, self.encoding))
        return None


def guarded(empty=None):
    """A handler that logs an unexpected exception and answers `empty`: the server keeps serving."""
    def wrap(handler):
        @functools.wraps(handler)
        def run(server: RobolangServer, params):
            try:
                return handler(server, params)
            except JsonRpcInvalidParams:
                raise
            except Exception as exc:  # noqa: BLE001 - a bug of ours must not stop the server
                server.window_log_message(types.LogMessageParams(
                    type=types.MessageType.Error,
                    message=f"robolang: internal error in {handler.__name__}: "
                            f"{type(exc).__name__}: {exc}"))
                return empty
        return run
    return wrap


def build_server(robot_path: str | None = None,
                 motion_delay: float = DEFAULT_MOTION_DELAY) -> RobolangServer:
    server = RobolangServer(robot_path, motion_delay)


    @server.feature(types.INITIALIZE)
    def initialize(ls: RobolangServer, params: types.InitializeParams):
        options = params.initialization_options or {}
        if isinstance(options, dict) and isinstance(options.get("motionDelay"), (int, float)):
            ls.motion_delay = max(0.0, float(options["motionDelay"]))

    @server.feature(types.TEXT_DOCUMENT_DID_OPEN)
    @guarded()
    def did_open(ls: RobolangServer, params: types.DidOpenTextDocumentParams):
        ls.update(params.text_document.uri)

    @server.feature(types.TEXT_DOCUMENT_DID_CHANGE)
    @guarded()
    def did_change(ls: RobolangServer, params: types.DidChangeTextDocumentParams):
        ls.update(params.text_document.uri)

    @server.feature(types.TEXT_DOCUMENT_DID_CLOSE)
    @guarded()
    def did_close(ls: RobolangServer, params: types.DidCloseTextDocumentParams):
        uri = params.text_document.uri
        ls.cancel_motion(uri)
        document = ls.documents.pop(uri, None)
        for published in (document.published if document else {uri}):
            ls.text_document_publish_diagnostics(
                types.PublishDiagnosticsParams(uri=published, diagnostics=[]))

    @server.feature(types.SHUTDOWN)
    def shutdown(ls: RobolangServer, params):
        for uri in list(ls.tasks):
            ls.cancel_motion(uri)
        if ls._worker is not None:
            ls._worker.close()

    @server.feature(types.TEXT_DOCUMENT_HOVER)
    @guarded()
    def hover(ls: RobolangServer, params: types.HoverParams):
        document = ls.document(params.text_document.uri)
        offset = ls.offset(document, params.position) if document else None
        if document is None or offset is None:
            return None
        motion = document.motion if document.motion and document.motion.version == document.version else None
        text = hover_text(document.source, offset, ls.index(document), motion,
                          document.result.sources)
        if text is None:
            return None
        return types.Hover(contents=types.MarkupContent(kind=types.MarkupKind.Markdown, value=text))

    def _symbol_at(ls: RobolangServer, text_document, position):
        """(document, index, the symbol defined or referenced at the position); Nones if none."""
        document = ls.document(text_document.uri)
        offset = ls.offset(document, position) if document else None
        if document is None or offset is None:
            return document, None, None
        index = ls.index(document)
        if index is None:
            return document, None, None
        symbol, _ = index.at(document.path, offset)
        return document, index, symbol

    @server.feature(types.TEXT_DOCUMENT_DEFINITION)
    @guarded()
    def definition(ls: RobolangServer, params: types.DefinitionParams):
        _, _, symbol = _symbol_at(ls, params.text_document, params.position)
        return ls.location(symbol.name_span) if symbol is not None else None

    @server.feature(types.TEXT_DOCUMENT_REFERENCES)
    @guarded(empty=[])
    def references(ls: RobolangServer, params: types.ReferenceParams):
        _, index, symbol = _symbol_at(ls, params.text_document, params.position)
        if symbol is None:
            return []
        spans = index.uses(symbol.key)
        if params.context.include_declaration:
            spans = [symbol.name_span] + spans
        return [loc for loc in (ls.location(s) for s in spans) if loc is not None]

    @server.feature(types.TEXT_DOCUMENT_PREPARE_RENAME)
    @guarded()
    def prepare_rename(ls: RobolangServer, params: types.PrepareRenameParams):
        document, index, symbol = _symbol_at(ls, params.text_document, params.position)
        if symbol is None:
            return None
        offset = ls.offset(document, params.position)
        span = next((r.span for r in index.references if r.span.file == document.path
                     and r.span.start <= offset <= r.span.end), symbol.name_span)
        location = ls.location(span)
        return None if location is None else types.PrepareRenamePlaceholder(
            range=location.range, placeholder=symbol.name)

    @server.feature(types.TEXT_DOCUMENT_RENAME)
    @guarded()
    def rename(ls: RobolangServer, params: types.RenameParams):
        _, index, symbol = _symbol_at(ls, params.text_document, params.position)
        if symbol is None:
            return None
        new = params.new_name
        if not _valid_name(new):
            raise JsonRpcInvalidParams(f"`{new}` is not a robolang name (letters, digits, _; "
                                       f"not a keyword)")
        taken = [s for s in index.symbols if s.name == new and s.key[0] == symbol.key[0]
                 and s.scope in (None, symbol.scope)]
        if taken:
            raise JsonRpcInvalidParams(f"`{new}` is already defined at "
                                       f"{taken[0].name_span.file}:{taken[0].name_span.line}")
        changes: dict[str, list] = {}
        for span in [symbol.name_span] + index.uses(symbol.key):
            location = ls.location(span)
            if location is not None:
                changes.setdefault(location.uri, []).append(types.TextEdit(range=location.range,
                                                                           new_text=new))
        return types.WorkspaceEdit(changes=changes)

    @server.feature(types.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
    @guarded(empty=[])
    def document_symbols(ls: RobolangServer, params: types.DocumentSymbolParams):
        document = ls.document(params.text_document.uri)
        index = (ls.index(document) or document.last_index) if document else None
        if document is None or index is None:
            return []
        source = document.source
        kinds = {"POS": types.SymbolKind.Constant, "JPOS": types.SymbolKind.Constant,
                 "PROC": types.SymbolKind.Function}
        out = []
        for s in index.symbols:
            if s.kind not in kinds or s.span.file != document.path or s.span.end > len(source.text):
                continue
            children = [types.DocumentSymbol(
                name=p.name, kind=types.SymbolKind.Variable,
                range=convert.span_range(p.span, source, ls.encoding),
                selection_range=convert.span_range(p.span, source, ls.encoding))
                for p in index.symbols if p.kind == "PARAM" and p.scope == s.name] \
                if s.kind == "PROC" else None
            out.append(types.DocumentSymbol(
                name=s.name, kind=kinds[s.kind], detail=s.kind,
                range=convert.span_range(s.span, source, ls.encoding),
                selection_range=convert.span_range(s.name_span, source, ls.encoding),
                children=children))
        return out

    @server.feature(types.TEXT_DOCUMENT_COMPLETION,
                    types.CompletionOptions(trigger_characters=["(", ","]))
    @guarded()
    def completion(ls: RobolangServer, params: types.CompletionParams):
        document, offset, before = ls.line_before(params.text_document.uri, params.position)
        if document is None:
            return None
        index = ls.index(document) or document.last_index
        return types.CompletionList(is_incomplete=False,
                                    items=completions(before, index, document.path, offset))

    @server.feature(types.TEXT_DOCUMENT_SIGNATURE_HELP,
                    types.SignatureHelpOptions(trigger_characters=["(", ","]))
    @guarded()
    def signature(ls: RobolangServer, params: types.SignatureHelpParams):
        document, _, before = ls.line_before(params.text_document.uri, params.position)
        if document is None:
            return None
        return signature_help(before, ls.index(document) or document.last_index)

    @server.feature(types.TEXT_DOCUMENT_FORMATTING)
    @guarded(empty=[])
    def formatting(ls: RobolangServer, params: types.DocumentFormattingParams):
        document = ls.document(params.text_document.uri)
        if document is None:
            return []
        result = format_source(document.text, document.path)
        if result.text is None or result.text == document.text:
            return []
        whole = convert.whole_range(SourceFile.from_text(document.path, document.text), ls.encoding)
        return [types.TextEdit(range=whole, new_text=result.text)]

    @server.feature(types.TEXT_DOCUMENT_CODE_ACTION,
                    types.CodeActionOptions(code_action_kinds=[types.CodeActionKind.QuickFix]))
    @guarded(empty=[])
    def code_action(ls: RobolangServer, params: types.CodeActionParams):
        document = ls.document(params.text_document.uri)
        if document is None:
            return []
        source = document.source
        out = []
        for diagnostic in params.context.diagnostics:
            data = diagnostic.data if isinstance(diagnostic.data, dict) else {}
            fix = data.get("fix")
            start = ls.offset(document, diagnostic.range.start)
            end = ls.offset(document, diagnostic.range.end)
            if not isinstance(fix, dict) or start is None or end is None:
                continue
            for found in fixes(str(diagnostic.code), fix, source, start, end,
                               document.result.program, ls.index(document)):
                changes: dict[str, list] = {}
                for edit in found.edits:
                    where = document.result.sources.get(edit.file) or source
                    changes.setdefault(ls.uri_of(edit.file), []).append(types.TextEdit(
                        range=types.Range(start=convert.position(where, edit.start, ls.encoding),
                                          end=convert.position(where, edit.end, ls.encoding)),
                        new_text=edit.text))
                out.append(types.CodeAction(title=found.title, kind=types.CodeActionKind.QuickFix,
                                            diagnostics=[diagnostic], is_preferred=True,
                                            edit=types.WorkspaceEdit(changes=changes)))
        return out

    return server


def _valid_name(name: str) -> bool:
    import re
    return bool(re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name)) and name.upper() not in KEYWORDS \
        and name.lower() not in ("nan", "inf", "infinity")
