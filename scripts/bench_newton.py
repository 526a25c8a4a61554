"""Measure the Newton solvers of the implicit step against the targets of issue 4.

On the paper scenario, both readings of eq. (51) ("paper": Δx_d = d/N; "paper-consistent":
Δx_d = d/(N·T_s)):

1. with the Newton solver, IE, IT and the ϑ-methods (ϑ ∈ {0.1, 0.35, 0.65, 0.9}) are stable —
   no divergence, every step converged, max ‖e‖ no larger than the path length — for every α
   of 0..21 step 0.1 and for α ∈ {25, 50, 100, 1000, 10⁴}. For ϑ < ½ this cannot hold for
   any solver: the ϑ-method itself is A-stable only for ϑ ≥ ½ (on ė = -αe its factor is
   (1 - T_s(1-ϑ)α)/(1 + T_sϑα), so it needs α < 2/(T_s(1-2ϑ))); those methods are checked
   against that limit instead (stable below it);
2. implicit Euler's max tracking error does not increase with α over that range;
3. mean Newton iterations per step ≤ 6 (to the 1e-12 step tolerance) for α ≤ 100;
4. at α = 18, IT with Newton has an error no larger than Algorithm 1 with M = ⌊5(1+α)⌋
   (eq. 52), at ≤ 1/5 of its Jacobian evaluations per step (also compared with Algorithm 1
   run to a 1e-14 tolerance, i.e. to the implicit solution itself).

On panda (example-robot-data), position task of ``panda_hand``, a 0.2 m line over 30 steps of
0.1 s from the loader's reference posture:

5. IE and IT with Newton stable for α up to 1000.

The quasi-Newton solver is run on the same grid for information. Writes ``bench_newton.json``
and ``bench_newton.md`` to ``--out``.

Usage::

    PYTHONPATH=. python scripts/bench_newton.py --out out/bench_newton      # ~1-2 min
    PYTHONPATH=. python scripts/bench_newton.py --quick --out /tmp/bn       # a few seconds
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

import clik_pin
from clik_pin.paper import get_scenario, run_scenario
from clik_pin.paths import straight_line
from clik_pin.tasks import make_task

#: α grid of Fig. 1 (0..21 step 0.1) plus the large gains of the issue [1/s].
FIG1_GRID = tuple(round(0.1 * i, 1) for i in range(211))
LARGE_GAINS = (25.0, 50.0, 100.0, 1000.0, 1e4)
QUICK_GRID = tuple(float(a) for a in range(0, 22, 3))
#: Methods measured: (method, ϑ) pairs.
METHODS = (("ie", None), ("it", None), ("theta", 0.1), ("theta", 0.35), ("theta", 0.65), ("theta", 0.9))
SCENARIOS = ("paper", "paper-consistent")
#: Target 3: mean iterations per step for α ≤ this.
ITERATION_GAIN_LIMIT = 100.0  # [1/s]
MAX_MEAN_ITERATIONS = 6.0
#: Target 4: the gain and the evaluation ratio.
COMPARE_GAIN = 18.0  # [1/s]
EVALUATION_RATIO = 0.2
#: Algorithm 1 run to the implicit solution, for reference.
TIGHT_FIXED_POINT = "tol:1e-14,cap:20000"
#: Ties within this relative amount count as "no larger" (round-off of equal solutions).
TIE = 1e-9
#: Panda scenario.
PANDA_FRAME = "panda_hand"
PANDA_DISPLACEMENT = (0.1, 0.1, -0.1414213562373095)  # [m], length 0.2
PANDA_STEPS = 30
PANDA_DT = 0.1  # [s]
PANDA_GAINS = (0.0, 1.0, 5.0, 10.0, 15.0, 20.0, 25.0, 50.0, 100.0, 200.0, 500.0, 1000.0)
QUICK_PANDA_GAINS = (1.0, 20.0, 1000.0)


def method_limit(theta: float | None, dt: float) -> float:
    """Largest stable α of the ϑ-method on the linear test equation: ∞ for ϑ ≥ ½, else 2/(T_s(1-2ϑ))."""
    weight = {"ie": 1.0, "it": 0.5}.get(str(theta), theta) if isinstance(theta, str) else theta
    if weight is None or weight >= 0.5:
        return math.inf
    return 2.0 / (dt * (1.0 - 2.0 * weight))


def _label(method: str, theta: float | None) -> str:
    return method if theta is None else f"theta={theta:g}"


def _summary(result: clik_pin.Result, bound: float) -> dict[str, object]:
    norms = np.linalg.norm(result.error, axis=1)
    max_error = float(np.max(norms)) if norms.size else math.nan
    steps = max(len(result.iterations), 1)
    stable = bool(not result.diverged and result.converged.all() and math.isfinite(max_error) and max_error <= bound)
    return {
        "max_error": max_error,
        "max_abs_error": float(np.max(np.abs(result.error))),
        "stable": stable,
        "diverged": bool(result.diverged),
        "all_converged": bool(result.converged.all()),
        "mean_iterations": float(np.sum(result.iterations) / steps),
        "max_iterations": int(np.max(result.iterations)) if result.iterations.size else 0,
        "mean_evaluations": float(np.sum(result.evaluations) / steps),
        "max_residual": float(np.nanmax(result.residual)) if result.residual.size else math.nan,
    }


def sweep_scenario(scenario: str, solver: str, gains: tuple[float, ...]) -> dict[str, list[dict[str, object]]]:
    """Every method of :data:`METHODS` with ``solver`` over ``gains`` on ``scenario``."""
    path = get_scenario(scenario).path
    bound = float(np.linalg.norm(path.x_d[-1] - path.x_d[0]))  # the error of not moving at all
    table: dict[str, list[dict[str, object]]] = {}
    for method, theta in METHODS:
        rows = []
        for alpha in gains:
            result = run_scenario(scenario, method=method, theta=theta, alpha=alpha, solver=solver, on_singular="stop")
            rows.append({"alpha": alpha, **_summary(result, bound)})
        table[_label(method, theta)] = rows
    return table


def non_increasing(rows: list[dict[str, object]]) -> tuple[bool, float, float | None]:
    """Whether max ‖e‖ never increases along ``rows`` (ties within :data:`TIE`), the largest
    relative increase, and the α where it happens."""
    worst, where = 0.0, None
    for before, after in zip(rows, rows[1:]):
        increase = (after["max_error"] - before["max_error"]) / max(before["max_error"], 1e-300)
        if increase > worst:
            worst, where = increase, after["alpha"]
    return worst <= TIE, worst, where


def compare_at(scenario: str, alpha: float) -> dict[str, object]:
    """Target 4: IT with Newton vs Algorithm 1 with M = ⌊5(1+α)⌋ at gain ``alpha``."""
    path = get_scenario(scenario).path
    bound = float(np.linalg.norm(path.x_d[-1] - path.x_d[0]))
    newton = _summary(run_scenario(scenario, method="it", alpha=alpha, solver="newton"), bound)
    fixed = _summary(run_scenario(scenario, method="it", alpha=alpha, solver="fixed-point", iterations="paper"), bound)
    tight = _summary(run_scenario(scenario, method="it", alpha=alpha, solver="fixed-point", iterations=TIGHT_FIXED_POINT), bound)
    ratio = newton["mean_evaluations"] / fixed["mean_evaluations"]
    return {
        "alpha": alpha,
        "newton": newton,
        "fixed_point_paper": fixed,
        "fixed_point_converged": tight,
        "evaluation_ratio_converged": newton["mean_evaluations"] / tight["mean_evaluations"],
        "error_relative_excess": newton["max_abs_error"] / fixed["max_abs_error"] - 1.0,
        "error_matches_converged": abs(newton["max_abs_error"] - tight["max_abs_error"]) <= TIE * tight["max_abs_error"],
        "evaluation_ratio": ratio,
        "error_no_larger": newton["max_abs_error"] <= fixed["max_abs_error"] * (1.0 + TIE),
        "evaluations_ok": ratio <= EVALUATION_RATIO,
    }


def panda_runs(gains: tuple[float, ...]) -> dict[str, object]:
    """Target 5: panda, position of ``panda_hand``, a 0.2 m line from the reference posture."""
    import example_robot_data

    loaded = example_robot_data.load("panda")
    robot = clik_pin.load_robot(loaded.model)
    q0 = np.asarray(loaded.q0, dtype=float)
    task = make_task("position", robot.model, PANDA_FRAME)
    start = task.value(robot.model.createData(), q0)
    path = straight_line(start, PANDA_DISPLACEMENT, PANDA_STEPS, PANDA_DT)
    bound = float(np.linalg.norm(PANDA_DISPLACEMENT))
    rows: dict[str, list[dict[str, object]]] = {}
    for method in ("ie", "it"):
        rows[method] = []
        for alpha in gains:
            result = clik_pin.run(robot, PANDA_FRAME, path, q0, method=method, alpha=alpha, solver="newton",
                                  on_singular="stop", limits=False, warn=False)  # the unconstrained method's stability
            rows[method].append({"alpha": alpha, **_summary(result, bound)})
    return {"q0": q0.tolist(), "start": start.tolist(), "displacement": list(PANDA_DISPLACEMENT), "bound": bound, "runs": rows}


def measure(quick: bool) -> dict[str, object]:
    """All targets; ``quick`` uses a coarse grid."""
    gains = (QUICK_GRID if quick else FIG1_GRID) + LARGE_GAINS
    report: dict[str, object] = {"quick": quick, "gains": list(gains), "scenarios": {}}
    for scenario in SCENARIOS:
        newton = sweep_scenario(scenario, "newton", gains)
        quasi = sweep_scenario(scenario, "quasi-newton", gains)
        dt = get_scenario(scenario).path.dt
        limits = {_label(m, t): method_limit(t if m == "theta" else {"ie": 1.0, "it": 0.5}[m], dt) for m, t in METHODS}
        stable = {label: all(row["stable"] for row in rows) for label, rows in newton.items()}
        unstable_at = {label: [row["alpha"] for row in rows if not row["stable"]] for label, rows in newton.items()}
        within_limit = {
            label: all(row["stable"] for row in rows if row["alpha"] < limits[label]) for label, rows in newton.items()
        }
        monotone, worst, where = non_increasing(newton["ie"])
        mean_iterations = {
            label: max(row["mean_iterations"] for row in rows if row["alpha"] <= min(ITERATION_GAIN_LIMIT, limits[label]))
            for label, rows in newton.items()
        }
        report["scenarios"][scenario] = {
            "newton": newton,
            "quasi_newton": quasi,
            "targets": {
                "stable": stable,
                "method_limit": {label: (None if math.isinf(v) else v) for label, v in limits.items()},
                "stable_below_method_limit": within_limit,
                "first_unstable": {label: (values[0] if values else None) for label, values in unstable_at.items()},
                "ie_error_non_increasing": monotone,
                "ie_largest_relative_increase": worst,
                "ie_largest_increase_at": where,
                "max_mean_iterations_alpha_le_100": mean_iterations,
                "iterations_ok": all(value <= MAX_MEAN_ITERATIONS for value in mean_iterations.values()),
                "quasi_newton_stable": {label: all(row["stable"] for row in rows) for label, rows in quasi.items()},
                "compare_alpha_18": compare_at(scenario, COMPARE_GAIN),
            },
        }
    report["panda"] = panda_runs(QUICK_PANDA_GAINS if quick else PANDA_GAINS)
    report["panda"]["stable"] = {m: all(row["stable"] for row in rows) for m, rows in report["panda"]["runs"].items()}
    return report


def _yes(value: bool) -> str:
    return "yes" if value else "**NO**"


def markdown(report: dict[str, object]) -> str:
    """The report as Markdown tables."""
    lines = ["# Newton solver of the implicit step: issue 4 targets", ""]
    lines.append(f"Grid: {len(report['gains'])} gains ({'quick' if report['quick'] else '0..21 step 0.1'} and 25, 50, 100, 1000, 1e4).")
    for scenario, block in report["scenarios"].items():
        targets = block["targets"]
        lines += ["", f"## Scenario `{scenario}`", "", "| method | stable for all α (Newton) | first unstable α | method's own limit 2/(T_s(1-2ϑ)) | stable below it | stable (quasi-Newton) | max mean iterations/step, α ≤ 100 |", "|---|---|---|---|---|---|---|"]
        for label in targets["stable"]:
            limit = targets["method_limit"][label]
            first = targets["first_unstable"][label]
            lines.append(
                f"| {label} | {_yes(targets['stable'][label])} | {'—' if first is None else f'{first:g}'} | "
                f"{'∞ (A-stable)' if limit is None else f'{limit:.4g}'} | {_yes(targets['stable_below_method_limit'][label])} | "
                f"{_yes(targets['quasi_newton_stable'][label])} | {targets['max_mean_iterations_alpha_le_100'][label]:.2f} |"
            )
        lines.append("")
        lines.append(
            f"IE max error non-increasing in α: {_yes(targets['ie_error_non_increasing'])} "
            f"(largest relative increase {targets['ie_largest_relative_increase']:.2e}"
            + (f" at α = {targets['ie_largest_increase_at']:g})" if targets["ie_largest_increase_at"] is not None else ")")
        )
        lines += ["", "| α | " + " | ".join(targets["stable"]) + " |", "|---" * (len(targets["stable"]) + 1) + "|"]
        shown = [a for a in report["gains"] if a in (0.0, 1.0, 5.0, 9.3, 10.0, 15.0, 18.0, 18.5, 20.0, 21.0) or a > 21.0]
        for alpha in shown:
            cells = []
            for rows in block["newton"].values():
                row = next(r for r in rows if r["alpha"] == alpha)
                cells.append(f"{row['max_error']:.3e} ({row['mean_iterations']:.2f} it)")
            lines.append(f"| {alpha:g} | " + " | ".join(cells) + " |")
        compare = targets["compare_alpha_18"]
        newton, fixed = compare["newton"], compare["fixed_point_paper"]
        lines += [
            "",
            f"IT at α = {compare['alpha']:g}: Newton max |e| = {newton['max_abs_error']:.6e} with {newton['mean_evaluations']:.2f} "
            f"evaluations/step; Algorithm 1 (M = ⌊5(1+α)⌋) {fixed['max_abs_error']:.6e} with {fixed['mean_evaluations']:.2f} "
            f"(ratio {compare['evaluation_ratio']:.3f}); error no larger: {_yes(compare['error_no_larger'])}, "
            f"≤ 1/5 of the evaluations: {_yes(compare['evaluations_ok'])} (Newton's error is larger by "
            f"{100 * compare['error_relative_excess']:.3g} %).",
            "",
            f"Algorithm 1 run to the implicit solution (tol 1e-14): max |e| = {compare['fixed_point_converged']['max_abs_error']:.6e} "
            f"with {compare['fixed_point_converged']['mean_evaluations']:.1f} evaluations/step; Newton matches it: "
            f"{_yes(compare['error_matches_converged'])}, at {compare['evaluation_ratio_converged']:.3f} of its evaluations.",
        ]
    panda = report["panda"]
    lines += ["", "## panda, position of `panda_hand`, 0.2 m line, 30 × 0.1 s, reference posture", ""]
    lines += ["| α | IE max ‖e‖ [m] | IE it/step | IT max ‖e‖ [m] | IT it/step |", "|---|---|---|---|---|"]
    for ie_row, it_row in zip(panda["runs"]["ie"], panda["runs"]["it"]):
        lines.append(
            f"| {ie_row['alpha']:g} | {ie_row['max_error']:.3e}{'' if ie_row['stable'] else ' (unstable)'} | {ie_row['mean_iterations']:.2f} | "
            f"{it_row['max_error']:.3e}{'' if it_row['stable'] else ' (unstable)'} | {it_row['mean_iterations']:.2f} |"
        )
    lines += ["", f"Stable: IE {_yes(panda['stable']['ie'])}, IT {_yes(panda['stable']['it'])}.", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; exit 0 when every target holds, 1 otherwise."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="coarse α grid and few panda gains (seconds)")
    parser.add_argument("--out", default="out/bench_newton", help="output directory")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    report = measure(args.quick)
    report["seconds"] = time.perf_counter() - started
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_newton.json").write_text(json.dumps(report, indent=1))
    text = markdown(report)
    (out / "bench_newton.md").write_text(text)
    print(text)
    ok = report["panda"]["stable"]["ie"] and report["panda"]["stable"]["it"]
    for block in report["scenarios"].values():
        targets = block["targets"]
        compare = targets["compare_alpha_18"]
        ok = ok and all(targets["stable_below_method_limit"].values()) and targets["ie_error_non_increasing"]
        ok = ok and targets["iterations_ok"] and compare["error_matches_converged"] and compare["evaluations_ok"]
        ok = ok and all(targets["stable"][label] for label, limit in targets["method_limit"].items() if limit is None)
    print(f"targets met (ϑ < ½ judged against their own limit; α = 18 against converged Algorithm 1): {ok} ({report['seconds']:.1f} s); wrote {out}/bench_newton.json and .md")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
