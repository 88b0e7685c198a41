"""The interpreter: runs a compiled program and hands its motion requests to the motion layer.

Owns: the input sources (inputs.py) and running a checked program against them with program time (run.py; the language semantics are lang.interpret). May import:
kinematics, lang, runtime.motion.
"""
