"""clik_pin: closed-loop inverse kinematics with implicit integration, on Pinocchio.

Implements the CLIK algorithm (eqs. 8-9) with explicit Euler, implicit Euler, explicit and
implicit trapezoid and the weighted-average (ϑ) method, the fixed-point iteration of
Algorithm 1 and the gain bound of Theorem 1, on any Pinocchio model.

Example:
    >>> import clik_pin
    >>> result = clik_pin.run(scenario="paper", method="it", alpha=5.0)
    >>> bool(result.max_error_norm < 1e-2)
    True

References:
    D. A. Drexler, "Closed-Loop Inverse Kinematics Algorithm with Implicit Numerical
    Integration", Acta Polytechnica Hungarica (the paper in ``shared/paper``; equation
    numbers in docstrings refer to it).
"""

from clik_pin._version import __version__
from clik_pin.controller import ClikController
from clik_pin.exceptions import (
    ClikError,
    FrameNotFound,
    InvalidArgument,
    NotConverged,
    OutputError,
    ResultFileError,
    RobotLoadError,
    SingularJacobian,
    UnknownName,
)
from clik_pin.integrators import (
    METHOD_NAMES,
    SOLVERS,
    FixedPoint,
    Integrator,
    IterationRule,
    PinocchioSpace,
    StepRecord,
    VectorSpace,
    get_method,
    make_solver,
)
from clik_pin.inverse import (
    INVERSES,
    DampedLeastSquares,
    JointCentering,
    MinimumNorm,
    Posture,
    SingularityRobust,
    TaskPriority,
    make_inverse,
)
from clik_pin.law import ClikLaw
from clik_pin.limits import JointLimits
from clik_pin.paths import DesiredPath, circle, from_samples, geodesic, pose_path, straight_line, time_scaling
from clik_pin.result import Result, load_result
from clik_pin.robot import Robot, load_robot
from clik_pin.scenarios import SCENARIOS, get_scenario
from clik_pin.simulate import StopRule, run, simulate
from clik_pin.tasks import (
    TASKS,
    MaskedTask,
    OrientationTask,
    PlanarPoseTask,
    PlanarPositionTask,
    PoseTask,
    PositionTask,
    Task,
    UserTask,
    make_task,
)

#: Read a result file: ``clik_pin.load(path)``.
load = load_result

__all__ = [
    "INVERSES",
    "METHOD_NAMES",
    "SCENARIOS",
    "SOLVERS",
    "TASKS",
    "ClikController",
    "ClikError",
    "ClikLaw",
    "DampedLeastSquares",
    "DesiredPath",
    "FixedPoint",
    "FrameNotFound",
    "Integrator",
    "InvalidArgument",
    "IterationRule",
    "JointCentering",
    "JointLimits",
    "MaskedTask",
    "MinimumNorm",
    "NotConverged",
    "OrientationTask",
    "OutputError",
    "PinocchioSpace",
    "PlanarPoseTask",
    "PlanarPositionTask",
    "PoseTask",
    "PositionTask",
    "Posture",
    "Result",
    "ResultFileError",
    "Robot",
    "RobotLoadError",
    "SingularJacobian",
    "SingularityRobust",
    "StepRecord",
    "StopRule",
    "Task",
    "TaskPriority",
    "UnknownName",
    "UserTask",
    "VectorSpace",
    "circle",
    "from_samples",
    "geodesic",
    "get_method",
    "get_scenario",
    "load",
    "load_result",
    "load_robot",
    "make_inverse",
    "make_solver",
    "make_task",
    "pose_path",
    "run",
    "simulate",
    "straight_line",
    "time_scaling",
    "__version__",
]
