"""The claim checks on synthetic sweeps whose verdicts follow from numbers set here."""

from __future__ import annotations

import pytest

from clik_pin.paper.claims import CLAIMS, ScenarioData, check_claims
from clik_pin.paper.margins import margins
from clik_pin.study.stability import ONSET_FACTOR

ALPHAS = [0.5 * i for i in range(41)]  # 0..20 [1/s]
#: Where each synthetic method loses stability (its error jumps), None: never on the grid.
ONSETS = {"ee": None, "ie": 9.5, "et": 19.0, "it": 17.0}
#: The singular-direction error scale of each method (IT 10⁴ times smaller than EE and IE).
SIN1 = {"ee": 0.1, "ie": 0.1, "et": 0.1, "it": 1e-5}
ET_LOW = 0.01  # ET's sin1 scale for α ≤ 1: ten times better than the Euler methods there


def _rows() -> list[dict]:
    rows = []
    for label, onset in ONSETS.items():
        for alpha in ALPHAS:
            unstable = onset is not None and alpha >= onset
            scale = 10.0 if unstable else 1.0 / (1.0 + alpha)  # falls with α until the onset, then jumps
            sin1 = (ET_LOW if label == "et" and alpha <= 1.0 else SIN1[label]) / (1.0 + alpha)
            rows.append({
                "label": label, "method": label, "alpha": alpha, "implicit": label in ("ie", "it"),
                "diverged": False, "max_error_norm": scale, "max_reg": 0.5 * scale,
                "max_sin1": 10.0 if unstable else sin1, "spectral_radius": 0.5, "max_ratio": 0.5,
                "theorem1_holds": True, "theorem1_bound": 20.0,
            })
    return rows


@pytest.fixture(scope="module")
def verdicts() -> dict[str, dict[str, str]]:
    rows = _rows()
    table = margins(rows)
    return {entry["key"]: entry for entry in check_claims(ScenarioData("synthetic", rows, table))}


def test_synthetic_onsets_are_where_the_error_jumps() -> None:
    table = margins(_rows())
    assert {label: table[label]["onset"] for label in ONSETS} == ONSETS
    assert ONSET_FACTOR < 10.0 * (1.0 + ALPHAS[-1])  # the jump from 1/(1+α) to 10 exceeds F at every α


def test_onset_claims_follow_the_gap_to_the_paper(verdicts: dict[str, dict[str, str]]) -> None:
    assert verdicts["ie-onset"]["verdict"] == "agrees"  # |9.5 − 9.3| = 0.2 ≤ 0.5
    assert "difference +0.2" in verdicts["ie-onset"]["numbers"]
    assert verdicts["it-onset"]["verdict"] == "disagrees"  # |17 − 18.5| = 1.5 > 2 × 0.5
    assert verdicts["explicit-stable"]["verdict"] == "partly"  # EE none ≥ 20, ET 19 < 20


def test_singular_direction_claims_follow_the_error_ratios(verdicts: dict[str, dict[str, str]]) -> None:
    # IT's sin1 error is 1e4 times below the Euler methods' and, at α = 1, 1e3 times below ET's
    assert verdicts["it-two-orders"]["verdict"] == "agrees"
    assert f"min {ET_LOW / SIN1['it']:.3g}, median {SIN1['ee'] / SIN1['it']:.3g}" in verdicts["it-two-orders"]["numbers"]
    assert verdicts["euler-same"]["verdict"] == "agrees"  # EE and IE equal below IE's onset
    assert verdicts["et-better-low"]["verdict"] == "agrees"  # EE/ET = 10 ≥ 2 for 0 < α ≤ 1
    assert {entry["verdict"] for entry in verdicts.values()} <= {"agrees", "partly", "disagrees", "n/a"}
    assert len(verdicts) == len(CLAIMS)
