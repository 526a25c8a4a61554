"""Every bad input of issues 2 and 7 gets the package's error, with a message naming problem and fix."""

from __future__ import annotations

import numpy as np
import pytest

import clik_pin
from clik_pin import (
    ClikError,
    DesiredPath,
    FrameNotFound,
    InvalidArgument,
    RobotLoadError,
    SingularJacobian,
    UnknownName,
    load_robot,
    straight_line,
)
from clik_pin.integrators import get_method, make_solver
from clik_pin.tools.screw import ScrewArm, ScrewJoint, write_urdf
from clik_pin.paper import get_scenario, run_scenario

LINE = dict(start=[0.0, -1.0, 1.0], displacement=[0.0, 0.5, -1.0])


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("bad")
    (folder / "limits.urdf").write_text(
        "<robot name='x'><link name='a'/><link name='b'/>"
        "<joint name='j' type='revolute'><parent link='a'/><child link='b'/></joint></robot>"
    )
    (folder / "garbage.urdf").write_text("this is not xml")
    (folder / "empty.urdf").write_text("")
    elbow = clik_pin.robot.bundled_urdf_path().read_text()
    start = elbow.index("<sphere")
    mesh = elbow[:start] + '<mesh filename="package://nowhere/arm.stl"/>' + elbow[elbow.index("/>", start) + 2 :]
    (folder / "mesh.urdf").write_text(mesh)
    two = ScrewArm(joints=(ScrewJoint("j1", (0, 0, 1)), ScrewJoint("j2", (1, 0, 0), (0, 0, 1))), home_ee=(0, 0, 2))
    write_urdf(two, folder / "two.urdf")
    return folder


def paper(**kwargs):
    return run_scenario("paper", **kwargs)


def test_urdf_missing(files) -> None:
    with pytest.raises(RobotLoadError, match=r"nope\.urdf' does not exist; give an existing \.urdf path"):
        load_robot(files / "nope.urdf")
    with pytest.raises(RobotLoadError, match="is a folder, not a URDF file"):
        load_robot(files)


@pytest.mark.parametrize(
    ("name", "match"),
    [
        ("limits.urdf", "does not specify limits; fix the file"),
        ("garbage.urdf", "XML_ERROR_PARSING_TEXT.*fix the file"),
        ("empty.urdf", "XML_ERROR_EMPTY_DOCUMENT.*fix the file"),
    ],
)
def test_urdf_does_not_parse(files, name: str, match: str, capfd) -> None:
    with pytest.raises(RobotLoadError, match=match):
        load_robot(files / name)
    assert "Error:" not in capfd.readouterr().err  # urdfdom's C++ output is not spilled


def test_missing_mesh_loads_kinematics_but_not_geometry(files) -> None:
    robot = load_robot(files / "mesh.urdf")
    assert robot.model.nq == 3 and robot.visual_model is None
    with pytest.raises(RobotLoadError, match="nowhere/arm.stl could not be found.*fix the mesh paths"):
        robot.require_geometry()


def test_unknown_robot() -> None:
    with pytest.raises(UnknownName, match=r"unknown robot 'nosuchbot'; valid robots: .*elbow3r.*panda.*\.urdf file"):
        load_robot("nosuchbot")
    with pytest.raises(UnknownName, match="give a robot name, a URDF path or a pin.Model"):
        load_robot(42)


def test_unknown_frame_lists_frames() -> None:
    with pytest.raises(FrameNotFound, match=r"unknown frame 'hand'; valid frames: .*\bee\b.*link3"):
        paper(frame="hand")
    with pytest.raises(FrameNotFound, match="unknown frame 99"):
        paper(frame=99)


@pytest.mark.parametrize(
    ("q0", "match"),
    [
        ([0.0, 0.0], r"q0 must have shape \(3,\), got \(2,\)"),
        ([[0.0, 0.0, 1.0]], r"q0 must have shape \(3,\)"),
        ([0.0, 0.0, np.nan], "q0 must be finite"),
        ([0.0, np.inf, 0.0], "q0 must be finite"),
        ("abc", "q0 must be a vector of numbers"),
    ],
)
def test_bad_q0(q0, match: str) -> None:
    with pytest.raises(InvalidArgument, match=match):
        paper(q0=q0)


@pytest.mark.parametrize("dt", [0.0, -0.1, float("nan"), float("inf"), "fast"])
def test_bad_sample_period(dt) -> None:
    with pytest.raises(InvalidArgument, match="dt must"):
        straight_line(**LINE, n_steps=10, dt=dt)
    with pytest.raises(InvalidArgument, match="dt must"):
        DesiredPath(np.zeros((3, 3)), np.zeros((3, 3)), dt)


@pytest.mark.parametrize("n", [0, -3, 2.5, True, "10"])
def test_bad_step_count(n) -> None:
    with pytest.raises(InvalidArgument, match=r"n_steps \(N\) must be an integer >= 1"):
        straight_line(**LINE, n_steps=n, dt=0.1)


def test_bad_path_arrays() -> None:
    with pytest.raises(InvalidArgument, match="a path needs N >= 1"):
        DesiredPath(np.zeros((1, 3)), np.zeros((1, 3)), 0.1)
    with pytest.raises(InvalidArgument, match=r"x_d and dx_d must have the same number of samples.*3 and 4"):
        DesiredPath(np.zeros((3, 3)), np.zeros((4, 3)), 0.1)
    with pytest.raises(InvalidArgument, match=r"x_d must be finite; row 1"):
        DesiredPath([[0, 0, 0], [0, np.nan, 0]], np.zeros((2, 3)), 0.1)
    with pytest.raises(InvalidArgument, match=r"dx_d must have shape \(N\+1, m\)"):
        DesiredPath(np.zeros((3, 3)), np.zeros(3), 0.1)
    with pytest.raises(InvalidArgument, match="x_d must be an array of numbers"):
        DesiredPath([[0, 0, 0], [0, 0]], np.zeros((2, 3)), 0.1)
    with pytest.raises(InvalidArgument, match=r"displacement must have shape \(3,\)"):
        straight_line([0, 0, 0], [1, 0], 5, 0.1)
    with pytest.raises(InvalidArgument, match="the position task needs x_d of width 3 and dx_d of width 3, got 2"):
        clik_pin.run("elbow3r", "ee", straight_line([0, 0], [1, 0], 5, 0.1), [0, 0, 1.5], task="position")


@pytest.mark.parametrize(("alpha", "match"), [(-1.0, "alpha must be >= 0"), (float("nan"), "alpha must be finite"), ("x", "alpha must be a number")])
def test_bad_gain(alpha, match: str) -> None:
    with pytest.raises(InvalidArgument, match=match):
        paper(alpha=alpha)


@pytest.mark.parametrize("theta", [-0.1, 1.5, float("nan")])
def test_bad_theta(theta) -> None:
    with pytest.raises(InvalidArgument, match="theta must"):
        paper(method="theta", theta=theta)


def test_theta_missing_or_misplaced() -> None:
    with pytest.raises(InvalidArgument, match=r"method 'theta' needs its weight.*--theta"):
        paper(method="theta")
    with pytest.raises(InvalidArgument, match="theta is only used by method 'theta'"):
        paper(method="it", theta=0.5)


def test_unknown_names_list_the_valid_ones() -> None:
    with pytest.raises(UnknownName, match="unknown method 'rk4'; valid methods: ee, et, ie, it, theta"):
        paper(method="rk4")
    with pytest.raises(UnknownName, match="unknown method"):
        get_method("IT")
    with pytest.raises(UnknownName, match="unknown solver 'newtonish'; valid solvers: .*fixed-point"):
        make_solver("newtonish")
    with pytest.raises(UnknownName, match="unknown task 'pose6'; valid tasks: .*position"):
        paper(task="pose6")
    with pytest.raises(UnknownName, match="unknown scenario 'paper2'; valid scenarios: paper, paper-consistent"):
        get_scenario("paper2")


@pytest.mark.parametrize(
    ("rule", "match"),
    [
        (0, "iteration count must be an integer >= 1"),
        ("0", "iteration count must be an integer >= 1"),
        ("-3", "integer >= 1"),
        ("tol:0", "iteration tolerance must be > 0"),
        ("tol:-1e-3", "iteration tolerance must be > 0"),
        ("tol:nan", "iteration tolerance must be finite"),
        ("tol:1e-6,cap:0", "iteration cap must be an integer >= 1"),
        ("tol:abc", "write e.g. tol:1e-10"),
        ("tol:1e-6,cap:x", "write e.g. tol:1e-10"),
        ("lots", "unknown iteration rule 'lots'"),
        (2.5, "unknown iteration rule 2.5"),
    ],
)
def test_bad_iteration_rule(rule, match: str) -> None:
    with pytest.raises(InvalidArgument, match=match):
        paper(method="it", iterations=rule)


def test_task_larger_than_degrees_of_freedom(files) -> None:
    robot = load_robot(files / "two.urdf")
    path = straight_line([0, 0, 2], [0.1, 0, 0], 5, 0.1)
    for method in ("ee", "it"):
        with pytest.raises(InvalidArgument, match="task has 3 dimensions but the robot only 2 degrees of freedom"):
            clik_pin.run(robot, "ee", path, [0.1, 0.2], method=method)


def test_singular_jacobian_names_the_step() -> None:
    path = straight_line([0.0, 0.0, 2.0], [0.0, 0.1, 0.0], 10, 0.1)
    with pytest.raises(SingularJacobian, match=r"singular at step k=0.*damped inverse") as caught:
        clik_pin.run("elbow3r", "ee", path, [0.0, 0.0, 0.0])
    assert caught.value.k == 0


def test_other_run_arguments() -> None:
    with pytest.raises(InvalidArgument, match="no desired path: pass path="):
        clik_pin.run("elbow3r", "ee")
    with pytest.raises(InvalidArgument, match="on_singular must be one of"):
        paper(on_singular="ignore")
    other = clik_pin.PositionTask(load_robot("ur5").model, "tool0")
    with pytest.raises(InvalidArgument, match="the task's model .* is not the robot's"):
        paper(task=other)


def test_every_error_is_a_clik_error_and_bad_arguments_are_value_errors() -> None:
    for cls in (InvalidArgument, UnknownName, FrameNotFound):
        assert issubclass(cls, ClikError) and issubclass(cls, ValueError)
    for cls in (RobotLoadError, SingularJacobian, clik_pin.ResultFileError, clik_pin.OutputError, clik_pin.NotConverged):
        assert issubclass(cls, ClikError)


def test_messages_are_one_line() -> None:
    calls = [lambda: paper(method="rk4"), lambda: paper(q0=[1]), lambda: load_robot("nosuchbot"), lambda: paper(frame="x")]
    for call in calls:
        with pytest.raises(ClikError) as caught:
            call()
        assert "\n" not in str(caught.value)


def test_jacobian_with_nan_counts_as_singular():
    """A NaN entry gives a NaN measure, which must not slip past the threshold check."""
    from clik_pin.inverse import MinimumNorm

    jacobian = np.array([[np.nan, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    with pytest.raises(SingularJacobian):
        MinimumNorm().apply(jacobian, np.ones(3))


def test_implicit_method_without_solver_is_a_clik_error():
    from clik_pin.integrators import VectorSpace, get_method
    from clik_pin.reference.integrator import Integrator

    with pytest.raises(InvalidArgument, match="needs an implicit solver"):
        Integrator(get_method("ie"), law=None, space=VectorSpace(1), dt=0.1)
