"""Robot model, forward and closed-form inverse kinematics, and validation.

Owns: the robot model and its TOML file, forward and inverse kinematics (every branch, in
batches), `Orientation` (the one place angles become frames: ACL pitch/roll, RPY, matrices),
orientation projection, singularity measures, tool paths (line, arc, SLERP) and IK along them.
The bottom of the stack: the language and the runtime build on it.
May import: nothing of ours (numpy and scipy only).

Units everywhere inside robolang: metres, radians, seconds. The language (mm, degrees) and the
robot file (units in its key names) are converted at the edges.
"""

from .arm import Arm, PoseSolution
from .failure import FailureKind, IKFailure
from .forward import Poses, forward, forward_dh, tip_positions
from .inverse import BRANCH_NAMES, IKBatch, Solver, solve_batch
from .inverse_scalar import IKSolution, solve_one
from .path_ik import PathSolution, solve_path
from .orientation import Orientation, OrientationProjection, project, rotation_angles
from .robot import DH, ArmGeometry, Gripper, Joint, RobotModel
from .robot_file import RobotFileError, RobotFileProblem, default_robot, load_robot, parse_robot
from .singularity import SingularityMeasure, singularity_measure

__all__ = [
    "Arm", "PoseSolution", "FailureKind", "IKFailure", "Poses", "forward", "forward_dh",
    "tip_positions", "BRANCH_NAMES", "IKBatch", "Solver", "solve_batch",
    "IKSolution", "solve_one", "OrientationProjection", "project", "rotation_angles",
    "Orientation", "DH", "ArmGeometry", "Gripper", "Joint", "RobotModel", "RobotFileError",
    "RobotFileProblem", "default_robot", "load_robot", "parse_robot", "SingularityMeasure",
    "singularity_measure", "PathSolution", "solve_path",
]
