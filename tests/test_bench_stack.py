"""scripts/bench_stack.py (talos stack vs pink, issue 22): arguments, table, a missing pink venv, and a tiny run.

The run against pink needs the pink venv of the script's docstring (``/work/venv-pink``); without it
that test is skipped. No timing is asserted.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"


def _module():
    spec = importlib.util.spec_from_file_location("bench_stack", SCRIPTS / "bench_stack.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _result(is_stack: bool, ours: float, pink: float) -> dict:
    side = {"median_us": 0.0, "q1_us": 0.0, "q3_us": 0.0, "hand_error_m": 1e-12, "feet_drift_max_m": 2e-12,
            "com_drift_m": 3e-12}
    return {
        "steps": 300, "dt_s": 0.01,
        "rounds": [{"pink_median_us": pink, "ours_median_us": ours},
                   {"pink_median_us": 2 * pink, "ours_median_us": ours}],
        "pink": {**side, "median_us": pink, "q1_us": pink - 1, "q3_us": pink + 1, "description": "pink 4.4.0 solve_ik"},
        "ours": {**side, "median_us": ours, "q1_us": ours - 1, "q3_us": ours + 1, "label": "OURS-LABEL",
                 "is_stack": is_stack},
        "ratio": ours / pink,
    }


def test_arguments_defaults_and_refusals(capsys: pytest.CaptureFixture[str]) -> None:
    bench = _module()
    args = bench.parse_args([])
    assert (args.rounds, args.steps, args.method, args.json) == (5, 300, "ee", None)
    assert args.pink_python == Path("/work/venv-pink/bin/python")
    args = bench.parse_args(["--rounds", "2", "--steps", "7", "--method", "it", "--json", "x.json"])
    assert (args.rounds, args.steps, args.method, args.json) == (2, 7, "it", Path("x.json"))
    for bad in (["--rounds", "0"], ["--steps", "-1"]):
        with pytest.raises(SystemExit) as stop:
            bench.parse_args(bad)
        assert stop.value.code == 2
    assert "must be at least 1" in capsys.readouterr().err


def test_table_ratios_and_the_label() -> None:
    bench = _module()
    table = bench.format_table(_result(is_stack=False, ours=100.0, pink=400.0))
    assert "| 1 | 400.0 | 100.0 | 0.250 |" in table
    assert "| 2 | 800.0 | 100.0 | 0.125 |" in table
    assert "| all steps (quartiles) | 400.0 (399.0–401.0) | 100.0 (99.0–101.0) | 0.250 |" in table
    assert "ours: OURS-LABEL" in table
    assert "not judged" in table and " met" not in table
    assert "TaskStack" in bench.OURS_LABEL and bench.OURS_IS_STACK
    assert "target ours/pink ≤ 0.5: met (0.250)" in bench.format_table(_result(is_stack=True, ours=100.0, pink=400.0))
    assert "not met (0.600)" in bench.format_table(_result(is_stack=True, ours=240.0, pink=400.0))


def test_missing_pink_venv_is_named_not_a_traceback(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bench = _module()
    missing = tmp_path / "no-venv" / "bin" / "python"
    out = tmp_path / "stack.json"
    assert bench.main(["--pink-python", str(missing), "--rounds", "1", "--steps", "2", "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"pink venv not found at {missing}, see docstring" in err
    assert "Traceback" not in err and not out.exists()
    assert bench.main(["--pink-python", str(tmp_path), "--rounds", "1", "--steps", "2", "--json", str(out)]) == 2
    assert "give the venv's bin/python" in capsys.readouterr().err and not out.exists()


def test_accuracy_against_forward_kinematics() -> None:
    """At the start the feet and CoM have not moved and the hand is the whole 10 cm from the line's end."""
    bench = _module()
    from clik_pin import defaults
    from clik_pin.robot import load_robot

    q0 = defaults.start_posture(load_robot("talos")).q
    figures = bench.accuracy(q0, q0)
    assert figures["feet_drift_max_m"] == 0.0 and figures["com_drift_m"] == 0.0
    assert figures["hand_error_m"] == pytest.approx(0.1, abs=1e-15)


@pytest.mark.skipif(not Path("/work/venv-pink/bin/python").exists(), reason="no pink venv (see scripts/bench_stack.py)")
def test_one_tiny_round_against_pink(tmp_path: Path) -> None:
    bench = _module()
    out = tmp_path / "stack.json"
    assert bench.main(["--rounds", "1", "--steps", "5", "--warmup", "2", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert len(result["rounds"]) == 1
    assert len(result["rounds"][0]["pink_step_us"]) == 5 and len(result["rounds"][0]["ours_step_us"]) == 5
    # 10 cm in 5 steps: the weighted QP gives a little of the feet (3e-6 m) for the hand; 1e-12 over 300 steps
    assert result["pink"]["feet_drift_max_m"] < 1e-4 and result["pink"]["limit_violation"] <= 1e-9
    assert result["ours"]["is_stack"] is True
    assert result["ours"]["feet_drift_max_m"] < 1e-3  # the soles held (5 steps of 2 cm: the drift is EE's O(Δθ²))
    # the pink script refuses a start of the wrong size with its own message, not a traceback
    bad = tmp_path / "bad.npy"
    np.save(bad, np.zeros(5))
    done = subprocess.run(["/work/venv-pink/bin/python", str(SCRIPTS / "bench_stack_pink.py"), "--q0", str(bad),
                           "--json", str(tmp_path / "pink.json")], capture_output=True, text=True, check=False)
    assert done.returncode == 2 and "expected 39 numbers" in done.stderr and "Traceback" not in done.stderr
