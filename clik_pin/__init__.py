"""clik_pin: closed-loop inverse kinematics with implicit integration, on Pinocchio.

Implements the CLIK algorithm (eqs. 8-9) with explicit Euler, implicit Euler, explicit and
implicit trapezoid and the weighted-average (ϑ) method, the fixed-point iteration of
Algorithm 1 and the gain bound of Theorem 1, on any Pinocchio model. Gain studies on any arm
are in :mod:`clik_pin.study`, the paper's reproduction in :mod:`clik_pin.paper`.

The public names are one list, :data:`_PUBLIC` (the defining module of each): ``__all__``,
``dir(clik_pin)`` and the lazy imports come from it, and the ``TYPE_CHECKING`` imports that
type checkers and IDEs read repeat it (``tests/test_layout.py`` checks that they agree). They
are imported on first use, so ``import clik_pin`` (and ``clik-pin --version``) loads neither
NumPy nor Pinocchio. The engine's parts (the law, integrators, solvers, configuration spaces,
the Python loop) are not among them: import them from their modules.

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

from clik_pin._version import __version__ as __version__

#: How to build the compiled core, in every message that finds it missing (here and clik_pin.backend).
_BUILD_HINT = "install clik-pin with a C++17 compiler (pip install -e . in the repository; see README.md)"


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
            raise ImportError(f"clik_pin's compiled core is not built: {_BUILD_HINT}")


_require_core()

#: The public names of ``clik_pin``: defining module → the names it gives (the one list).
_PUBLIC: dict[str, tuple[str, ...]] = {
    "clik_pin.simulate": ("run",),
    "clik_pin.spec": ("ClikSpec",),
    "clik_pin.controller": ("ClikController",),
    "clik_pin.robot": ("Robot", "load_robot"),
    "clik_pin.paths": (
        "DesiredPath", "circle", "from_samples", "geodesic", "pose_path", "straight_line", "time_scaling",
    ),
    "clik_pin.tasks": (
        "TASKS", "MaskedTask", "OrientationTask", "PlanarPoseTask", "PlanarPositionTask", "PoseTask", "PositionTask",
        "Task", "UserTask", "make_task",
    ),
    "clik_pin.inverse": (
        "INVERSES", "DampedLeastSquares", "JointCentering", "MinimumNorm", "Posture", "SingularityRobust",
        "TaskPriority", "make_inverse",
    ),
    "clik_pin.integrators": ("METHOD_NAMES", "SOLVERS"),
    "clik_pin.limits": ("JointLimits",),
    "clik_pin.stops": ("StopRule",),
    "clik_pin.status": ("Tolerance",),
    "clik_pin.result": ("STATUSES", "Result", "load_result"),
    "clik_pin.exceptions": (
        "ClikError", "ClikWarning", "FrameNotFound", "InvalidArgument", "NotConverged", "OutputError",
        "ResultFileError", "RobotLoadError", "SingularJacobian", "UnknownName",
    ),
}
#: Other names for public names: ``clik_pin.load(path)`` reads a result file.
_ALIASES: dict[str, str] = {"load": "load_result"}

#: Public name → the module that defines it (imported by :func:`__getattr__` on first use).
_EXPORTS: dict[str, str] = {name: module for module, names in _PUBLIC.items() for name in names}

__all__ = sorted([*_EXPORTS, *_ALIASES, "__version__"])

if TYPE_CHECKING:  # the same names for type checkers and IDEs (tests/test_layout.py: they agree with _PUBLIC)
    from clik_pin.controller import ClikController as ClikController
    from clik_pin.exceptions import ClikError as ClikError
    from clik_pin.exceptions import ClikWarning as ClikWarning
    from clik_pin.exceptions import FrameNotFound as FrameNotFound
    from clik_pin.exceptions import InvalidArgument as InvalidArgument
    from clik_pin.exceptions import NotConverged as NotConverged
    from clik_pin.exceptions import OutputError as OutputError
    from clik_pin.exceptions import ResultFileError as ResultFileError
    from clik_pin.exceptions import RobotLoadError as RobotLoadError
    from clik_pin.exceptions import SingularJacobian as SingularJacobian
    from clik_pin.exceptions import UnknownName as UnknownName
    from clik_pin.integrators import METHOD_NAMES as METHOD_NAMES
    from clik_pin.integrators import SOLVERS as SOLVERS
    from clik_pin.inverse import INVERSES as INVERSES
    from clik_pin.inverse import DampedLeastSquares as DampedLeastSquares
    from clik_pin.inverse import JointCentering as JointCentering
    from clik_pin.inverse import MinimumNorm as MinimumNorm
    from clik_pin.inverse import Posture as Posture
    from clik_pin.inverse import SingularityRobust as SingularityRobust
    from clik_pin.inverse import TaskPriority as TaskPriority
    from clik_pin.inverse import make_inverse as make_inverse
    from clik_pin.limits import JointLimits as JointLimits
    from clik_pin.paths import DesiredPath as DesiredPath
    from clik_pin.paths import circle as circle
    from clik_pin.paths import from_samples as from_samples
    from clik_pin.paths import geodesic as geodesic
    from clik_pin.paths import pose_path as pose_path
    from clik_pin.paths import straight_line as straight_line
    from clik_pin.paths import time_scaling as time_scaling
    from clik_pin.result import STATUSES as STATUSES
    from clik_pin.result import Result as Result
    from clik_pin.result import load_result as load_result
    from clik_pin.robot import Robot as Robot
    from clik_pin.robot import load_robot as load_robot
    from clik_pin.simulate import run as run
    from clik_pin.spec import ClikSpec as ClikSpec
    from clik_pin.status import Tolerance as Tolerance
    from clik_pin.stops import StopRule as StopRule
    from clik_pin.tasks import TASKS as TASKS
    from clik_pin.tasks import MaskedTask as MaskedTask
    from clik_pin.tasks import OrientationTask as OrientationTask
    from clik_pin.tasks import PlanarPoseTask as PlanarPoseTask
    from clik_pin.tasks import PlanarPositionTask as PlanarPositionTask
    from clik_pin.tasks import PoseTask as PoseTask
    from clik_pin.tasks import PositionTask as PositionTask
    from clik_pin.tasks import Task as Task
    from clik_pin.tasks import UserTask as UserTask
    from clik_pin.tasks import make_task as make_task

    load = load_result


def __getattr__(name: str) -> Any:
    """``clik_pin.<name>``: import the defining module on first use (PEP 562)."""
    target = _ALIASES.get(name, name)
    module = _EXPORTS.get(target)
    if module is None:
        raise AttributeError(f"module 'clik_pin' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), target)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


class _Package(types.ModuleType):
    """The package module: a submodule bound on import must not hide a public name of the same name."""

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _EXPORTS and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
