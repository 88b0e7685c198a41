"""The `robolang` command: argument parsing, printing and exit codes, and nothing else.

Owns: one module per subcommand (`check_cmd`, `dryrun_cmd`, `run_cmd`, `controller_cmd`,
`kin_cmd`, `fmt_cmd`, `lsp_cmd`, `panel_cmd`, `io_cmd`), `main` (the entry point, the one place an
internal error becomes exit 2) and `common` (exit codes, robot loading, colour). Every phase
returns data; only this package prints it. Each command calls the same functions the `robolang`
package wraps.
May import: kinematics, lang, runtime (the core), runtime.interpreter, runtime.sim, runtime.controller, runtime.lsp,
runtime.panel. Not robolang (which sits on top and runs `main` for `python -m robolang`).
"""
