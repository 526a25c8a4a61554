"""The command line in-process: exit codes (0 ok, 1 failed run, 2 usage error) and messages on stderr."""

from __future__ import annotations

import importlib
import re
from pathlib import Path

import numpy as np
import pytest

import clik_pin
from clik_pin.cli import main
from clik_pin.paper import run_scenario

REPO = Path(__file__).resolve().parent.parent


def cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_console_script_target_exists() -> None:
    tomllib = pytest.importorskip("tomllib", reason="tomllib is in the standard library from Python 3.11")
    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    module, _, function = scripts["clik-pin"].partition(":")
    assert callable(getattr(importlib.import_module(module), function))


def test_help_shows_examples(capsys) -> None:
    code, out, _ = cli(capsys, "--help")
    assert code == 0 and "examples:" in out and "clik-pin run" in out
    code, out, _ = cli(capsys, "run", "--help")
    assert code == 0 and "examples:" in out and "--method" in out


def test_no_command_is_usage_error(capsys) -> None:
    code, _, err = cli(capsys)
    assert code == 2 and "usage:" in err


def test_run_prints_summary_and_writes(capsys, tmp_path) -> None:
    out_file = tmp_path / "run.npz"
    code, out, err = cli(capsys, "run", "--scenario", "paper", "--method", "it", "--alpha", "5", "--out", str(out_file))
    assert code == 0, err
    assert "max |error| per axis" in out and "converged in 30/30 steps" in out and "wrote" in out
    result = clik_pin.load(out_file)
    api = run_scenario("paper", method="it", alpha=5.0)
    np.testing.assert_array_equal(result.q, api.q)
    assert result.params["method"] == "it" and result.params["scenario"] == "paper"


def test_quiet_prints_nothing(capsys, tmp_path) -> None:
    code, out, err = cli(capsys, "run", "--method", "ee", "-q", "--out", str(tmp_path / "q.npz"))
    assert code == 0 and out == "" and err == ""


def test_existing_out_needs_force(capsys, tmp_path) -> None:
    target = tmp_path / "run.npz"
    target.write_bytes(b"keep me")
    code, out, err = cli(capsys, "run", "--out", str(target))
    assert code == 2 and "exists" in err and "--force" in err
    assert out == ""  # refused before computing
    assert target.read_bytes() == b"keep me"
    code, _, err = cli(capsys, "run", "--out", str(target), "--force", "-q")
    assert code == 0, err
    assert clik_pin.load(target).n_steps == 30


def test_unwritable_out_is_usage_error(capsys, tmp_path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code, _, err = cli(capsys, "run", "--out", str(blocker / "run.npz"))
    assert code == 2 and "not a folder" in err


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["run", "--method", "rk4"], "invalid choice: 'rk4'"),
        (["run", "--alpha", "abc"], "invalid float value: 'abc'"),
        (["run", "--alpha", "-1"], "alpha must be >= 0"),
        (["run", "--alpha", "nan"], "alpha must be finite"),
        (["run", "--method", "theta", "--theta", "2"], r"theta must lie in \[0, 1\]"),
        (["run", "--method", "theta"], "needs its weight"),
        (["run", "--method", "ee", "--theta", "0.5"], "theta is only used by method 'theta'"),
        (["run", "--frame", "hand"], "unknown frame 'hand'; valid frames: .*ee"),
        (["run", "--robot", "nosuchbot"], "unknown robot 'nosuchbot'"),
        (["run", "--scenario", "paper2"], "invalid choice: 'paper2'"),
        (["run", "--solver", "newtonish"], "invalid choice: 'newtonish'"),
        (["run", "--method", "it", "--iterations", "0"], "iteration count must be an integer >= 1"),
        (["run", "--method", "it", "--iterations", "tol:0"], "iteration tolerance must be > 0"),
        (["run", "--method", "it", "--iterations", "tol:1e-9,cap:0"], "iteration cap must be an integer >= 1"),
        (["run", "--method", "it", "--iterations", "lots"], "unknown iteration rule 'lots'"),
        (["nosuch"], "invalid choice: 'nosuch'"),
    ],
)
def test_usage_errors_exit_2(capsys, argv: list[str], match: str) -> None:
    code, _, err = cli(capsys, *argv)
    assert code == 2
    assert re.search(match, err), err
    assert "Traceback" not in err


def test_bad_urdf_files_exit_2(capsys, tmp_path) -> None:
    code, _, err = cli(capsys, "run", "--robot", str(tmp_path / "nope.urdf"))
    assert code == 2 and "does not exist" in err
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><link name='b'/><joint name='j' type='revolute'>"
                   "<parent link='a'/><child link='b'/></joint></robot>")
    code, _, err = cli(capsys, "run", "--robot", str(bad))
    assert code == 2 and "does not specify limits" in err
    assert "joint.cpp" not in err  # no C++ noise


def test_unstable_run_reports_non_convergence(capsys) -> None:
    code, out, _ = cli(capsys, "run", "--method", "ie", "--alpha", "12")
    assert code == 0  # the paper's scenario, off its line (missed, see below); the record says the iteration failed
    assert "converged in 0/30 steps" in out and "first failure at step k=0" in out


@pytest.mark.parametrize(
    ("argv", "status", "code"),
    [
        # Section 4's failing case: α·T_s = 1.2 past IE's bound, the joints run away from the line (hundreds
        # of rad/s), which is the paper's point and ran all its steps, so exit 0
        (["--scenario", "paper", "--method", "ie", "--alpha", "12"], "diverged", 0),
        # the same on the consistent line
        (["--scenario", "paper-consistent", "--method", "ie", "--alpha", "12"], "diverged", 0),
        # IE at α = 9.5 (α·T_s = 0.95): eq. (52)'s 52 iterations of a 0.95 contraction do not converge
        (["--scenario", "paper", "--method", "ie", "--alpha", "9.5"], "not-converged", 0),
        # the trapezoid at α = 15 converges and ends off the line, as the paper shows
        (["--scenario", "paper", "--method", "it", "--alpha", "15"], "missed", 0),
        # T_s·α = 1e5: the joints blow past the stop rule's 1e6 within a few steps
        (["--scenario", "paper", "--method", "ee", "--alpha", "1e6"], "diverged", 1),
    ],
)
def test_scenario_runs_exit_0_only_when_missed(capsys, argv: list[str], status: str, code: int) -> None:
    """A scenario run says its honest status; only a failure run to its end is exempt from exit 1."""
    got, out, err = cli(capsys, "run", *argv)
    options = dict(zip(argv[::2], argv[1::2], strict=True))
    api = run_scenario(options["--scenario"], method=options["--method"], alpha=float(options["--alpha"]),
                       on_singular="stop", warn=False)
    assert api.status == status and f"status: {status} (final ‖error‖ {api.final_error_norm:.3e}" in out
    assert got == code and f"clik-pin run: {status}: " in err
    assert ("exit 0: a paper scenario" in err) == (code == 0)
    if status == "missed":
        assert api.final_error_norm > 1e-3 and f"final ‖e‖ = {api.final_error_norm:.3g}" in err
    quiet, _, quiet_err = cli(capsys, "run", *argv, "-q")
    assert quiet == code and (f"clik-pin run: {status}: " in quiet_err) == (code == 1)  # -q: only a failure speaks


def test_scenario_status_follows_tolerance(capsys) -> None:
    """``--tolerance`` judges a scenario run too: Newton's IE at α = 12 ends 1.0-2.0 mm off the consistent line."""
    argv = ["run", "--scenario", "paper-consistent", "--method", "ie", "--alpha", "12", "--solver", "newton"]
    api = run_scenario("paper-consistent", method="ie", alpha=12.0, solver="newton", warn=False)
    assert 1e-3 < api.final_error_norm < 2e-3  # [m], the case's precondition
    code, out, err = cli(capsys, *argv)
    assert code == 0 and "status: missed" in out and "clik-pin run: missed: " in err
    code, out, err = cli(capsys, *argv, "--tolerance", "2e-3")
    assert code == 0 and "status: ok" in out and "missed" not in err


def test_singular_start_is_failed_run(capsys, tmp_path, monkeypatch) -> None:
    """A run that cannot proceed (singular J) exits 1, keeps what it has and says why."""
    from clik_pin.paper import scenarios

    singular = scenarios.Scenario(
        "singular", "elbow3r", "ee", "position", np.zeros(3),
        clik_pin.straight_line([0, 0, 2], [0, 0.1, 0], 5, 0.1), "stretched arm",
    )
    monkeypatch.setitem(scenarios.SCENARIOS, "paper", lambda: singular)  # --scenario paper is now this one
    out_file = tmp_path / "s.npz"
    code, out, _ = cli(capsys, "run", "--scenario", "paper", "--out", str(out_file))
    assert code == 1
    assert "WARNING (stopped): the run stopped in step k=0 (θ[0] → θ[1])" in out and "status: singular" in out
    loaded = clik_pin.load(out_file)
    assert not loaded.diverged and loaded.status == "singular" and loaded.stop_step == 0  # stopped, not diverged


def test_progress_policy(monkeypatch) -> None:
    import argparse

    from clik_pin.cli import common

    quiet, loud = argparse.Namespace(quiet=True), argparse.Namespace(quiet=False)
    monkeypatch.setattr("sys.stderr.isatty", lambda: True, raising=False)
    assert not common.show_progress(quiet) and common.show_progress(loud)
    monkeypatch.setattr("sys.stderr.isatty", lambda: False, raising=False)
    assert not common.show_progress(loud)
    with common.progress(loud, 5, "x") as bar:
        bar.update(1)  # the silent stand-in accepts tqdm's calls


def test_closed_pipe_is_not_a_traceback(monkeypatch) -> None:
    """``clik-pin run | head``: the reader closed early; main returns instead of raising."""
    import io

    class ClosedPipe(io.StringIO):
        def write(self, text: str) -> int:
            raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr("sys.stdout", ClosedPipe())
    assert main(["run", "--method", "ee"]) == 1


def _help_examples(command: str, capsys) -> list[list[str]]:
    """The ``clik-pin <command> ...`` lines of a subcommand's ``--help`` epilog, as argv lists."""
    import shlex

    assert main([command, "--help"]) == 0
    epilog = capsys.readouterr().out.split("examples:", 1)[1]
    lines = [line.split("#")[0].strip() for line in epilog.replace("\\\n", " ").splitlines()]
    return [shlex.split(line)[1:] for line in lines if line.startswith(f"clik-pin {command}")]


@pytest.mark.parametrize("command", ["run", "bound", "robots"])
def test_help_examples_work(command: str, capsys, tmp_path, monkeypatch) -> None:
    """Every example a --help shows for these quick commands runs and exits 0 (from the repo root,
    where the examples' relative paths such as urdf/elbow3r.urdf point)."""
    examples = _help_examples(command, capsys)
    assert examples, f"clik-pin {command} --help shows no example"
    monkeypatch.chdir(Path(__file__).resolve().parents[1])
    for argv in examples:
        argv = [str(tmp_path / arg) if arg.endswith(".npz") else arg for arg in argv]
        assert main(argv) == 0, f"example failed: clik-pin {' '.join(argv)}"


def test_a_saturated_cli_run_takes_the_compiled_core(tmp_path):
    """The default run on a real arm keeps its limits saturated and runs on the core (no progress callback)."""

    out = tmp_path / "ur5.npz"
    assert main(["run", "--robot", "ur5", "--offset", "0.05", "0", "0", "--steps", "50", "-q", "--out", str(out)]) == 0
    result = clik_pin.load(out)
    assert result.params["limits"] == "saturate"
