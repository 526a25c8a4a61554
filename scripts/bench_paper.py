"""Time ``clik-pin paper`` as a whole command against other checkouts', side by side (issue 19).

Each repeat runs every command once, each as ``PYTHON -m clik_pin paper --out <fresh folder> -q``
plus ``--paper-args``, in an order that changes from repeat to repeat (rotated, and reversed in
odd repeats), so that each command runs first, last and between the others as often as can be;
the report is the median wall time of each and the ratio of ours to each other's medians.
Interleaving makes all see the same load of a shared machine; the CPU time of each command (its
processes' user + system time) is reported too, as what the work costs whatever the load.
The outputs of the first repeat are compared file by file: equal bytes, or for the CSVs and
``summary.json`` equal apart from the wall-time fields (``seconds``), which differ between any
two runs.

With ``--sweep`` it also times ``clik-pin sweep`` (the reproduction's Fig. 1 grid on the
bundled arm, ``--no-bound``) on 1 and on 2 worker processes, interleaved the same way, and
reports the speed-up (time on 1 / time on 2); and the same command with one α (``--alphas 1``:
the interpreter, the imports, the checks and the CSV, what 2 workers cannot share), and the
speed-up of the rest ((t1 − t0) / (t2 − t0)).

Usage::

    python scripts/bench_paper.py --baseline-python /work/main/.venv/bin/python --out results/bench/paper.json
    python scripts/bench_paper.py --against main=/work/main/.venv/bin/python --against 1a70444=BASE/bin/python
    python scripts/bench_paper.py --baseline-python OTHER/bin/python --repeats 3 --paper-args "--quick"
    python scripts/bench_paper.py --sweep --repeats 3 --out /tmp/bench_paper.json   # no baseline: ours alone

Each other Python must import its own checkout's ``clik_pin`` (a venv whose ``.pth`` or editable
install points at that checkout); the script prints which ``clik_pin`` each one imports.
"""

from __future__ import annotations

import argparse
import csv
import filecmp
import json
import math
import os
import resource
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

#: The sweep of ``--sweep``: the reproduction's Fig. 1 grid (844 runs) on the bundled arm.
SWEEP_ARGS = ("--methods", "ee", "ie", "et", "it", "--alpha", "0", "21", "0.1", "--no-bound", "--force", "-q")
#: Fields that hold wall times, the only ones that may differ between two equal reproductions.
WALL_TIME_FIELDS = ("seconds",)


def clik_pin_location(python: str) -> str:
    """Where ``python`` imports ``clik_pin`` from (to show which checkout is being timed)."""
    probe = subprocess.run([python, "-c", "import clik_pin; print(clik_pin.__file__)"], capture_output=True,
                           text=True, check=False)
    if probe.returncode != 0:
        raise SystemExit(f"{python} cannot import clik_pin: {probe.stderr.strip().splitlines()[-1:]}")
    return probe.stdout.strip()


def timed(command: list[str]) -> tuple[float, float]:
    """Run ``command`` (output discarded unless it fails); its wall time and the CPU time of its processes [s].

    The CPU time (user + system of the command and its worker processes) says what the work
    costs whatever else the machine runs; the wall time is what a user waits.
    """
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    done = subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, check=False)
    seconds = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{shlex.join(command)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return seconds, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def different_files(first: Path, second: Path) -> list[str]:
    """The files that differ between two output folders, ignoring the wall-time fields; [] if none."""
    names = sorted({str(p.relative_to(first)) for p in first.rglob("*") if p.is_file()}
                   | {str(p.relative_to(second)) for p in second.rglob("*") if p.is_file()})
    differ = []
    for name in names:
        a, b = first / name, second / name
        if not (a.is_file() and b.is_file()):
            differ.append(f"{name} (only in one)")
        elif filecmp.cmp(a, b, shallow=False):
            continue
        elif name.endswith(".csv"):
            rows_a, rows_b = list(csv.reader(a.open())), list(csv.reader(b.open()))
            if not rows_a or rows_a[0] != rows_b[0] or len(rows_a) != len(rows_b):
                differ.append(f"{name} (header or row count)")
                continue
            keep = [i for i, column in enumerate(rows_a[0]) if column not in WALL_TIME_FIELDS]
            if any([x[i] for i in keep] != [y[i] for i in keep] for x, y in zip(rows_a, rows_b, strict=True)):
                differ.append(name)
        elif name.endswith("summary.json"):
            ja, jb = json.loads(a.read_text()), json.loads(b.read_text())
            if {k: v for k, v in ja.items() if k not in WALL_TIME_FIELDS} != {
                k: v for k, v in jb.items() if k not in WALL_TIME_FIELDS
            }:
                differ.append(name)
        else:
            differ.append(name)
    return differ


def run_order(names: list[str], repeat: int) -> list[str]:
    """The order of the commands in repeat ``repeat``: rotated by the repeat, reversed in odd repeats.

    Two commands alternate (a b, b a, a b, ...); three run a b c, a c b... so that over the repeats
    each runs first, last and in the middle.
    """
    turn = (repeat // 2) % len(names)
    rotated = names[turn:] + names[:turn]
    return rotated if repeat % 2 == 0 else rotated[::-1]


def side_by_side(
    commands: dict[str, list[str]], repeats: int, folders: Path, out_flag: str, loads: list[Any] | None = None
) -> tuple[dict[str, list[float]], dict[str, list[float]]]:
    """Wall and CPU times of each command per repeat, in changing order; each run writes a fresh folder.

    ``loads``, if given, receives ``[command, repeat, 1-minute load average after it]`` per run.
    """
    names = list(commands)
    walls: dict[str, list[float]] = {name: [] for name in names}
    cpus: dict[str, list[float]] = {name: [] for name in names}
    for repeat in range(repeats):
        for name in run_order(names, repeat):
            target = folders / f"{name}-{repeat}"
            wall, cpu = timed([*commands[name], out_flag, str(target)])
            walls[name].append(wall)
            cpus[name].append(cpu)
            load = os.getloadavg()[0]
            if loads is not None:
                loads.append([name, repeat, round(load, 2)])
            print(f"  repeat {repeat + 1}/{repeats} {name}: {wall:.2f} s wall, {cpu:.2f} s CPU, load {load:.1f}",
                  flush=True)
    return walls, cpus


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def one_alpha(command: list[str]) -> list[str]:
    """``command`` with its gains (``--alpha START STOP STEP`` or ``--alphas ...``) replaced by ``--alphas 1``."""
    kept: list[str] = []
    skip = 0
    for index, word in enumerate(command):
        if skip:
            skip -= 1
            continue
        if word == "--alpha":
            skip = 3
            continue
        if word == "--alphas":  # its values run up to the next option
            rest = command[index + 1:]
            skip = next((i for i, value in enumerate(rest) if value.startswith("-") and not _is_number(value)),
                        len(rest))
            continue
        kept.append(word)
    return [*kept, "--alphas", "1"]


def summary(walls: list[float], cpus: list[float]) -> dict[str, Any]:
    """Median and min of the wall times, median CPU time, and every time [s]."""
    return {"median": statistics.median(walls), "min": min(walls), "times": [round(t, 3) for t in walls],
            "cpu_median": statistics.median(cpus), "cpu_times": [round(t, 3) for t in cpus]}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and write its JSON."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--python", default=sys.executable, help="our Python (default: this one)")
    parser.add_argument("--baseline-python", default=None, help="the other checkout's Python, named 'baseline'")
    parser.add_argument("--against", action="append", default=[], metavar="NAME=PYTHON",
                        help="another checkout's Python under a name (repeat for several); omit both: ours alone")
    parser.add_argument("--repeats", type=int, default=5, help="runs of each command (default 5)")
    parser.add_argument("--paper-args", default="", help="more options of clik-pin paper, e.g. '--quick'")
    parser.add_argument("--sweep", action="store_true", help="also time clik-pin sweep on 1 and 2 workers")
    parser.add_argument("--sweep-only", action="store_true", help="time clik-pin sweep only (implies --sweep)")
    parser.add_argument("--sweep-args", default=shlex.join(SWEEP_ARGS),
                        help="the sweep's options (default: the Fig. 1 grid, --no-bound)")
    parser.add_argument("--out", default="results/bench/paper.json", help="the JSON report")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    report: dict[str, Any] = {"repeats": args.repeats, "cpu_count": os.cpu_count(), "paper_args": args.paper_args,
                              "load_average_before": list(os.getloadavg())}
    others = {"baseline": args.baseline_python} if args.baseline_python else {}
    for item in args.against:
        name, separator, python = item.partition("=")
        if not separator or not name or not python or name in ("ours", *others):
            parser.error(f"--against takes NAME=PYTHON with a new name other than 'ours', got {item!r}")
        others[name] = python
    pythons = {"ours": args.python, **others}
    report["clik_pin"] = {name: clik_pin_location(python) for name, python in pythons.items()}
    for name, location in report["clik_pin"].items():
        print(f"{name}: {pythons[name]} imports {location}")
    extra = shlex.split(args.paper_args)
    with tempfile.TemporaryDirectory(prefix="bench_paper.") as scratch:
        folders = Path(scratch)
        if not args.sweep_only:
            commands = {name: [python, "-m", "clik_pin", "paper", "-q", *extra] for name, python in pythons.items()}
            print(f"clik-pin paper {args.paper_args}".rstrip() + f", {args.repeats} repeats:")
            report["paper_loads"] = []
            times, cpus = side_by_side(commands, args.repeats, folders, "--out", report["paper_loads"])
            report["paper"] = {name: summary(values, cpus[name]) for name, values in times.items()}
            for other in others:
                ratio = statistics.median(times["ours"]) / statistics.median(times[other])
                cpu_ratio = statistics.median(cpus["ours"]) / statistics.median(cpus[other])
                differing = different_files(folders / "ours-0", folders / f"{other}-0")
                suffix = "" if other == "baseline" else f"_{other}"
                report["paper"].update({f"ratio{suffix}": ratio, f"cpu_ratio{suffix}": cpu_ratio,
                                        f"differing_files{suffix}": differing})
                print(f"ours / {other} = {ratio:.3f} wall, {cpu_ratio:.3f} CPU (medians); outputs differ in: "
                      f"{differing or 'nothing but wall times'}")
        if args.sweep or args.sweep_only:
            sweep_args = shlex.split(args.sweep_args)
            sweep = [args.python, "-m", "clik_pin", "sweep", *sweep_args]
            commands = {f"workers{n}": [*sweep, "--workers", str(n)] for n in (1, 2)}
            commands["one_alpha"] = [*one_alpha(sweep), "--workers", "1"]
            print(f"clik-pin sweep {args.sweep_args}, 1 vs 2 workers (and one α, the start-up):")
            report["sweep_args"] = args.sweep_args
            report["sweep_loads"] = []
            times, cpus = side_by_side(commands, args.repeats, folders, "--out", report["sweep_loads"])
            report["sweep"] = {name: summary(values, cpus[name]) for name, values in times.items()}
            one, two, start = (statistics.median(times[name]) for name in ("workers1", "workers2", "one_alpha"))
            speedup = one / two
            beyond = (one - start) / (two - start) if two > start else math.inf
            report["sweep"].update(speedup=speedup, speedup_beyond_start=beyond)
            print(f"speed-up on 2 workers = {speedup:.2f} (medians); start-up (one α) {start:.2f} s, "
                  f"the rest {beyond:.2f}x")
    report["load_average_after"] = list(os.getloadavg())
    target = Path(args.out)
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
