"""Issue 20: studies and files that cannot lose data or run away (bounded resources, no silent
overwrite, one writer per file, bad input refused everywhere, children that die with their parent).

Resource limits are tested with small limits set here (a fake free-memory figure, a small
unpack limit), never by exhausting the machine; anything that could crash the interpreter runs
in a subprocess.
"""

from __future__ import annotations

import io
import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from clik_pin import InvalidArgument, load_result
from clik_pin.cli import main
from clik_pin.exceptions import ClikError, OutputError, ResultFileError
from clik_pin.integrators import IterationRule
from clik_pin.study import points as study_points
from clik_pin.study.points import SCHEMA, Problem, StudyPoint, evaluate_point
from clik_pin.study.search import find_margins
from clik_pin.study.sweep import alpha_grid, read_csv, run_sweep

ZERO_DOF = "<robot name='z'><link name='base_link'/></robot>"
FIXED_ONLY = (
    "<robot name='f'><link name='base_link'/><link name='tip'/><joint name='j' type='fixed'>"
    "<parent link='base_link'/><child link='tip'/><origin xyz='0 0 0.1'/></joint></robot>"
)
PYTHON = sys.executable


def cli(capsys, *argv: str) -> tuple[int, str]:
    """Exit code and stderr of ``clik-pin argv`` run in this process."""
    code = main(list(argv))
    return code, capsys.readouterr().err


def child(code: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """Run ``code`` in a fresh interpreter (a crash there cannot take pytest down)."""
    return subprocess.run([PYTHON, "-c", code], capture_output=True, text=True, timeout=timeout, check=False)


# 1. Worker counts ---------------------------------------------------------------------------


def test_workers_above_the_cores_are_refused_before_any_fork(capsys, tmp_path) -> None:
    out = tmp_path / "wh.csv"
    code, err = cli(capsys, "sweep", "--methods", "ee", "--alphas", "1", "--out", str(out), "--workers", "1000000")
    assert code == 2 and "--workers 1000000 is more than" in err and "Traceback" not in err
    assert not out.exists()
    code, err = cli(capsys, "sweep", "--methods", "ee", "--alphas", "1", "--out", str(out),
                    "--dask", "local:99999999999")
    assert code == 2 and "--dask local:N 99999999999" in err
    from clik_pin.processes import check_workers, usable_cores

    with pytest.raises(InvalidArgument, match="--oversubscribe"):
        check_workers(usable_cores() + 1)
    assert check_workers(usable_cores() + 1, oversubscribe=True) == usable_cores() + 1
    with pytest.raises(InvalidArgument, match="per core"):
        check_workers(usable_cores() * 8 + 1, oversubscribe=True)


# 2. No degrees of freedom -------------------------------------------------------------------


@pytest.mark.parametrize("urdf, frame", [(ZERO_DOF, "base_link"), (FIXED_ONLY, "tip")])
@pytest.mark.parametrize("command", ["run", "sweep", "margins"])
def test_zero_dof_robot_is_a_usage_error_not_a_segfault(tmp_path, urdf, frame, command) -> None:
    robot = tmp_path / "zerodof.urdf"
    robot.write_text(urdf)
    extra = {"run": [], "sweep": ["--alphas", "1", "--methods", "ee", "--out", str(tmp_path / "z.csv")],
             "margins": ["--methods", "ee"]}[command]
    done = subprocess.run(
        [PYTHON, "-m", "clik_pin", command, "--robot", str(robot), "--frame", frame, "--offset", ".1", "0", "0",
         *extra], capture_output=True, text=True, timeout=120, check=False,
    )
    assert done.returncode == 2, done.stderr
    assert "no degrees of freedom" in done.stderr and "Traceback" not in done.stderr


def test_zero_dof_controller_and_task_raise_invalid_argument() -> None:
    done = child(
        "import pinocchio as pin\n"
        "from clik_pin import InvalidArgument\n"
        "from clik_pin.controller import ClikController\n"
        "from clik_pin.tasks import make_task\n"
        "for build in (lambda: ClikController(pin.Model(), 0), lambda: make_task('pose', pin.Model(), 0)):\n"
        "    try:\n"
        "        build()\n"
        "    except InvalidArgument as error:\n"
        "        print('refused:', error)\n"
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("refused: the model has no degrees of freedom") == 2


# 3. No silent overwrite ----------------------------------------------------------------------


def test_sweep_keeps_an_existing_out_without_force(capsys, tmp_path) -> None:
    precious = tmp_path / "p.txt"
    precious.write_text("precious\n")
    code, err = cli(capsys, "sweep", "--alphas", "1", "--methods", "ee", "--out", str(precious))
    assert code == 2 and "exists; pass --force" in err
    assert precious.read_text() == "precious\n"
    code, _ = cli(capsys, "sweep", "--alphas", "1", "--methods", "ee", "--out", str(precious), "--force", "-q")
    assert code == 0 and precious.read_text().startswith("problem,")


def test_margins_keeps_an_existing_folder_without_force(capsys, tmp_path) -> None:
    (tmp_path / "margins.json").write_text("{}")
    code, err = cli(capsys, "margins", "--methods", "ee", "--out", str(tmp_path))
    assert code == 2 and "already holds margins.json" in err
    assert (tmp_path / "margins.json").read_text() == "{}"


def test_library_sweep_refuses_an_existing_csv_with_overwrite_false(tmp_path) -> None:
    target = tmp_path / "s.csv"
    target.write_text("precious")
    with pytest.raises(OutputError, match="exists"):
        run_sweep([], evaluate_point, SCHEMA, csv_path=target, executor=None, overwrite=False)
    assert target.read_text() == "precious"


# 4. One writer per output --------------------------------------------------------------------


def test_a_second_writer_is_refused_while_the_first_holds_the_lock(tmp_path) -> None:
    from clik_pin.files import exclusive

    target = tmp_path / "s.csv"
    with exclusive(target):
        assert (tmp_path / "s.csv.lock").read_text().startswith(f"{os.getpid()}@")
        with pytest.raises(OutputError, match="being written by another run"):
            run_sweep([], evaluate_point, SCHEMA, csv_path=target, executor=None)
    assert not (tmp_path / "s.csv.lock").exists()


def test_the_lock_of_a_dead_writer_is_taken_over(tmp_path) -> None:
    dead = subprocess.Popen([PYTHON, "-c", "pass"])
    dead.wait()
    lock = tmp_path / "s.csv.lock"
    import socket

    lock.write_text(f"{dead.pid}@{socket.gethostname()}\n")
    os.utime(lock, (time.time() - 60, time.time() - 60))
    rows = run_sweep([], evaluate_point, SCHEMA, csv_path=tmp_path / "s.csv", executor=None)
    assert rows == [] and not lock.exists()


def test_two_concurrent_cli_sweeps_one_wins_one_is_refused(tmp_path) -> None:
    out = tmp_path / "race.csv"
    command = [PYTHON, "-m", "clik_pin", "sweep", "--methods", "ie", "it", "--alpha", "0", "10", "0.01",
               "--out", str(out), "--workers", "1", "--force", "-q"]  # 2002 runs: seconds of work
    first = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while not (tmp_path / "race.csv.lock").exists() and first.poll() is None and time.time() < deadline:
        time.sleep(0.01)
    second = subprocess.run(command, capture_output=True, text=True, timeout=120, check=False)
    first.communicate(timeout=120)
    if first.returncode == 0 and second.returncode == 0:
        pytest.skip("the first sweep ended before the second started")  # pragma: no cover - a very fast machine
    assert first.returncode == 0
    assert second.returncode == 2 and "being written by another run" in second.stderr
    assert len(read_csv(out, SCHEMA)) == 2 * 1001


# 5. Memory without bound -------------------------------------------------------------------


def test_steps_are_checked_against_the_free_memory(monkeypatch) -> None:
    monkeypatch.setattr("clik_pin.validation.available_memory", lambda: 100_000_000)  # 100 MB free
    study_points.build_problem.cache_clear()
    with pytest.raises(InvalidArgument, match=r"--steps 1000000 .* needs about .* of memory, more than the 50 MB"):
        study_points.build_problem(Problem(offset=(0.1, 0.0, 0.0), steps=1_000_000))
    study_points.build_problem(Problem(offset=(0.1, 0.0, 0.0), steps=1_000))


@pytest.mark.parametrize("command", ["run", "sweep", "margins"])
def test_a_billion_steps_are_refused_at_once(capsys, tmp_path, command) -> None:
    extra = {"run": [], "sweep": ["--alphas", "1", "--out", str(tmp_path / "b.csv")], "margins": []}[command]
    code, err = cli(capsys, command, "--offset", ".1", "0", "0", "--steps", "1000000000000", *extra)
    assert code == 2 and "needs about" in err and "of memory" in err


def test_alpha_grids_need_finite_bounds_and_a_point_count_that_fits() -> None:
    with pytest.raises(InvalidArgument, match="would have about 1e\\+308 points"):
        alpha_grid(0.0, 1e308, 1.0)
    with pytest.raises(InvalidArgument, match="alpha stop must be finite"):
        alpha_grid(0.0, float("inf"), 1.0)
    with pytest.raises(InvalidArgument, match="more than 10"):
        alpha_grid(0.0, 20.0, 1.0, max_points=10)
    assert alpha_grid(0.0, 1.0, 0.5) == [0.0, 0.5, 1.0]


def _result_file(tmp_path: Path) -> Path:
    from clik_pin.paper import run_scenario

    target = tmp_path / "good.npz"
    run_scenario("paper", method="ee", alpha=1.0, warn=False).save(target)
    return target


def _rewrite(source: Path, target: Path, *, meta: dict | None = None, **arrays: np.ndarray) -> Path:
    with np.load(source) as archive:
        entries = {name: archive[name] for name in archive.files}
    entries.update(arrays)
    if meta is not None:
        entries["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez(target, **entries)
    return target


def test_a_zip_bomb_is_refused_before_it_is_decompressed(tmp_path, monkeypatch) -> None:
    good = _result_file(tmp_path)
    bomb = tmp_path / "bomb.npz"
    with zipfile.ZipFile(good) as source, zipfile.ZipFile(bomb, "w", zipfile.ZIP_DEFLATED) as target:
        for entry in source.infolist():
            target.writestr(entry.filename, source.read(entry))
        buffer = io.BytesIO()
        np.save(buffer, np.zeros(4_000_000))  # 32 MB of zeros, ~30 kB packed
        target.writestr("padding.npy", buffer.getvalue())
    assert bomb.stat().st_size < 200_000
    monkeypatch.setattr("clik_pin.result.MAX_RESULT_BYTES", 10_000_000)
    with pytest.raises(ResultFileError, match="would unpack to"):
        load_result(bomb)


def test_an_array_header_claiming_terabytes_is_refused(tmp_path) -> None:
    good = _result_file(tmp_path)
    crafted = tmp_path / "claim.npz"
    with zipfile.ZipFile(good) as source, zipfile.ZipFile(crafted, "w") as target:
        for entry in source.infolist():
            data = source.read(entry)
            if entry.filename == "q.npy":
                header = io.BytesIO()
                np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False,
                                                              "shape": (10**12, 3)})
                data = header.getvalue() + bytes(64)
            target.writestr(entry.filename, data)
    with pytest.raises(ResultFileError, match="claims 24000000000000 bytes"):
        load_result(crafted)


# 6. Bisection ends -------------------------------------------------------------------------


def test_bisection_stops_at_the_float_spacing() -> None:
    point = StudyPoint(Problem(offset=(0.1, 0.0, 0.0)), "ee", 0.0)
    calls = []

    def evaluate(p: StudyPoint) -> dict:
        calls.append(p.alpha)
        failing = p.alpha > 1.0 / 3.0
        return {"alpha": p.alpha, "verdict": "diverged" if failing else "ok", "diverged": failing,
                "max_error_norm": 1.0}

    table, _ = find_margins([point], alpha_max=1.0, coarse_step=0.5, resolution=1e-300, evaluate=evaluate)
    low, high = table["ee"]["onset_bracket"]
    assert low <= 1.0 / 3.0 < high and np.nextafter(low, 1.0) == high
    assert len(calls) < 200  # about 54 halvings of a double, not forever


# 7. One validation everywhere -----------------------------------------------------------------

BAD_INPUTS = [
    (["--dt", "0"], "dt must be > 0"),
    (["--steps", "0"], "must be an integer >= 1, got 0"),
    (["--q0", "nan", "0", "0"], "--q0 must be finite"),
    (["--q0", "1"], "--q0 needs 3 values"),
    (["--task", "pose"], "no exact inverse exists"),  # 6 task axes on a 3-joint arm: refused at the first step
]


@pytest.mark.parametrize("options, message", BAD_INPUTS)
@pytest.mark.parametrize("command", ["sweep", "margins"])
def test_studies_refuse_what_run_refuses_with_the_same_message(capsys, tmp_path, command, options, message) -> None:
    path = ["--offset", ".1", "0", "0"]
    code, run_err = cli(capsys, "run", *path, *options)
    assert code == 2 and message in run_err
    extra = ["--alphas", "1", "--out", str(tmp_path / "s.csv")] if command == "sweep" else []
    code, err = cli(capsys, command, *path, *options, *extra)
    assert code == 2 and err.split("error: ", 1)[1] == run_err.split("error: ", 1)[1]
    assert not (tmp_path / "s.csv").exists()


@pytest.mark.parametrize("alphas, message", [("nan", "must be finite"), ("-1", "must be >= 0"),
                                             ("inf", "must be finite")])
def test_sweep_refuses_bad_gains(capsys, tmp_path, alphas, message) -> None:
    code, err = cli(capsys, "sweep", "--alphas", alphas, "--out", str(tmp_path / "s.csv"))
    assert code == 2 and message in err


def test_a_margin_search_without_a_valid_run_is_an_error() -> None:
    point = StudyPoint(Problem(offset=(0.1, 0.0, 0.0)), "ee", 0.0)

    def evaluate(p: StudyPoint) -> dict:
        return {"alpha": p.alpha, "verdict": "error", "diverged": True, "max_error_norm": float("nan"),
                "stop_reason": "it broke"}

    with pytest.raises(ClikError, match="no run of method ee was valid .* it broke"):
        find_margins([point], alpha_max=1.0, coarse_step=0.5, resolution=0.1, evaluate=evaluate)


# 8. Exit 2, not tracebacks ----------------------------------------------------------------------


@pytest.mark.parametrize("argv, message", [
    (["run", "--iterations", "2147483648"], "iteration count must be an integer <= 2147483647"),
    (["run", "--iterations", "tol:1e-10,cap:5,cap:6"], "cap:N at most once"),
    (["margins", "--alpha-max", "nan"], "--alpha-max must be finite"),
    (["sweep", "--alpha", "0", "inf", "1", "--out", "{tmp}/s.csv"], "alpha stop must be finite"),
    (["sweep", "--iterations", "2147483648", "--alphas", "1", "--out", "{tmp}/s.csv"], "iteration count"),
    (["run", "--alpha", "1e12"], "more than 2147483647"),
    (["run", "--alpha", "1e12"], "more than 2147483647"),  # the core would cast M to an int
    (["bound", "--alpha", "1e12"], "more than 2147483647"),
])
def test_bad_numbers_exit_2_with_a_message(capsys, tmp_path, argv, message) -> None:
    code, err = cli(capsys, *[word.format(tmp=tmp_path) for word in argv])
    assert code == 2 and message in err and "Traceback" not in err


def test_iteration_rules_are_bounded_and_read_once() -> None:
    with pytest.raises(InvalidArgument):
        IterationRule.parse("tol:1e-10,cap:5,cap:6")
    with pytest.raises(InvalidArgument):
        IterationRule.parse("tol:1e-10,bogus:3")
    with pytest.raises(InvalidArgument):
        IterationRule.parse(2**31)
    assert IterationRule.parse("tol:1e-10,cap:5").cap == 5


@pytest.mark.parametrize("change", ["params", "warning_step", "q_nan", "q_text", "diverged"])
def test_crafted_headers_are_refused_by_replay(capsys, tmp_path, change) -> None:
    good = _result_file(tmp_path)
    with np.load(good) as archive:
        meta = json.loads(archive["meta"].tobytes().decode())
        q = archive["q"]
    arrays: dict[str, np.ndarray] = {}
    if change == "params":
        meta["params"] = "robot"
    elif change == "warning_step":
        meta["warnings"] = [{"kind": "missed", "message": "m", "step": "x"}]
    elif change == "diverged":
        meta["diverged"] = "no"
    elif change == "q_nan":
        arrays["q"] = np.full_like(q, np.nan)
    else:
        arrays["q"] = np.full(q.shape, "a")
    crafted = _rewrite(good, tmp_path / "crafted.npz", meta=meta, **arrays)
    code, err = cli(capsys, "replay", str(crafted), "--html", str(tmp_path / "o.html"))
    assert code == 2 and "crafted.npz" in err and "Traceback" not in err


# 12. Resume ---------------------------------------------------------------------------------


def _sweep_csv(capsys, tmp_path: Path) -> Path:
    out = tmp_path / "r.csv"
    code, _ = cli(capsys, "sweep", "--methods", "ee", "--alphas", "1", "2", "3", "--out", str(out), "-q")
    assert code == 0
    return out


def test_resume_drops_a_torn_last_row_and_runs_it_again(capsys, tmp_path) -> None:
    out = _sweep_csv(capsys, tmp_path)
    text = out.read_text()
    last = text.rstrip("\n").rsplit("\n", 1)[1]
    out.write_text(text[: len(text) - len(last) // 2 - 1])  # cut in the middle of the last row
    code, err = cli(capsys, "sweep", "--methods", "ee", "--alphas", "1", "2", "3", "--out", str(out), "--resume")
    assert code == 0 and "torn row" in err
    rows = read_csv(out, SCHEMA)
    assert sorted(row["alpha"] for row in rows) == [1.0, 2.0, 3.0]


def test_resume_drops_a_row_cut_inside_its_key_columns(capsys, tmp_path) -> None:
    out = _sweep_csv(capsys, tmp_path)
    text = out.read_text()
    start = text.rstrip("\n").rfind("\n") + 1
    out.write_text(text[: start + 5])  # only part of the problem key of the last row
    code, err = cli(capsys, "sweep", "--methods", "ee", "--alphas", "1", "2", "3", "--out", str(out), "--resume")
    assert code == 0 and "torn row" in err
    assert sorted(row["alpha"] for row in read_csv(out, SCHEMA)) == [1.0, 2.0, 3.0]


def test_resume_refuses_a_non_numeric_cell(capsys, tmp_path) -> None:
    out = _sweep_csv(capsys, tmp_path)
    lines = out.read_text().splitlines(keepends=True)
    header = lines[0].rstrip("\n").split(",")
    cells = lines[1].rstrip("\n").split(",")
    cells[header.index("alpha")] = "abc"
    out.write_text(lines[0] + ",".join(cells) + "\n" + "".join(lines[2:]))
    code, err = cli(capsys, "sweep", "--methods", "ee", "--alphas", "1", "2", "3", "--out", str(out), "--resume")
    assert code == 2 and "line 2" in err and "'alpha' is 'abc'" in err and "Traceback" not in err


# 9. Children die with their parent ------------------------------------------------------------

POOL_PARENT = """
import os, sys, time
from clik_pin.study.sweep import process_pool
pool = process_pool(2)
futures = [pool.submit(time.sleep, 60) for _ in range(2)]
time.sleep(1.5)
print(' '.join(str(pid) for pid in pool._processes), flush=True)
os.kill(os.getpid(), {signal})
"""

SERVER_PARENT = """
import os, time
from clik_pin.viewer.server import ViewerServer
server = ViewerServer()
print(server._proc.pid, flush=True)
os.kill(os.getpid(), {signal})
"""


def _gone(pids: list[int], seconds: float = 10.0) -> bool:
    deadline = time.time() + seconds
    while time.time() < deadline:
        alive = []
        for pid in pids:
            try:
                os.kill(pid, 0)
                with open(f"/proc/{pid}/stat") as handle:  # a zombie awaiting its reaper is gone
                    if handle.read().split(") ")[-1].startswith("Z"):
                        continue
                alive.append(pid)
            except (ProcessLookupError, FileNotFoundError):
                pass
        if not alive:
            return True
        time.sleep(0.1)
    for pid in pids:  # do not leave them behind if the test fails
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="parent-death signal is Linux-only")
@pytest.mark.parametrize("sig", ["signal.SIGKILL", "signal.SIGTERM"])
@pytest.mark.parametrize("script", [POOL_PARENT, SERVER_PARENT], ids=["pool", "viewer"])
def test_children_die_with_their_parent(script, sig) -> None:
    if script is SERVER_PARENT:
        pytest.importorskip("meshcat")
    done = child("import signal\n" + script.format(signal=sig), timeout=120)
    pids = [int(word) for word in done.stdout.split()]
    assert pids, done.stderr
    assert _gone(pids)


# 13. Minor ----------------------------------------------------------------------------------------


def test_a_port_in_use_is_a_usage_error(capsys, tmp_path) -> None:
    pytest.importorskip("meshcat")
    import socket

    good = _result_file(tmp_path)
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        code, err = cli(capsys, "replay", str(good), "--port", str(port), "--no-wait")
    assert code == 2 and "already in use" in err


def test_the_cli_says_force_where_the_library_says_overwrite(capsys, tmp_path, monkeypatch) -> None:
    from clik_pin.result import Result

    target = tmp_path / "run.npz"

    def lose_the_race(self, path, *, overwrite=False):  # another run wrote --out while this one computed
        target.write_bytes(b"theirs")
        from clik_pin.files import atomic_write

        return atomic_write(Path(path), lambda handle: handle.write(b"mine"), overwrite=overwrite)

    monkeypatch.setattr(Result, "save", lose_the_race)
    code, err = cli(capsys, "run", "--out", str(target))
    assert code == 2 and "pass --force" in err and "overwrite=True" not in err
    assert target.read_bytes() == b"theirs"


# Issue 21, item 10: the command line on real arms -------------------------------------------------


@pytest.mark.parametrize("options, expected", [
    ([], (21.0, 0.5, 0.01)),  # the paper's scenario, T_s = 0.1 s: the paper's own search
    (["--task", "position", "--offset", ".1", "0", "0", "--dt", "0.01"], (210.0, 5.0, 0.1)),  # 1/T_s, 2/T_s inside
    (["--task", "position", "--offset", ".1", "0", "0", "--dt", "0.01", "--alpha-max", "50"], (50.0, 5.0, 0.1)),
])
def test_margins_search_defaults_follow_the_sample_period(capsys, monkeypatch, options, expected) -> None:
    seen = {}

    def fake(points, *, alpha_max, coarse_step, resolution, **kwargs):
        seen.update(alpha_max=alpha_max, coarse_step=coarse_step, resolution=resolution)
        return {}, []

    monkeypatch.setattr("clik_pin.study.search.find_margins", fake)
    code, err = cli(capsys, "margins", "--methods", "ee", "it", *options)
    assert code == 0, err
    assert (seen["alpha_max"], seen["coarse_step"], seen["resolution"]) == pytest.approx(expected)


@pytest.mark.parametrize("choice, kept", [("off", False), ("saturate", True), ("clamp", "clamp")])
@pytest.mark.parametrize("command", ["sweep", "margins"])
def test_studies_take_the_limits_option_of_run(capsys, monkeypatch, tmp_path, command, choice, kept) -> None:
    from clik_pin.cli import build_parser
    from clik_pin.cli.common import study_problems

    argv = [command, "--robot", "panda", "--offset", ".1", "0", "0", "--limits", choice]
    argv += ["--alphas", "1", "--out", str(tmp_path / "l.csv")] if command == "sweep" else []
    args = build_parser(argv).parse_args(argv)
    assert [problem.limits for problem in study_problems(args)] == [kept]
    code, err = cli(capsys, command, "--limits")  # the former on/off flag
    assert code == 2 and "expected one argument" in err


def test_replay_takes_quiet(capsys, tmp_path) -> None:
    good = _result_file(tmp_path)
    code = main(["replay", str(good), "--html", str(tmp_path / "o.html"), "-q"])
    out, err = capsys.readouterr()
    assert code == 0 and out == "" and (tmp_path / "o.html").exists()


@pytest.mark.parametrize("command", ["run", "sweep", "margins", "bound"])
def test_help_states_each_default_once(capsys, command) -> None:
    assert main([command, "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())  # argparse wraps lines
    assert "(default: None)" not in text
    import re

    assert not re.search(r"\(default: [^()]*\) \(default:", text)


def test_sigterm_of_a_sweep_keeps_its_finished_rows_and_frees_its_lock(tmp_path) -> None:
    out = tmp_path / "term.csv"
    sweep = subprocess.Popen(
        [PYTHON, "-m", "clik_pin", "sweep", "--methods", "ie", "it", "--alpha", "0", "10", "0.005",
         "--workers", "1", "--out", str(out), "-q"], stderr=subprocess.PIPE, text=True,  # 4002 runs
    )
    deadline = time.time() + 60
    while not (tmp_path / "term.csv.lock").exists() and time.time() < deadline:
        time.sleep(0.01)
    time.sleep(1.0)
    sweep.send_signal(signal.SIGTERM)
    _, err = sweep.communicate(timeout=60)
    assert sweep.returncode == 128 + signal.SIGTERM and "terminated" in err and "Traceback" not in err
    assert isinstance(read_csv(out, SCHEMA), list)  # whatever was finished, whole
    assert not (tmp_path / "term.csv.lock").exists()
