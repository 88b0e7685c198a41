"""The interpreter: runs a compiled program and hands its motion requests to the motion layer.

Owns: the input sources (inputs.py) and, from issue 13, the program's execution. May import:
kinematics, lang, runtime.motion.
"""
