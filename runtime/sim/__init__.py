"""The simulated arm (MuJoCo) and its controller: DC motors through gears, a PID per joint,
optional model feedforward, encoder quantization. `simulate(plan, robot)` runs a checked plan
and returns a runtime.run_result.RunResult.

Owns: the MJCF model of the arm, the motor and PID models, feedforward, the simulation loop
(`control_loop`: the PID and MuJoCo stepping of a block of periods, generated per arm shape).
May import: kinematics, runtime (the core: setpoints, run_result). Not the language, not the
other subpackages; mujoco is imported by the modules that need it.
"""

from .mjcf import build_mjcf, load_model
from .pid import PidBank
from .simulator import ArmSimulator, ArmState, SimOptions, simulate

__all__ = ["ArmSimulator", "ArmState", "PidBank", "SimOptions", "build_mjcf",
           "load_model", "simulate"]
