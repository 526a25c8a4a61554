"""Tests of clik-pin paper (on tiny grids), the sweep/bound subcommands and the figure scripts."""

from __future__ import annotations

import csv
import importlib.util
import json
import warnings
from pathlib import Path

import pytest

import clik_pin.cli.paper
from clik_pin import ClikWarning
from clik_pin.cli import main
from clik_pin.paper.claims import CLAIMS
from clik_pin.paper.replays import REPLAYS
from clik_pin.paper.reproduce import PaperGrids, reproduce
from clik_pin.paper.sweep import COLUMNS
from clik_pin.paper.sweep import read_csv as read_paper_csv
from clik_pin.study.points import SCHEMA
from clik_pin.study.sweep import read_csv

REPO_ROOT = Path(__file__).resolve().parent.parent
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
FIGURE_COLUMNS = ("method", "theta", "alpha", "log10_reg", "log10_sin1", "log10_sin2", "diverged", "converged_steps")
MARGIN_KEYS = ("onset", "contraction", "theorem1", "paper")
VERDICTS = {"agrees", "partly", "disagrees", "n/a"}


TINY = PaperGrids(fig1_alpha=(0.0, 2.0, 1.0), fig2_alpha=(0.0, 2.0, 1.0), budget=(("ie", (1.0, 2.0, 1.0)),), quick_step=1.0)


@pytest.fixture()
def tiny_grids(monkeypatch: pytest.MonkeyPatch) -> None:
    """``clik-pin paper`` on :data:`TINY` (the CLI's options still reach reproduce unchanged)."""
    monkeypatch.setattr(clik_pin.cli.paper, "reproduce", lambda *args, **kwargs: reproduce(*args, grids=TINY, **kwargs))


def test_reproduce_writes_every_file_for_both_scenarios(tmp_path: Path) -> None:
    reports = reproduce(
        tmp_path, executor=None, solver_report=False, replays=False, grids=TINY, echo=None
    )
    assert [report.scenario for report in reports] == ["paper", "paper-consistent"]
    assert not (tmp_path / "replays").exists() and not (tmp_path / "paper" / "solvers").exists()
    for scenario in ("paper", "paper-consistent"):
        folder = tmp_path / scenario
        for name in ("fig1.png", "fig2.png"):
            assert (folder / name).read_bytes()[:8] == PNG_MAGIC
        for name in ("fig1.csv", "fig2.csv", "sweep.csv", "budget.csv"):
            with open(folder / name, newline="") as handle:
                header = next(csv.reader(handle))
            assert set(FIGURE_COLUMNS) <= set(header) and list(COLUMNS) == header[: len(COLUMNS)]
        assert {row["method"] for row in read_paper_csv(folder / "fig1.csv")} == {"ee", "ie", "et", "it"}
        assert {row["theta"] for row in read_paper_csv(folder / "fig2.csv")} == {0.1, 0.35, 0.5, 0.65, 0.9}
        table = json.loads((folder / "margins.json").read_text())
        assert set(table) == {"ee", "ie", "et", "it", "theta=0.1", "theta=0.35", "theta=0.5", "theta=0.65", "theta=0.9"}
        for entry in table.values():
            assert all(key in entry for key in MARGIN_KEYS)
        claims = json.loads((folder / "claims.json").read_text())
        assert [claim["key"] for claim in claims] == [claim.key for claim in CLAIMS]
        assert {claim["verdict"] for claim in claims} <= VERDICTS
    assert (tmp_path / "claims.md").read_text().count("\n") == len(CLAIMS) + 2
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["runs"]["paper"] == 3 * 4 + 3 * 5 and summary["seconds"]["total"] > 0


def test_cli_paper_prints_the_margins_table(
    tmp_path: Path, tiny_grids: None, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["paper", "--out", str(tmp_path), "--scenarios", "paper", "--workers", "1", "--no-budget"]
    assert main([*argv, "--no-solvers", "--no-replays"]) == 0
    out = capsys.readouterr().out
    assert "stability margins" in out and "theta=0.65" in out and "paper" in out
    assert not (tmp_path / "replays").exists() and not (tmp_path / "paper" / "solvers").exists()


def test_cli_paper_writes_solver_report_and_replays(tmp_path: Path, tiny_grids: None) -> None:
    """The default extra reports: the solver comparison per scenario and offline HTML replays."""
    argv = ["paper", "--out", str(tmp_path), "--scenarios", "paper-consistent", "--workers", "1", "--no-budget"]
    with warnings.catch_warnings():  # -q prints nothing: the deliberately unstable runs keep their warnings inside
        warnings.simplefilter("error", ClikWarning)
        assert main([*argv, "--quick", "-q"]) == 0
    solvers = tmp_path / "paper-consistent" / "solvers"
    for name in ("solvers_fig1_paper-consistent.csv", "solvers_log_paper-consistent.png", "solvers_paper-consistent.md"):
        assert (solvers / name).stat().st_size > 0
    pages = sorted((tmp_path / "replays").glob("*.html"))
    assert [page.stem for page in pages] == sorted(REPLAYS)
    assert all("clik_pin replay" in page.read_text(encoding="utf-8")[:5000] for page in pages)


def test_cli_sweep_and_resume(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "s.csv"
    assert (
        main(["sweep", "--methods", "ee", "it", "--alphas", "1", "2", "--out", str(target), "--workers", "1", "-q"])
        == 0
    )
    assert len(read_csv(target, SCHEMA)) == 4
    assert (
        main(
            [
                "sweep",
                "--methods",
                "ee",
                "it",
                "theta",
                "--thetas",
                "0.35",
                "--alpha",
                "1",
                "3",
                "1",
                "--out",
                str(target),
                "--workers",
                "1",
                "--resume",
                "--margins",
            ]
        )
        == 0
    )
    assert len(read_csv(target, SCHEMA)) == 9
    assert "margins" in capsys.readouterr().out
    assert main(["sweep", "--methods", "ee", "--out", str(target)]) == 2


def test_cli_bound(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bound", "--scenario", "paper", "--method", "it", "--alpha", "10"]) == 0
    assert "holds" in capsys.readouterr().out
    assert main(["bound", "--scenario", "paper", "--method", "ie", "--alpha", "9"]) == 1
    assert "VIOLATED" in capsys.readouterr().out


@pytest.mark.parametrize("stem", ["fig1", "fig2"])
def test_figure_script_runs_quick(stem: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    spec = importlib.util.spec_from_file_location("paper_figure", REPO_ROOT / "scripts" / "paper_figure.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sweep = module.figure_sweep
    monkeypatch.setattr(module, "figure_sweep", lambda *args, **kwargs: sweep(*args, grids=TINY, **kwargs))
    assert module.main(["--figure", stem, "--quick", "--out", str(tmp_path), "--workers", "1"]) == 0
    assert (tmp_path / f"{stem}.png").read_bytes()[:8] == PNG_MAGIC
    assert len(read_paper_csv(tmp_path / f"{stem}.csv")) > 0


def test_cli_bound_recognises_the_scenario_robot_by_its_urdf_not_its_file_name(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A copy of the bundled URDF under another name is the scenario's robot (issue 11, bug 2)."""
    from clik_pin.robot import bundled_urdf_path

    copy = tmp_path / "my_arm.urdf"
    copy.write_bytes(bundled_urdf_path().read_bytes())
    argv = ["bound", "--scenario", "paper", "--method", "it", "--alpha", "10"]
    assert main([*argv, "--robot", "elbow3r"]) == 0
    reference = capsys.readouterr().out.splitlines()[1:]  # η, ν, the bound: all but the robot's name
    assert main([*argv, "--robot", str(copy)]) == 0
    assert capsys.readouterr().out.splitlines()[1:] == reference


def test_cli_sweep_offers_only_the_inverses_it_can_build(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``--inverse task-priority`` (it needs an objective) is a usage error, not a traceback (issue 11, bug 1)."""
    argv = ["sweep", "--methods", "ee", "--alphas", "1", "--out", str(tmp_path / "s.csv"), "--workers", "1", "-q"]
    assert main([*argv, "--inverse", "task-priority"]) == 2
    assert "invalid choice" in capsys.readouterr().err
    assert main([*argv, "--inverse", "damped"]) == 0
    assert read_csv(tmp_path / "s.csv", SCHEMA)[0]["inverse"] == "damped"


def _same_but_wall_times(first: Path, second: Path) -> list[str]:
    """Files that differ between two output folders beyond the wall times (CSV ``seconds``, summary ``seconds``)."""
    names = sorted({str(p.relative_to(first)) for p in first.rglob("*") if p.is_file()}
                   | {str(p.relative_to(second)) for p in second.rglob("*") if p.is_file()})
    differ = []
    for name in names:
        a, b = first / name, second / name
        if not (a.is_file() and b.is_file()):
            differ.append(name)
        elif name.endswith(".csv"):
            rows_a, rows_b = list(csv.reader(a.open())), list(csv.reader(b.open()))
            keep = [i for i, column in enumerate(rows_a[0]) if column != "seconds"]
            cells_a, cells_b = ([[r[i] for i in keep] for r in rows] for rows in (rows_a, rows_b))
            if rows_a[0] != rows_b[0] or cells_a != cells_b:
                differ.append(name)
        elif name == "summary.json":
            strip = {"seconds", "workers"}
            ja, jb = json.loads(a.read_text()), json.loads(b.read_text())
            if {k: v for k, v in ja.items() if k not in strip} != {k: v for k, v in jb.items() if k not in strip}:
                differ.append(name)
        elif a.read_bytes() != b.read_bytes():
            differ.append(name)
    return differ


def test_reproduce_on_a_pool_writes_what_it_writes_serially(tmp_path: Path) -> None:
    """Side by side on two processes (figures drawn there, the solver report reusing the sweep's runs) or
    serially in this process: the same bytes in every file but the wall times."""
    options = dict(grids=TINY, quick=True, replays=False, echo=None)
    reproduce(tmp_path / "serial", executor=None, **options)
    reproduce(tmp_path / "pool", workers=2, **options)
    assert (tmp_path / "pool" / "paper" / "solvers" / "solvers_log.png").read_bytes()[:8] == PNG_MAGIC
    assert _same_but_wall_times(tmp_path / "serial", tmp_path / "pool") == []
