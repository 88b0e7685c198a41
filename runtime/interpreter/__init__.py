"""The interpreter: runs a compiled program and hands its motion requests to the motion layer.

Owns: the input sources (inputs.py) and
running a checked program against them with program time (run.py; the language semantics are
lang.interpret). May import: kinematics, lang, runtime.motion. Not the rest of the runtime core
(run results, exports, plots) nor the subpackages on top of it (tests/test_layout.py checks this).
"""
