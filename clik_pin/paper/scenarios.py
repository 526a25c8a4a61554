"""Named scenarios: the paper's benchmark problem (Section 4) in its two readings of eq. (51).

:func:`run_scenario` runs one of them through :func:`clik_pin.run`; :func:`scenario_start` is
the one place that decides whether a scenario's θ[0] applies to a given robot.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from clik_pin.exceptions import UnknownName
from clik_pin.paper.constants import PAPER_DISPLACEMENT, PAPER_DT, PAPER_N, PAPER_Q0, PAPER_START
from clik_pin.paths import DesiredPath, straight_line
from clik_pin.result import Result
from clik_pin.robot import Robot, load_robot
from clik_pin.spec import ClikSpec

if TYPE_CHECKING:
    from clik_pin.study.points import Problem


@dataclass(frozen=True)
class Scenario:
    """A robot, a frame, an initial configuration and a desired path.

    Attributes:
        name: Scenario name.
        robot: Robot spec for :func:`clik_pin.robot.load_robot`.
        frame: Task frame.
        task: Task kind.
        q0: θ[0], shape (nq,).
        path: The desired path.
        description: One line for ``--help`` and the README.
        velocity_per_step: The reading of eq. (51) of the path (see :func:`paper_scenario`).
    """

    name: str
    robot: str
    frame: str
    task: str
    q0: NDArray[np.float64]
    path: DesiredPath
    description: str
    velocity_per_step: bool = True


def paper_scenario(velocity_per_step: bool = True) -> Scenario:
    """The elbow arm tracking the line of eq. (50) from θ[0] = (0, 0, π/2), N = 30, T_s = 0.1 s.

    Args:
        velocity_per_step: ``True`` for eq. (51) as printed, Δx_d = d/N (scenario
            ``paper``); ``False`` for Δx_d = d/(N·T_s), the path's true velocity
            (scenario ``paper-consistent``).
    """
    path = straight_line(PAPER_START, PAPER_DISPLACEMENT, PAPER_N, PAPER_DT, velocity_per_step=velocity_per_step)
    if velocity_per_step:
        name, text = "paper", "paper Sec. 4, eq. (51) as printed: Δx_d = d/N (a per-step increment)"
    else:
        name, text = "paper-consistent", "paper Sec. 4 with Δx_d = d/(N·T_s), the path's true velocity"
    return Scenario(name, "elbow3r", "ee", "position", np.array(PAPER_Q0), path, text, velocity_per_step)


#: Scenario factories by name.
SCENARIOS = {
    "paper": lambda: paper_scenario(velocity_per_step=True),
    "paper-consistent": lambda: paper_scenario(velocity_per_step=False),
}


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``.

    Raises:
        UnknownName: If there is none; the message lists them.
    """
    if name not in SCENARIOS:
        raise UnknownName("scenario", name, SCENARIOS)
    return SCENARIOS[name]()


def scenario_start(scenario: Scenario, robot: Robot) -> NDArray[np.float64] | None:
    """The scenario's θ[0] if ``robot`` is the scenario's own robot, else ``None`` (neutral start).

    The robot is recognised by its URDF's content (SHA-256), not by a name or file name, so a
    copy of the bundled arm under another path counts and another arm of the same name does not.
    """
    own = load_robot(scenario.robot)
    same = robot.urdf_sha256 is not None and robot.urdf_sha256 == own.urdf_sha256
    return np.array(scenario.q0) if same else None


def scenario_problem(
    name: str, robot: str = "elbow3r", *, frame: str | None = None, **options: Any
) -> Problem:
    """The scenario ``name`` as a study problem (:class:`clik_pin.study.points.Problem`) on ``robot``.

    The path is the scenario's straight line; θ[0] is the scenario's when ``robot`` is its own
    (:func:`scenario_start`), else the robot's home configuration. ``options`` are further
    problem fields (``inverse``, ``damping``, ``limits``).
    """
    from clik_pin.study.points import Problem

    scenario = get_scenario(name)
    start = scenario_start(scenario, load_robot(robot))
    return Problem(
        robot=robot,
        frame=frame or scenario.frame,
        task=scenario.task,
        line=(tuple(PAPER_START), tuple(PAPER_DISPLACEMENT), scenario.velocity_per_step),
        steps=PAPER_N,
        dt=PAPER_DT,
        q0=tuple(float(v) for v in start) if start is not None else None,
        **options,
    )


def run_scenario(name: str, spec: ClikSpec | None = None, **options: Any) -> Result:
    """Run CLIK on the scenario ``name``: :func:`clik_pin.run` with its robot, frame, task, path, θ[0].

    How to track it is a :class:`~clik_pin.spec.ClikSpec` as for :func:`clik_pin.run`: ``spec``
    (used as it is), and/or its fields as keywords, which win over the spec's. Without ``spec``
    the scenario's own settings fill the fields not given (its task, ``iterations="paper"``,
    ``limits=False``). Options given in ``options`` win over the scenario's (e.g. ``robot=`` another arm, which then
    starts at its neutral configuration unless ``q0`` is given); the result's
    ``params["scenario"]`` names the scenario. Unlike :func:`clik_pin.run` on a real arm, a
    scenario runs the paper's unconstrained arm with its iteration rule by default
    (``limits=False``, ``iterations="paper"``). Its status is judged as any run's
    (:mod:`clik_pin.status`): the paper's large errors are the point of a scenario, and they
    make it ``missed`` (e.g. every run of ``"paper"``, whose feedforward velocity, eq. (51) as
    printed, is not the path's), and ``tolerance=`` sets the bound as for :func:`clik_pin.run`.

    Example:
        >>> from clik_pin.paper import run_scenario
        >>> result = run_scenario("paper-consistent", method="it", alpha=5.0)
        >>> result.status, bool(result.final_error_norm < 1e-4)
        ('ok', True)
        >>> run_scenario("paper", method="ie", alpha=12.0, warn=False).status
        'missed'

    Raises:
        UnknownName: For an unknown scenario.
        ClikError: As :func:`clik_pin.run`.
    """
    from clik_pin.simulate import run
    from clik_pin.stepping import issue_warnings

    scenario = get_scenario(name)
    robot = load_robot(options.pop("robot", scenario.robot))
    q0 = options.pop("q0", None)
    if q0 is None:
        q0 = scenario_start(scenario, robot)
    extra = {"scenario": name, **options.pop("extra_params", {})}
    fields = {key: options.pop(key) for key in list(options) if key in ClikSpec.field_names()}
    if spec is None:  # the paper's arm and algorithm: no joint limits, M = floor(5(1+α)) iterations (eq. 52)
        fields.setdefault("iterations", "paper")
        fields.setdefault("limits", False)
        fields["task"] = fields.get("task") or scenario.task
    warn = options.pop("warn", True)
    result = run(
        robot,
        options.pop("frame", None) or scenario.frame,
        options.pop("path", None) or scenario.path,
        q0,
        ClikSpec.of(spec, fields),
        extra_params=extra,
        warn=False,
        **options,
    )
    if warn:
        issue_warnings(result.warnings, stacklevel=3)  # issue_warnings -> run_scenario -> its caller
    return result
