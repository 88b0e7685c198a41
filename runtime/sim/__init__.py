"""The simulated arm (MuJoCo) and its controller: DC motors through gears, a PID per joint,
optional model feedforward, encoder quantization. `simulate(plan, robot)` runs a checked plan."""

from .mjcf import build_mjcf, load_model
from .pid import PidBank
from .simulator import ArmSimulator, ArmState, SimOptions, simulate

__all__ = ["ArmSimulator", "ArmState", "PidBank", "SimOptions", "build_mjcf",
           "load_model", "simulate"]
