"""The motion layer: everything that turns a checked program's targets into motion.

Owns: target solving and validation (targets), path following (follow), joint profiles
(profiles), path timing (path_timing) and the paths' derivatives (gradients), the planner and its
time-queryable Plan (planner), blends between moves (blend), the Motion protocol and its moves
(motions, with path_sampling evaluating path motions one by one or a window of them at once),
setpoint sampling (setpoints, with path_sampling's per-motion tables and window batch), and
the one check from source to diagnostics (check).
May import: kinematics, lang. The rest of runtime imports it, never the other way
(tests/motion/test_layers.py and tests/test_layout.py check this).
"""
