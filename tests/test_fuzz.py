"""Fuzz tests (hypothesis) of the command line's argument handling and of the result-file reader.

Any input ends in exit 0, 1 or 2 with a one-line message, never a traceback, within a time
budget (hypothesis' deadline per example) and a memory budget (an address-space limit set
here for the duration of the test). Sizes are kept small: tens of examples, short runs.
"""

from __future__ import annotations

import json
import os
import resource
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from clik_pin.cli import main
from clik_pin.exceptions import ClikError
from clik_pin.result import Result, load_result

#: Extra address space the code under test may take [B].
MEMORY_BUDGET = 2 * 2**30
#: Examples per fuzz test; CLIK_PIN_FUZZ_EXAMPLES=500 for a longer, randomized hunt.
EXAMPLES = int(os.environ.get("CLIK_PIN_FUZZ_EXAMPLES", "40"))
FUZZ = settings(max_examples=EXAMPLES, deadline=20_000, suppress_health_check=[HealthCheck.function_scoped_fixture],
                derandomize="CLIK_PIN_FUZZ_EXAMPLES" not in os.environ)

VALUES = ["0", "1", "-1", "2", "0.5", "nan", "inf", "-inf", "1e308", "1e-300", "2147483648", "1000000000000",
          "abc", "", "tol:1e-10", "tol:1e-10,cap:5,cap:6", "tol:x", "paper", "local:0", "ee", "it", "theta",
          "pose", "position", "elbow3r", "no-such-robot", "ee", "nowhere", "7000", "70000"]
FLAGS = ["--method", "--methods", "--alpha", "--alphas", "--theta", "--thetas", "--iterations", "--steps", "--dt",
         "--q0", "--offset", "--rotate-deg", "--target-pose", "--task", "--mask", "--frame", "--robot", "--limits",
         "--inverse", "--damping", "--solver", "--workers", "--chunk-size", "--alpha-max", "--coarse-step",
         "--resolution", "--scenario", "--scenarios", "--tolerance", "--velocity-limits", "--backend", "-q",
         "--force", "--resume", "--no-bound", "--oversubscribe", "--port", "--max-frames", "--speed"]
TOKENS = st.lists(st.sampled_from(FLAGS + VALUES), max_size=8)


@contextmanager
def memory_budget(extra: int = MEMORY_BUDGET) -> Iterator[None]:
    """Limit this process's address space to its current size plus ``extra`` bytes for the block."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    with open("/proc/self/statm") as handle:
        current = int(handle.read().split()[0]) * resource.getpagesize()
    limit = current + extra if hard == resource.RLIM_INFINITY else min(hard, current + extra)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


@pytest.fixture
def quick_studies(monkeypatch, tmp_path):
    """Studies that check everything but run nothing (their engines are tested elsewhere)."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("clik_pin.study.sweep._run_points", lambda *args, **kwargs: [])
    monkeypatch.setattr("clik_pin.study.search.find_margins", lambda *args, **kwargs: ({}, []))
    return tmp_path


def _exit_code(capsys, argv: list[str]) -> int:
    code = main(argv)
    out, err = capsys.readouterr()
    assert "Traceback" not in err + out, (argv, err)
    assert code in (0, 1, 2), (argv, code, err)
    if code == 2:
        assert err.strip(), argv  # a usage error says what was wrong
    return code


@pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="needs /proc for the memory budget")
@FUZZ
@given(command=st.sampled_from(["run", "sweep", "margins", "bound", "robots"]), tokens=TOKENS)
def test_cli_arguments_end_in_a_clean_exit(capsys, quick_studies, command, tokens) -> None:
    argv = [command, *tokens]
    if command == "sweep" and "--out" not in argv:
        argv += ["--out", str(quick_studies / "fuzz.csv")]
    if command == "run":
        argv = [word if word not in ("1e308", "2147483648", "1000000000000") or argv[i - 1] != "--alpha"
                else "1e3" for i, word in enumerate(argv)]  # a huge α with a huge iteration budget takes minutes
    with memory_budget():
        _exit_code(capsys, argv)


@pytest.fixture(scope="module")
def good_file(tmp_path_factory) -> Path:
    from clik_pin.paper import run_scenario

    target = tmp_path_factory.mktemp("fuzz") / "good.npz"
    run_scenario("paper", method="ee", alpha=1.0, warn=False).save(target)
    return target


def _load_cleanly(path: Path) -> None:
    try:
        with memory_budget():
            loaded = load_result(path)
    except ClikError:
        return
    assert isinstance(loaded, Result)


@FUZZ
@given(data=st.data())
def test_damaged_result_bytes_are_refused_cleanly(good_file, tmp_path, data) -> None:
    raw = bytearray(good_file.read_bytes())
    for _ in range(data.draw(st.integers(1, 8))):
        position = data.draw(st.integers(0, len(raw) - 1))
        raw[position] = data.draw(st.integers(0, 255))
    cut = data.draw(st.integers(len(raw) // 2, len(raw)))
    damaged = tmp_path / "damaged.npz"
    damaged.write_bytes(bytes(raw[:cut]))
    _load_cleanly(damaged)


JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**40), 2**40) | st.floats() | st.text(max_size=8),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=4),
    max_leaves=12,
)
HEADER_KEYS = ["diverged", "stop_step", "stop_reason", "params", "meta", "status", "warnings", "format_version"]


@FUZZ
@given(changes=st.dictionaries(st.sampled_from(HEADER_KEYS), JSON, min_size=1, max_size=4),
       array=st.sampled_from([None, "q", "t", "error", "iterations"]),
       fill=st.sampled_from([np.nan, np.inf, "a", 1e308, 0]))
def test_crafted_result_headers_are_refused_cleanly(capsys, good_file, tmp_path, changes, array, fill) -> None:
    with np.load(good_file) as archive:
        entries = {name: archive[name] for name in archive.files}
    header = json.loads(entries["meta"].tobytes().decode())
    header.update(changes)
    entries["meta"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    if array is not None:
        entries[array] = np.full(entries[array].shape, fill)
    crafted = tmp_path / "crafted.npz"
    np.savez(crafted, **entries)
    _load_cleanly(crafted)
    shutil.rmtree(tmp_path / "html", ignore_errors=True)
    _exit_code(capsys, ["replay", str(crafted), "--html", str(tmp_path / "html" / "o.html")])
