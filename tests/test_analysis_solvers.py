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
