"""scripts/bench_paper.py's output comparison: wall times may differ, nothing else may."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "bench_paper.py"


def _module():
    spec = importlib.util.spec_from_file_location("bench_paper", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _folder(root: Path, seconds: str, value: str, total: float, png: bytes) -> Path:
    (root / "paper").mkdir(parents=True)
    (root / "paper" / "sweep.csv").write_text(f"alpha,max_reg,seconds\n1.0,{value},{seconds}\n")
    (root / "paper" / "fig1.png").write_bytes(png)
    (root / "summary.json").write_text(json.dumps({"runs": {"paper": 1}, "seconds": {"total": total}}))
    return root


def test_outputs_differ_only_beyond_wall_times(tmp_path: Path) -> None:
    differ = _module().different_files
    first = _folder(tmp_path / "a", "0.001", "0.5", 10.0, b"png")
    assert differ(first, _folder(tmp_path / "b", "0.002", "0.5", 12.0, b"png")) == []
    assert differ(first, _folder(tmp_path / "c", "0.001", "0.50000001", 10.0, b"png")) == ["paper/sweep.csv"]
    assert differ(first, _folder(tmp_path / "d", "0.001", "0.5", 10.0, b"PNG")) == ["paper/fig1.png"]
    (tmp_path / "d" / "extra.md").write_text("x")
    assert "extra.md (only in one)" in differ(first, tmp_path / "d")


def test_commands_take_turns_and_the_start_up_sweep_has_one_alpha() -> None:
    module = _module()
    orders = [module.run_order(["ours", "main", "base"], repeat) for repeat in range(6)]
    for position in range(3):  # over six repeats each command runs first, in the middle and last twice
        assert sorted(order[position] for order in orders) == ["base", "base", "main", "main", "ours", "ours"]
    assert [module.run_order(["a", "b"], repeat) for repeat in range(2)] == [["a", "b"], ["b", "a"]]
    sweep = ["py", "-m", "clik_pin", "sweep", "--methods", "ee", "it", "--alpha", "0", "21", "0.1", "--no-bound"]
    assert module.one_alpha(sweep) == ["py", "-m", "clik_pin", "sweep", "--methods", "ee", "it", "--no-bound",
                                       "--alphas", "1"]
    assert module.one_alpha(["py", "sweep", "--alphas", "1", "2", "-q"]) == ["py", "sweep", "-q", "--alphas", "1"]
