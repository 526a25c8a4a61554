"""Tests of the solver figures and table of the paper reproduction (quick grids, serial)."""

from __future__ import annotations

from clik_pin.paper.solvers import FIXED_POINT_LOG_MAX, first_unstable, log_points, write_solver_report
from clik_pin.paper.sweep import read_csv as read_rows


def test_log_points_skip_fixed_point_at_large_gain() -> None:
    points = log_points(quick=True)
    assert {point.solver for point in points} == {"fixed-point", "newton", "quasi-newton"}
    assert all(point.alpha <= FIXED_POINT_LOG_MAX * (1 + 1e-9) for point in points if point.solver == "fixed-point")
    assert max(point.alpha for point in points) == 1e4


def test_write_solver_report_quick(tmp_path) -> None:  # noqa: ANN001
    paths = write_solver_report(tmp_path, None, quick=True, progress=False)
    for path in paths.values():
        assert path.is_file() and path.stat().st_size > 0
    fig1 = read_rows(paths["fig1_csv"])
    # Algorithm 1 makes IE unstable inside Fig. 1's range (paper: α ≈ 9.3); Newton does not.
    onset = first_unstable(fig1, "ie", "fixed-point")
    assert onset is not None and onset <= 12.0
    assert first_unstable(fig1, "ie", "newton") is None
    log = read_rows(paths["log_csv"])
    assert first_unstable(log, "it", "newton") is None
    assert "| ie | newton | none ≤ 21 | none ≤ 1e4 |" in paths["table"].read_text()


def test_solver_report_takes_known_runs_instead_of_running_them(tmp_path, monkeypatch) -> None:  # noqa: ANN001
    """Fig. 1 per solver reuses a sweep's rows of EE, ET and Algorithm 1 (same inverse), the same rows as run."""
    import clik_pin.paper.solvers as solvers
    from clik_pin.paper.constants import FIG1_METHODS
    from clik_pin.paper.sweep import grid, sweep
    from clik_pin.study.sweep import alpha_grid

    scenario = "paper-consistent"
    fresh = write_solver_report(tmp_path / "fresh", None, scenario=scenario, quick=True, resume=False, progress=False)
    alphas = alpha_grid(0.0, 21.0, solvers.QUICK_FIG1_STEP)
    known = sweep(grid(FIG1_METHODS, alphas, scenarios=[scenario]), executor=None)  # with Theorem 1's columns
    other = sweep(grid(["ee"], [alphas[1]], scenarios=[scenario], inverse="damped"), executor=None)
    ran: list = []
    real = solvers.evaluate_point
    monkeypatch.setattr(solvers, "evaluate_point", lambda point, **kw: ran.append(point) or real(point, **kw))
    again = write_solver_report(tmp_path / "again", None, scenario=scenario, quick=True, resume=False,
                                progress=False, known=known + other)
    fig1 = solvers.fig1_points(scenario, quick=True)
    reused = {point.key for point in fig1 if point.solver in ("-", "fixed-point")}
    assert reused and not reused & {point.key for point in ran}  # none of them ran again
    assert len(ran) == len(fig1) - len(reused) + len(solvers.log_points(scenario, quick=True))
    for path in ("fig1_csv", "log_csv"):  # the same text but the wall times
        assert _without_seconds(again[path]) == _without_seconds(fresh[path])
    assert again["table"].read_text() == fresh["table"].read_text()


def _without_seconds(path) -> list[list[str]]:  # noqa: ANN001
    import csv

    rows = list(csv.reader(path.open()))
    keep = [i for i, name in enumerate(rows[0]) if name != "seconds"]
    return [[row[i] for i in keep] for row in rows]
