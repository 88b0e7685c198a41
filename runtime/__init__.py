"""robolang's runtime: everything after the language, from a checked program to motion and output.

Owns, in its top-level modules (the runtime core): the exports of setpoints (and `row_cache`,
which formats a repeated block of values once), the run result
(`run_result`), the tracking report, plots and summaries; and in `motion/` the one check from
text to diagnostics and a plan (`motion.check`), target solving, path following, joint profiles,
path timing, the planner, setpoints and the Motion protocol. Below the core and above the
motion: `interpreter` (runs a program, asks its input source). Subpackages on top of the core:
`sim` (simulated arm), `controller` (the controller process), `lsp` (editor server), `panel`
(web panel) and `cli` (the `robolang` command).
May import: kinematics, lang, runtime.interpreter. The core imports none of the subpackages
on top of it.
"""

__version__ = "0.1.0"  # the one place the version is written (pyproject reads it)
