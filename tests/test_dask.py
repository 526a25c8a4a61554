"""Sweeps on a real Dask LocalCluster of 2 worker processes: same rows as serial, a killed worker costs nothing."""

from __future__ import annotations

import functools
import math
import os
import signal
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed", reason="the dask extra is not installed: pip install -e '.[dask]'")

from clik_pin.paper.scenarios import scenario_problem  # noqa: E402
from clik_pin.study.cluster import dask_client  # noqa: E402
from clik_pin.study.points import SCHEMA, Problem, build_problem, evaluate_point, grid  # noqa: E402
from clik_pin.study.sweep import read_csv, run_sweep  # noqa: E402

ROUND_OFF = 1e-12  # the same arithmetic in another process: equal up to printing


@pytest.fixture(scope="module")
def client():
    with dask_client("local:2") as dask:
        dask.wait_for_workers(2, timeout=60)
        yield dask


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=ROUND_OFF, abs=1e-300)
    return a == b


def test_cluster_sweep_equals_the_serial_one_row_for_row(client, tmp_path: Path) -> None:
    points = grid([scenario_problem("paper")], ["ee", "ie", "it", "theta"], [1.0, 5.0, 10.0, 15.0], thetas=[0.65])
    evaluate = functools.partial(evaluate_point, bound=True)
    serial = run_sweep(points, evaluate, SCHEMA, executor=None, csv_path=tmp_path / "serial.csv")
    remote = run_sweep(points, evaluate, SCHEMA, executor=client.get_executor(), csv_path=tmp_path / "dask.csv",
                       chunk_size=2)
    assert len(serial) == len(remote) == len(points)
    for one, other in zip(serial, remote, strict=True):
        differ = [name for name in SCHEMA.columns if name != "seconds" and not _same(one[name], other[name])]
        assert not differ, differ
    on_disk = read_csv(tmp_path / "dask.csv", SCHEMA)
    assert [SCHEMA.key(row) for row in on_disk] == [point.key for point in points]


def test_each_worker_builds_the_robot_once(client) -> None:
    problem = Problem(robot="elbow3r", task="position", offset=(0, 0.05, -0.05), steps=10, dt=0.1)
    points = grid([problem], ["ee", "ie", "it"], [float(alpha) for alpha in range(12)])
    client.run(build_problem.cache_clear)
    run_sweep(points, functools.partial(evaluate_point, bound=False), SCHEMA, executor=client.get_executor(),
              chunk_size=1)
    builds = client.run(lambda: build_problem.cache_info().misses)
    assert sum(builds.values()) <= len(builds) and max(builds.values()) == 1, builds  # 36 runs, ≤ 1 build each


def test_a_killed_worker_costs_nothing_but_time(client, tmp_path: Path) -> None:
    problem = Problem(robot="elbow3r", task="position", offset=(0, 0.2, -0.2), steps=150, dt=0.02)
    points = grid([problem], ["ie", "it"], [float(alpha) for alpha in range(10, 60, 4)])
    target = tmp_path / "fault.csv"
    outcome: dict[str, object] = {}

    def sweep() -> None:
        try:
            outcome["rows"] = run_sweep(points, functools.partial(evaluate_point, bound=False), SCHEMA,
                                        executor=client.get_executor(), csv_path=target, chunk_size=1,
                                        checkpoint_seconds=0.0)
        except BaseException as error:  # noqa: BLE001 - reported by the assertion below
            outcome["error"] = error

    before = client.run(os.getpid)
    thread = threading.Thread(target=sweep)
    thread.start()
    deadline = time.monotonic() + 60
    while not (target.exists() and len(read_csv(target, SCHEMA)) >= 2) and time.monotonic() < deadline:
        time.sleep(0.05)
    busy = [address for address, tasks in client.processing().items() if tasks]
    assert busy, "the sweep finished before a worker could be killed; make it longer"
    os.kill(before[busy[0]], signal.SIGKILL)
    thread.join(timeout=120)
    assert "error" not in outcome, outcome.get("error")
    rows = outcome["rows"]
    assert isinstance(rows, list) and len(rows) == len(points)
    on_disk = read_csv(target, SCHEMA)
    keys = [SCHEMA.key(row) for row in on_disk]
    assert sorted(keys) == sorted(point.key for point in points) and len(set(keys)) == len(keys)  # each once
    assert before[busy[0]] not in client.run(os.getpid).values()  # the killed process is gone (and replaced)


def test_cli_sweep_on_a_local_cluster_resumes_like_the_pool(tmp_path: Path) -> None:
    from clik_pin.cli import main

    target = tmp_path / "s.csv"
    argv = ["sweep", "--methods", "ee", "it", "--out", str(target), "--no-bound", "-q", "--dask", "local:2"]
    assert main([*argv, "--alphas", "1", "2"]) == 0
    first = {SCHEMA.key(row): row for row in read_csv(target, SCHEMA)}
    assert main([*argv, "--alphas", "1", "2", "3", "--resume"]) == 0
    rows = read_csv(target, SCHEMA)
    assert len(rows) == 6 and len({SCHEMA.key(row) for row in rows}) == 6
    for row in rows:  # the resumed rows are the first sweep's, not new runs
        if SCHEMA.key(row) in first:
            assert row["seconds"] == first[SCHEMA.key(row)]["seconds"]
