"""The README's Python examples run as written (in order, in one namespace, in a temp folder)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def test_readme_has_python_examples() -> None:
    assert len(python_blocks()) >= 2


def test_readme_python_examples_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    for block in python_blocks():
        exec(compile(block, str(README), "exec"), namespace)  # noqa: S102 - our own README
    assert (tmp_path / "run.npz").is_file()
    # the run followed its path, and the controller loop reproduced it (README: "reproduces run")
    result = namespace["result"]
    assert result.status == "ok"
    np.testing.assert_allclose(namespace["q"], result.q[-1], rtol=0, atol=1e-9)
