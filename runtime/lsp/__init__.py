"""`robolang lsp`: the checker in the editor, as a Language Server Protocol server (pygls).

Modules with one job each: `convert` (spans and diagnostics to LSP types), `index` (definitions
and references across INCLUDEs), `motion` (the motion check in a worker process that can be
cancelled), `hover`, `complete` (completion, signature help), `actions` (code actions from fix
values) and `server` (the pygls wiring). pygls is imported only by `robolang lsp`.

Owns: the editor's view of a script (diagnostics, hover, completion, definitions, actions).
May import: kinematics, lang, runtime (the core: the motion check), runtime.interpreter. No simulation, no controller.
"""
