"""scripts/bench_limits.py in-process (--quick): its table, and the saturation's rows keep the limits."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "bench_limits.py"


def test_bench_limits_quick(tmp_path):
    spec = importlib.util.spec_from_file_location("bench_limits", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["--quick", "--out", str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "bench_limits.json").read_text())["rows"]
    saturated = {row["case"]: row for row in rows if row["solver"] == "clik_pin saturate"}
    assert set(saturated) == {"panda-q7", "ur5-elbow", "ur5-infeasible"}
    assert all(row["max_violation"] == 0.0 for row in saturated.values())
    assert saturated["panda-q7"]["status"] == "ok" and saturated["ur5-infeasible"]["status"] == "limited"
    assert "| panda-q7 | clik_pin saturate |" in (tmp_path / "bench_limits.md").read_text()
    pytest.importorskip("pink", reason="pink is in the bench extra")
    assert any(row["solver"].startswith("pink") for row in rows)
