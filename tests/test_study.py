"""Gain studies on any arm (issue 14): study points and rows, bisection margins, the sweep and margins CLIs."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import pytest

from clik_pin.cli import main
from clik_pin.exceptions import InvalidArgument
from clik_pin.paper.margins import margins as paper_margins
from clik_pin.paper.scenarios import scenario_problem
from clik_pin.paper.sweep import evaluate_point, grid as paper_grid, sweep as paper_sweep
from clik_pin.study import points as study_points
from clik_pin.study.points import SCHEMA, Problem, StudyPoint, grid
from clik_pin.study.search import find_margins
from clik_pin.study.sweep import alpha_grid, read_csv, run_sweep

PANDA_LINE = dict(robot="panda", task="position", offset=(0.1, 0.1, -0.1), steps=10, dt=0.1)
#: The reproduction's grid step [1/s]: its margins are first failing grid values.
PAPER_STEP = 0.1
RESOLUTION = 0.01


def test_study_row_has_per_axis_errors_and_a_verdict() -> None:
    problem = Problem(robot="ur5", task="pose", offset=(0.0, 0.05, -0.05), rotate_deg=(0, 0, 10), steps=20, dt=0.05)
    row = evaluate_point(StudyPoint(problem, "it", 5.0))
    assert row["verdict"] == "ok" and row["steps_done"] == 20 and row["frame"] == "tool0"
    axes = [row[f"max_error_{axis}"] for axis in range(6)]
    assert all(math.isfinite(value) for value in axes)
    assert max(axes) <= row["max_error_norm"] <= math.sqrt(6) * max(axes)  # ‖e‖∞ ≤ ‖e‖₂ ≤ √n‖e‖∞, per step
    position = evaluate_point(StudyPoint(Problem(robot="elbow3r", task="position", offset=(0, 0.05, 0),
                                                       steps=5, dt=0.1), "ee", 1.0))
    assert math.isnan(position["max_error_3"])  # a 3-D task fills three axes


def test_a_point_that_fails_by_itself_is_a_row() -> None:
    bad = Problem(robot="elbow3r", task="position", offset=(0, 0.1, 0), steps=5, dt=0.1, q0=(0.0, 0.0))
    row = evaluate_point(StudyPoint(bad, "ie", 1.0))
    assert row["verdict"] == "error" and "q0" in row["stop_reason"] and row["diverged"]


def test_grid_refuses_empty_grids_and_bad_problems() -> None:
    problem = Problem(offset=(0, 0.1, 0), task="position")
    with pytest.raises(InvalidArgument, match="empty"):
        grid([problem], ["ee"], [])
    with pytest.raises(InvalidArgument, match="ϑ values"):
        grid([problem], ["theta"], [1.0])
    with pytest.raises(InvalidArgument, match="exactly one"):
        Problem(offset=(0, 0, 0), target_pose=(0, 0, 1, 0, 0, 0))
    points = grid([problem], ["ee", "it", "theta"], [1.0, 2.0], thetas=[0.5, 1.0])
    assert len({point.key for point in points}) == len(points) == 2 + 2 + 4
    assert len({point.work_key() for point in points}) == 2 + 2 + 2  # ϑ = ½ is IT, ϑ = 1 is IE


def test_bisection_gives_the_reproductions_margins_on_the_elbow_arm() -> None:
    """The bisection margins agree with the reproduction's grid margins to its step plus the resolution.

    Implicit Euler on the reproduction's grid up to 11 (its margins lie below 10): the grid's rows
    are computed here by the reproduction's own sweep, not read from results/.
    """
    scenario = "paper-consistent"
    rows = paper_sweep(paper_grid(["ie"], alpha_grid(0.0, 11.0, PAPER_STEP), scenarios=[scenario]),
                       executor="process", workers=2)
    reference = paper_margins(rows)
    problem = scenario_problem(scenario)
    table, _ = find_margins([StudyPoint(problem, "ie", 0.0)], alpha_max=11.0, coarse_step=0.5, resolution=RESOLUTION)
    for label in ("ie",):
        for criterion in ("onset", "contraction", "contraction_measured", "theorem1"):
            grid_value, bisected = reference[label][criterion], table[label][criterion]
            assert grid_value is not None and bisected is not None, (label, criterion)
            assert abs(bisected - grid_value) <= PAPER_STEP + RESOLUTION, (label, criterion, bisected, grid_value)
        low, high = table[label]["onset_bracket"]
        assert 0 < high - low <= RESOLUTION * (1 + 1e-9)


def test_study_rows_equal_the_reproductions_on_the_same_run() -> None:
    study = evaluate_point(StudyPoint(scenario_problem("paper"), "it", 7.0))
    reproduction = evaluate_point(paper_grid(["it"], [7.0])[0])
    for column in ("max_error_norm", "final_error_norm", "spectral_radius", "theorem1_bound", "mean_iterations"):
        assert study[column] == pytest.approx(reproduction[column], rel=1e-12), column


def test_panda_margins_finite_for_algorithm_1_none_for_newton() -> None:
    problem = Problem(**PANDA_LINE)
    search = functools.partial(find_margins, alpha_max=40.0, coarse_step=2.0, resolution=0.25)
    fixed, _ = search([StudyPoint(problem, method, 0.0) for method in ("ie", "it")])
    newton, _ = search([StudyPoint(problem, method, 0.0, solver="newton") for method in ("ie", "it")])
    for label in ("ie", "it"):
        weight = 1.0 if label == "ie" else 0.5
        assert fixed[label]["onset"] is not None and fixed[label]["onset"] < 1.0 / (PANDA_LINE["dt"] * weight) + 2.0
        assert newton[label]["onset"] is None and newton[label]["alpha_max"] == 40.0


def test_cli_sweep_any_robot_resume_and_margins(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "s.csv"
    argv = ["sweep", "--robot", "elbow3r", "--task", "position", "--offset", "0", "0.05", "-0.05", "--steps", "10",
            "--dt", "0.05", "0.1", "--methods", "ee", "it", "--out", str(target), "--workers", "1", "--no-bound"]
    assert main([*argv, "--alphas", "1", "5", "-q"]) == 0
    rows = read_csv(target, SCHEMA)
    assert len(rows) == 2 * 2 * 2 and {row["dt"] for row in rows} == {0.05, 0.1}
    assert main([*argv, "--alphas", "1", "5", "9", "--resume", "--margins"]) == 0
    rows = read_csv(target, SCHEMA)
    assert len(rows) == 2 * 2 * 3 and len({SCHEMA.key(row) for row in rows}) == len(rows)
    assert "margins on elbow3r/ee" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--alphas", "1", "--dask", "tcp://127.0.0.1:9"], "tcp://127.0.0.1:9"),  # nothing listens there
        (["--alphas", "1", "--methods", "nope"], "invalid choice"),
        (["--alpha", "5", "1", "1"], "alpha stop must be >= start"),  # an empty grid
        (["--alphas", "1", "--methods", "theta"], "ϑ values"),
    ],
)
def test_cli_sweep_usage_errors_exit_2(
    extra: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["sweep", "--methods", "ee", "--out", str(tmp_path / "s.csv"), "--workers", "1", "-q"]
    assert main([*argv, *extra]) == 2
    assert message in capsys.readouterr().err


def test_cli_margins_writes_table_json_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["margins", "--robot", "panda", "--task", "position", "--offset", "0.1", "0.1", "-0.1", "--steps", "10",
            "--dt", "0.1", "--methods", "ee", "ie", "--alpha-max", "24", "--coarse-step", "4", "--resolution", "0.5",
            "--workers", "1", "--out", str(tmp_path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "stability margins on panda" in out and "ie" in out
    assert (tmp_path / "margins.png").read_bytes()[:4] == b"\x89PNG"
    import json

    table = json.loads((tmp_path / "margins.json").read_text())["margins"]
    assert table["ie"]["onset"] is not None and table["ee"]["contraction"] is None
    rows = read_csv(tmp_path / "margins.csv", SCHEMA)
    assert {row["label"] for row in rows} == {"ee", "ie"}


def test_run_sweep_is_generic_over_points_and_schema() -> None:
    points = grid([Problem(robot="elbow3r", task="position", offset=(0, 0.05, 0), steps=5, dt=0.1)], ["ee"],
                  [1.0, 2.0])
    rows = run_sweep(points, functools.partial(evaluate_point, bound=False), SCHEMA, executor=None)
    assert [row["alpha"] for row in rows] == [1.0, 2.0]


@pytest.mark.parametrize("command", ["sweep", "margins"])
def test_help_examples_parse(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    """Every example of ``--help`` is a valid command line (running them takes minutes)."""
    import shlex

    from clik_pin.cli import build_parser

    assert main([command, "--help"]) == 0
    epilog = capsys.readouterr().out.split("examples:", 1)[1].replace("\\\n", " ")
    examples = [shlex.split(line.split("#")[0])[1:] for line in epilog.splitlines() if line.strip().startswith("clik-pin")]
    assert len(examples) >= 3
    for argv in examples:
        args = build_parser(argv).parse_args(argv)
        assert args.command == command and callable(args.func)


#: A study CSV written by clik-pin sweep before the engine stopped being a point's choice (main at
#: 0047a78: `clik-pin sweep --robot elbow3r --task position --offset 0 0.05 0 --steps 5 --dt 0.1
#: --methods ee it --alphas 1 2 --workers 1 --no-bound`): it has the columns backend and backend_used.
OLD_STUDY_CSV = Path(__file__).parent / "data" / "study_with_backend_columns.csv"
OLD_PROBLEM = Problem(robot="elbow3r", task="position", offset=(0.0, 0.05, 0.0), steps=5, dt=0.1)


def test_points_have_no_backend() -> None:
    assert "backend" not in StudyPoint.__dataclass_fields__
    assert not {"backend", "backend_used"} & set(SCHEMA.columns)
    with pytest.raises(TypeError):
        grid([OLD_PROBLEM], ["ee"], [1.0], backend="core")  # type: ignore[call-arg]


def test_cli_sweep_has_no_backend_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["sweep", "--methods", "ee", "--alphas", "1", "--out", str(tmp_path / "s.csv"), "--workers", "1", "-q"]
    assert main([*argv, "--backend", "core"]) == 2
    assert "--backend" in capsys.readouterr().err


def test_study_file_with_backend_columns_loads_and_resumes(tmp_path: Path) -> None:
    """A file of the old layout is read without its retired columns, resumed, and rewritten without them."""
    old = read_csv(OLD_STUDY_CSV, SCHEMA)
    assert len(old) == 4 and all("backend" not in row and "backend_used" not in row for row in old)
    target = tmp_path / "s.csv"
    target.write_bytes(OLD_STUDY_CSV.read_bytes())
    ran: list[StudyPoint] = []

    def counting(point: StudyPoint) -> dict:
        ran.append(point)
        return study_points.evaluate_point(point, bound=False)

    points = grid([OLD_PROBLEM], ["ee", "it"], [1.0, 2.0, 3.0])
    rows = run_sweep(points, counting, SCHEMA, csv_path=target, executor=None, resume=True)
    assert sorted((point.method, point.alpha) for point in ran) == [("ee", 3.0), ("it", 3.0)]  # the old rows count
    assert len(rows) == 6
    header = target.read_text().splitlines()[0].split(",")
    assert header == list(SCHEMA.columns)
    again = {SCHEMA.key(row): row for row in read_csv(target, SCHEMA)}
    for row in old:
        assert again[SCHEMA.key(row)]["max_error_norm"] == row["max_error_norm"]
    fresh = study_points.evaluate_point(StudyPoint(OLD_PROBLEM, "it", 2.0, solver="fixed-point", iterations="paper"),
                                        bound=False)
    assert SCHEMA.key(fresh) in again and again[SCHEMA.key(fresh)]["max_error_norm"] == pytest.approx(
        fresh["max_error_norm"], rel=1e-12)


def _synthetic_evaluate(point: StudyPoint) -> dict:
    """A closed-form 'run': error 1/(1+α) below α* = 7.3 (IE) / 13.37 (IT), 10 above; ρ = α/8 resp. α/15."""
    onset, contraction = {"ie": (7.3, 8.0), "it": (13.37, 15.0)}[point.method]
    alpha = point.alpha
    return {"label": point.label, "alpha": alpha, "diverged": False,
            "max_error_norm": 10.0 if alpha >= onset else 1.0 / (1.0 + alpha),
            "spectral_radius": alpha / contraction, "max_ratio": alpha / contraction,
            "theorem1_holds": alpha < 0.5 * contraction}


def test_bisection_finds_known_crossings_to_the_resolution() -> None:
    problem = Problem(offset=(0, 0, 0), task="position")
    points = [StudyPoint(problem, method, 0.0) for method in ("ie", "it")]
    table, rows = find_margins(points, alpha_max=20.0, coarse_step=1.0, resolution=0.01,
                               evaluate=_synthetic_evaluate)
    truths = {"ie": {"onset": 7.3, "contraction": 8.0, "theorem1": 4.0},
              "it": {"onset": 13.37, "contraction": 15.0, "theorem1": 7.5}}
    for label, truth in truths.items():
        for criterion, value in truth.items():
            low, high = table[label][f"{criterion}_bracket"]
            assert low < value <= high and high - low <= 0.01 + 1e-12, (label, criterion, low, high)
    assert len(rows) < 2 * (21 + 3 * 7)  # coarse grid + about log2(1/0.01) = 7 halvings per criterion
