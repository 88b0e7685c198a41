"""Completion (keywords, names in scope, procedures with their parameters) and signature help.

Both work on the line up to the cursor, with the last index that parsed: while a line is
being typed the file usually has a syntax error, and the names defined elsewhere still hold.
"""

from __future__ import annotations

from lsprotocol import types

from lang.format import tokenize

from .help import COMMANDS, function_names, function_signature
from .index import Index

_STATEMENT_WORDS = ("MOVEJ", "MOVES", "MOVEC", "HOME", "SPEED", "DELAY", "OPEN", "CLOSE", "REPEAT",
                    "PROC", "END", "CALL", "INCLUDE", "POS", "JPOS")


def completions(before: str, index: Index | None, file: str, offset: int) -> list[types.CompletionItem]:
    """Items for a cursor with `before` the text of its line up to it."""
    tokens = [t for t in tokenize(before) if t.kind != "ws"]
    if any(t.kind == "comment" for t in tokens):
        return []
    if before.endswith((" ", "\t", "(", ",")) or not tokens or tokens[-1].kind != "name":
        words, partial = tokens, ""
    else:
        words, partial = tokens[:-1], tokens[-1].text
    items: list[types.CompletionItem] = []
    if not words:
        items = [_keyword(w) for w in _STATEMENT_WORDS]
    elif words[-1].text.upper() == "CALL":
        items = [_proc(s) for s in (index.symbols if index else ()) if s.kind == "PROC"]
    elif words[0].text.upper() in ("PROC", "INCLUDE") or (
            words[0].text.upper() in ("POS", "JPOS") and len(words) < 3):
        items = []  # a name being defined, or a file name
    else:
        visible = index.visible(file, offset) if index else []
        seen = set()
        for s in visible:
            if s.name not in seen:
                seen.add(s.name)
                items.append(_value(s))
        items += [_function(f) for f in function_names()]
        items += [_keyword(w) for w in ("SPEED", "VIA")]
    lowered = partial.lower()
    return [i for i in items if i.label.lower().startswith(lowered)]


def _keyword(word: str) -> types.CompletionItem:
    syntax, doc = COMMANDS[word]
    return types.CompletionItem(label=word, kind=types.CompletionItemKind.Keyword, detail=syntax,
                                documentation=doc)


def _proc(symbol) -> types.CompletionItem:
    params = ", ".join(f"${{{k + 1}:{p}}}" for k, p in enumerate(symbol.params))
    return types.CompletionItem(
        label=symbol.name, kind=types.CompletionItemKind.Function,
        detail=f"PROC {symbol.name}({', '.join(symbol.params)})",
        insert_text=f"{symbol.name}({params})" if symbol.params else symbol.name,
        insert_text_format=types.InsertTextFormat.Snippet)


def _value(symbol) -> types.CompletionItem:
    kind = types.CompletionItemKind.Variable if symbol.kind == "PARAM" else \
        types.CompletionItemKind.Constant
    detail = f"parameter of PROC {symbol.scope}" if symbol.kind == "PARAM" else \
        f"{symbol.kind} ({symbol.name_span.file}:{symbol.name_span.line})"
    return types.CompletionItem(label=symbol.name, kind=kind, detail=detail)


def _function(name: str) -> types.CompletionItem:
    signature = function_signature(name)
    return types.CompletionItem(label=name, kind=types.CompletionItemKind.Function,
                                detail=signature.label if signature else None,
                                insert_text=f"{name}($1)",
                                insert_text_format=types.InsertTextFormat.Snippet)


def signature_help(before: str, index: Index | None) -> types.SignatureHelp | None:
    """The function or procedure whose parentheses the cursor is in, and which argument."""
    stack: list[list] = []  # [name, commas]
    previous = None
    for token in tokenize(before):
        if token.kind == "comment":
            return None
        if token.kind == "ws":
            continue
        if token.text == "(":
            stack.append([previous.text if previous is not None and previous.kind == "name"
                          else "", 0])
        elif token.text == ")" and stack:
            stack.pop()
        elif token.text == "," and stack:
            stack[-1][1] += 1
        previous = token
    if not stack:
        return None
    name, commas = stack[-1]
    signature = function_signature(name)
    if signature is not None:
        label, params, doc = signature.label, signature.params, signature.doc
    else:
        proc = next((s for s in (index.symbols if index else ())
                     if s.kind == "PROC" and s.name == name), None)
        if proc is None:
            return None
        params = proc.params
        label, doc = f"{proc.name}({', '.join(params)})", f"PROC {proc.name}"
    return types.SignatureHelp(
        signatures=[types.SignatureInformation(
            label=label, documentation=doc,
            parameters=[types.ParameterInformation(label=p) for p in params])],
        active_signature=0, active_parameter=min(commas, max(len(params) - 1, 0)))
