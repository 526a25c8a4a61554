"""clik_pin: closed-loop inverse kinematics with implicit integration, on Pinocchio.

Implements the CLIK algorithm (eqs. 8-9) with explicit Euler, implicit Euler, explicit and
implicit trapezoid and the weighted-average (ϑ) method, the fixed-point iteration of
Algorithm 1 and the gain bound of Theorem 1, on any Pinocchio model. Gain studies on any arm
are in :mod:`clik_pin.study`, the paper's reproduction in :mod:`clik_pin.paper`.

The names below are imported on first use, so ``import clik_pin`` (and ``clik-pin --version``)
loads neither NumPy nor Pinocchio.

Example:
    >>> import clik_pin
    >>> path = clik_pin.straight_line((0.0, -1.0, 1.0), (0.0, 0.5, -1.0), 30, 0.1)
    >>> result = clik_pin.run("elbow3r", "ee", path, (0.0, 0.0, 1.5707963), method="it", alpha=5.0)
    >>> bool(result.max_error_norm < 0.1)
    True

References:
    D. A. Drexler, "Closed-Loop Inverse Kinematics Algorithm with Implicit Numerical
    Integration", Acta Polytechnica Hungarica (the paper in ``shared/paper``; equation
    numbers in docstrings refer to it).
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

from clik_pin._version import __version__


def _require_core() -> None:
    """Refuse to import without the compiled core, the one engine (found, not loaded: no NumPy yet).

    Raises:
        ImportError: Naming how to build it.
    """
    import importlib.util

    for name in ("clik_pin._core_build", "clik_pin._core"):
        try:
            found = importlib.util.find_spec(name) is not None
        except ImportError:
            found = False
        if not found:
            raise ImportError(
                "clik_pin's compiled core is not built: install clik-pin with a C++17 compiler "
                "(pip install -e . in the repository; see README.md)"
            )


_require_core()

if TYPE_CHECKING:
    from clik_pin.controller import ClikController
    from clik_pin.exceptions import (
        ClikError,
        ClikWarning,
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
    from clik_pin.result import STATUSES, Result, load_result
    from clik_pin.robot import Robot, load_robot
    from clik_pin.simulate import run
    from clik_pin.spec import ClikSpec
    from clik_pin.status import Tolerance
    from clik_pin.stops import StopRule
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

#: Public name → the module that defines it (imported by :func:`__getattr__` on first use).
_EXPORTS: dict[str, str] = {
    "ClikController": "clik_pin.controller",
    "ClikError": "clik_pin.exceptions",
    "ClikWarning": "clik_pin.exceptions",
    "ClikLaw": "clik_pin.law",
    "DampedLeastSquares": "clik_pin.inverse",
    "DesiredPath": "clik_pin.paths",
    "FixedPoint": "clik_pin.integrators",
    "FrameNotFound": "clik_pin.exceptions",
    "INVERSES": "clik_pin.inverse",
    "Integrator": "clik_pin.integrators",
    "InvalidArgument": "clik_pin.exceptions",
    "IterationRule": "clik_pin.integrators",
    "JointCentering": "clik_pin.inverse",
    "JointLimits": "clik_pin.limits",
    "METHOD_NAMES": "clik_pin.integrators",
    "MaskedTask": "clik_pin.tasks",
    "MinimumNorm": "clik_pin.inverse",
    "NotConverged": "clik_pin.exceptions",
    "OrientationTask": "clik_pin.tasks",
    "OutputError": "clik_pin.exceptions",
    "PinocchioSpace": "clik_pin.integrators",
    "PlanarPoseTask": "clik_pin.tasks",
    "PlanarPositionTask": "clik_pin.tasks",
    "PoseTask": "clik_pin.tasks",
    "PositionTask": "clik_pin.tasks",
    "Posture": "clik_pin.inverse",
    "Result": "clik_pin.result",
    "ResultFileError": "clik_pin.exceptions",
    "Robot": "clik_pin.robot",
    "RobotLoadError": "clik_pin.exceptions",
    "SOLVERS": "clik_pin.integrators",
    "STATUSES": "clik_pin.result",
    "SingularJacobian": "clik_pin.exceptions",
    "SingularityRobust": "clik_pin.inverse",
    "StepRecord": "clik_pin.integrators",
    "StopRule": "clik_pin.stops",
    "TASKS": "clik_pin.tasks",
    "Task": "clik_pin.tasks",
    "TaskPriority": "clik_pin.inverse",
    "Tolerance": "clik_pin.status",
    "UnknownName": "clik_pin.exceptions",
    "UserTask": "clik_pin.tasks",
    "VectorSpace": "clik_pin.integrators",
    "circle": "clik_pin.paths",
    "from_samples": "clik_pin.paths",
    "geodesic": "clik_pin.paths",
    "get_method": "clik_pin.integrators",
    "load_result": "clik_pin.result",
    "load_robot": "clik_pin.robot",
    "make_inverse": "clik_pin.inverse",
    "make_solver": "clik_pin.integrators",
    "make_task": "clik_pin.tasks",
    "pose_path": "clik_pin.paths",
    "run": "clik_pin.simulate",
    "ClikSpec": "clik_pin.spec",
    "straight_line": "clik_pin.paths",
    "time_scaling": "clik_pin.paths",
}


def __getattr__(name: str) -> Any:
    """``clik_pin.<name>``: import the defining module on first use (PEP 562)."""
    if name == "load":  # read a result file: ``clik_pin.load(path)``
        name = "load_result"
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'clik_pin' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS, "load"])


class _Package(types.ModuleType):
    """The package module: importing the submodule ``clik_pin.simulate`` must not hide the function."""

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _EXPORTS and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


__all__ = [
    "INVERSES",
    "METHOD_NAMES",
    "SOLVERS",
    "STATUSES",
    "TASKS",
    "ClikController",
    "ClikError",
    "ClikLaw",
    "ClikSpec",
    "ClikWarning",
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
    "Tolerance",
    "UnknownName",
    "UserTask",
    "VectorSpace",
    "circle",
    "from_samples",
    "geodesic",
    "get_method",
    "load",
    "load_result",
    "load_robot",
    "make_inverse",
    "make_solver",
    "make_task",
    "pose_path",
    "run",
    "straight_line",
    "time_scaling",
    "__version__",
]
