"""The motion layer: everything that turns a checked program's targets into motion.

Owns: target solving and validation (targets), path following (follow), joint profiles
(profiles), path timing (path_timing) and the paths' derivatives (gradients), the planner and its
time-queryable Plan (planner), blends between moves (blend), the Motion protocol and its moves
(motions), setpoint sampling (setpoints, with path_batch sampling many path motions at once), and
the one check from source to diagnostics (check).
May import: kinematics, lang. The rest of runtime imports it, never the other way
(tests/motion/test_layers.py and tests/test_layout.py check this).
"""
