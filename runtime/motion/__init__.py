"""The motion layer: everything that turns a checked program's targets into motion.

Owns target solving and validation (targets), path following (follow), joint profiles
(profiles), path timing (path_timing) and the paths' derivatives (gradients), the planner and its
time-queryable Plan (planner), the Motion protocol and its moves (motions), setpoint sampling
(setpoints, with path_batch sampling many path motions at once), and the one check from source
to diagnostics (check). It may import kinematics and lang only; the rest of runtime
imports it (tests/motion/test_layers.py checks this).
"""
