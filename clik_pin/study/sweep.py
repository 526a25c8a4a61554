"""The sweep engine: many independent runs, on any executor, into one atomically written CSV.

A sweep is a list of points and an ``evaluate(point) -> row`` function. :func:`run_sweep` runs
every point, in chunks, on any :class:`concurrent.futures.Executor`, shows a tqdm progress bar
and writes the rows to a CSV whose columns a :class:`Schema` describes. It knows nothing of
robots or of the paper: the reproduction's grid lives in :mod:`clik_pin.paper.sweep`.

A point is any picklable object with the members of :class:`Point`: its identity in the CSV
(``key``), what it computes (``work_key()``: points with equal work keys share one run), a
rough cost for scheduling, and the fields that are its own in a shared run's row.

Execution:
    - ``executor="process"`` (default): a :class:`~concurrent.futures.ProcessPoolExecutor`
      with ``workers`` processes, created and shut down here (its workers ignore SIGINT, so
      Ctrl-C reaches only the parent); ``workers=1`` runs serially instead.
    - ``executor=None``: serially, in this process (for tests and debugging).
    - Any :class:`~concurrent.futures.Executor` instance (a thread pool, Dask's
      ``client.get_executor()``, ...): used as given and not shut down. ``evaluate`` and the
      points must then be picklable.

Files:
    The CSV has one row per point, in the order of ``points`` (rows of a resumed file that are
    not in ``points`` are kept after them). It is rewritten atomically (temporary file +
    rename) at checkpoints every ``checkpoint_seconds``, at the end, and when the sweep is
    interrupted (Ctrl-C keeps the finished rows, then re-raises ``KeyboardInterrupt``). With
    ``resume=True`` the rows already in the CSV are read and their points are not run again.
"""

from __future__ import annotations

import csv
import io
import math
import os
import sys
import time
from collections.abc import Callable, Hashable, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol, TypeVar

import numpy as np

from clik_pin.exceptions import InvalidArgument, OutputError, ResultFileError
from clik_pin.files import exclusive, write_text
from clik_pin.processes import check_workers, usable_cores, worker_init
from clik_pin.validation import check_memory, finite, non_negative, positive

#: Default number of worker processes (fewer on a machine with fewer cores).
DEFAULT_WORKERS = 2
#: Most points of one α grid (``--alpha START STOP STEP``).
MAX_GRID_POINTS = 1_000_000
#: Memory a point and its row take while a sweep runs, roughly [B] (a row is ~45 Python values).
BYTES_PER_POINT = 16_000
#: Default seconds between atomic rewrites of the CSV.
CHECKPOINT_SECONDS = 5.0  # [s]
#: Sentinel for "make a process pool" (the default ``executor``).
PROCESS = "process"
#: Without a chunk size, the runs are cut into about this many chunks (enough to balance a few
#: dozen workers), of at most :data:`MAX_AUTO_CHUNK` runs: a Dask task costs 3-11 ms of
#: scheduling, a few runs' worth (scripts/bench.py, "Sweep engine"; docs/bench.md).
AUTO_CHUNKS = 32
MAX_AUTO_CHUNK = 256

Row = dict[str, Any]


class Point(Protocol):
    """What the engine needs of a sweep point."""

    @property
    def key(self) -> tuple[str, ...]:
        """The point's identity in a CSV (the :attr:`Schema.key_columns` as text)."""
        ...

    def work_key(self) -> Hashable:
        """What the run computes: points with equal work keys give the same row."""
        ...

    def cost(self) -> float:
        """A rough relative cost, for scheduling the expensive points first."""
        ...

    def own_fields(self) -> Row:
        """The row fields that are the point's own when it shares a run with another point."""
        ...


P = TypeVar("P", bound=Point)


def number_key(value: float | None) -> str:
    """A number as it identifies a point: 10 significant digits, ``""`` for ``None``."""
    return "" if value is None else f"{float(value):.10g}"


@dataclass(frozen=True)
class Schema:
    """The columns of a sweep CSV.

    Attributes:
        column_types: Column name → type (``str``, ``float``, ``int``, ``bool``), in file order.
        key_columns: The columns that identify a point.
        retired: Columns that files written by older versions have and rows no longer do:
            :func:`read_csv` drops them, so that those files still load and resume (and are
            rewritten without them).
    """

    column_types: dict[str, type]
    key_columns: tuple[str, ...]
    retired: tuple[str, ...] = ()

    @property
    def columns(self) -> tuple[str, ...]:
        """Column names, in file order."""
        return tuple(self.column_types)

    def key(self, row: Row) -> tuple[str, ...]:
        """The identity of a row (or of a point's fields): its key columns as text."""
        return tuple(
            number_key(row.get(name)) if self.column_types[name] in (float, int) else str(row[name])
            for name in self.key_columns
        )


def alpha_grid(start: float, stop: float, step: float, *, max_points: int = MAX_GRID_POINTS) -> list[float]:
    """start, start+step, …, stop (inclusive), rounded to 10 decimals so 0.1 steps print cleanly.

    Args:
        start: First α ≥ 0 [1/s].
        stop: Last α ≥ ``start`` [1/s] (finite).
        step: Step > 0 [1/s].
        max_points: Most points the grid may have (checked before it is built).

    Raises:
        InvalidArgument: If a bound is not finite, ``step`` ≤ 0, ``start`` < 0,
            ``stop`` < ``start``, or the grid would have more than ``max_points`` points.
    """
    step = positive(step, "alpha step", " [1/s]")
    start = non_negative(start, "alpha start", " [1/s]")
    stop = finite(stop, "alpha stop")
    if stop < start:
        raise InvalidArgument(f"alpha stop must be >= start, got start={start:g}, stop={stop:g}")
    span = (stop - start) / step  # finite: both bounds are, and step > 0 (may still be huge)
    if not span < max_points:
        raise InvalidArgument(
            f"--alpha {start:g} {stop:g} {step:g} would have about {span + 1:.3g} points, more than {max_points}; "
            "give a larger step or a shorter range"
        )
    count = int(math.floor(span + 1e-9)) + 1
    grid = [round(start + i * step, 10) for i in range(count)]
    if len(set(grid)) != len(grid):
        raise InvalidArgument(
            f"--alpha step {step:g} is too small to tell the gains apart at {stop:g} (10 decimals); give a larger step"
        )
    return grid


def _evaluate_chunk(evaluate: Callable[[Any], Row], points: Sequence[Any]) -> list[Row]:
    return [evaluate(point) for point in points]


def default_workers() -> int:
    """:data:`DEFAULT_WORKERS`, or the machine's cores if it has fewer."""
    return min(DEFAULT_WORKERS, usable_cores())


def process_pool(workers: int = DEFAULT_WORKERS, *, oversubscribe: bool = False) -> ProcessPoolExecutor:
    """A process pool whose workers die with this process and ignore SIGINT (Ctrl-C interrupts only the parent).

    Raises:
        InvalidArgument: For more workers than cores without ``oversubscribe`` (see
            :func:`clik_pin.processes.check_workers`).
    """
    workers = check_workers(workers, oversubscribe=oversubscribe)
    return ProcessPoolExecutor(max_workers=workers, initializer=worker_init, initargs=(os.getpid(),))


def run_sweep(
    points: Sequence[P],
    evaluate: Callable[[P], Row],
    schema: Schema,
    *,
    csv_path: str | Path | None = None,
    executor: Executor | str | None = PROCESS,
    workers: int = DEFAULT_WORKERS,
    resume: bool = False,
    progress: bool | None = None,
    chunk_size: int | None = None,
    checkpoint_seconds: float = CHECKPOINT_SECONDS,
    description: str = "sweep",
    overwrite: bool = True,
    oversubscribe: bool = False,
    known: Sequence[Row] = (),
) -> list[Row]:
    """Run every point (see the module docstring for execution, files and resume).

    Args:
        points: The points.
        evaluate: ``evaluate(point) -> row``; picklable for process or cluster executors.
        schema: The CSV's columns.
        csv_path: Write the rows here (atomically, at checkpoints and at the end); ``None``
            keeps them in memory only.
        executor: ``"process"`` (a process pool of ``workers``), ``None`` (serial, in process)
            or any :class:`~concurrent.futures.Executor`.
        workers: Processes of the default pool (at most the machine's cores, and never more
            than the chunks); 1 means serial.
        resume: Read ``csv_path`` if it exists and skip the points it already holds (rows are
            checked; a torn last row is dropped and run again, with a note on stderr).
        progress: Show a tqdm bar; by default only when stderr is a terminal.
        chunk_size: Points per submitted task (fewer, larger tasks cut executor overhead);
            ``None``: about :data:`AUTO_CHUNKS` chunks of at most :data:`MAX_AUTO_CHUNK` points.
        checkpoint_seconds: Seconds between CSV rewrites.
        description: Label of the progress bar.
        overwrite: Replace an existing ``csv_path`` (without ``resume``); ``False`` refuses it.
        oversubscribe: Allow more ``workers`` than cores.
        known: Rows computed elsewhere, taken as they are for the points they key (as resumed
            rows are); rows of other points are ignored.

    Returns:
        The rows, in the order of ``points`` (resumed rows not in ``points`` follow).

    Raises:
        InvalidArgument: For a bad ``executor``, ``workers`` or ``chunk_size``, or a grid whose
            rows would not fit in memory.
        OutputError: If ``csv_path`` exists and neither ``overwrite`` nor ``resume`` is set, or
            another sweep is writing it (a lock file ``<csv_path>.lock`` holds its pid).
        ResultFileError: If ``resume`` finds a CSV that is not a sweep file of this schema.
        KeyboardInterrupt: After writing the finished rows, if interrupted.
    """
    if isinstance(executor, str) and executor != PROCESS:
        raise InvalidArgument(f"executor must be 'process', None or a concurrent.futures.Executor, got {executor!r}")
    if isinstance(executor, str):
        check_workers(workers, option="workers", oversubscribe=oversubscribe)
    if chunk_size is not None and (isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1):
        raise InvalidArgument(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    check_memory(float(len(points)) * BYTES_PER_POINT, f"a sweep of {len(points)} runs ({BYTES_PER_POINT} B each)",
                 "give fewer gains, methods or settings, or split the sweep into several CSVs")
    wanted = {point.key for point in points} if known else set()
    given = {key: row for key, row in ((schema.key(row), row) for row in known) if key in wanted}
    if csv_path is None:
        return _run_points(points, evaluate, schema, None, given, executor, workers, progress, chunk_size,
                           checkpoint_seconds, description)
    target = Path(csv_path)
    if target.exists() and not (overwrite or resume):
        raise OutputError(f"{str(target)!r} exists; pass --force to replace it, or --resume to add to it")
    with exclusive(target):
        done: dict[tuple[str, ...], Row] = {}
        if resume and target.exists():
            for row in read_csv(target, schema, torn="drop"):
                done[schema.key(row)] = row
        done.update(given)
        return _run_points(points, evaluate, schema, target, done, executor, workers, progress, chunk_size,
                           checkpoint_seconds, description)


def _run_points(
    points: Sequence[P],
    evaluate: Callable[[P], Row],
    schema: Schema,
    target: Path | None,
    done: dict[tuple[str, ...], Row],
    executor: Executor | str | None,
    workers: int,
    progress: bool | None,
    chunk_size: int | None,
    checkpoint_seconds: float,
    description: str,
) -> list[Row]:
    """The body of :func:`run_sweep`, once its checks are done and its file is locked."""
    from tqdm import tqdm

    wanted = [point for point in points if point.key not in done]

    # One run per work key; each point gets a copy of the row with its own fields.
    by_work: dict[Hashable, list[P]] = {}
    for point in wanted:
        by_work.setdefault(point.work_key(), []).append(point)
    leaders = sorted((group[0] for group in by_work.values()), key=lambda point: -point.cost())
    size = chunk_size or min(MAX_AUTO_CHUNK, max(1, math.ceil(len(leaders) / AUTO_CHUNKS)))
    chunks = [leaders[i : i + size] for i in range(0, len(leaders), size)]

    show = sys.stderr.isatty() if progress is None else progress
    bar = tqdm(total=len(wanted), desc=description, disable=not show, unit="run", dynamic_ncols=True)
    last_write = time.monotonic()

    def accept(rows: list[Row], chunk: Sequence[P]) -> None:
        nonlocal last_write
        for leader, row in zip(chunk, rows, strict=True):
            for point in by_work[leader.work_key()]:
                done[point.key] = {**row, **point.own_fields()}
                bar.update(1)
        if target is not None and time.monotonic() - last_write >= checkpoint_seconds:
            write_csv(_ordered(points, done), target, schema)
            last_write = time.monotonic()

    own_pool = None
    pool: Executor | None
    if isinstance(executor, str):
        count = min(workers, len(chunks))  # a worker more than the chunks would only idle
        pool = own_pool = process_pool(count, oversubscribe=True) if count > 1 else None
    else:
        pool = executor
    futures: dict[Future[list[Row]], list[P]] = {}
    try:
        if pool is None:
            for chunk in chunks:
                accept(_evaluate_chunk(evaluate, chunk), chunk)
        else:
            futures = {pool.submit(_evaluate_chunk, evaluate, chunk): chunk for chunk in chunks}
            for future in as_completed(futures):
                accept(future.result(), futures[future])
    except BaseException:
        for future in futures:  # an external executor (a cluster) keeps running what it was given otherwise
            future.cancel()
        if own_pool is not None:
            own_pool.shutdown(wait=False, cancel_futures=True)
            own_pool = None
        if target is not None:
            write_csv(_ordered(points, done), target, schema)
        bar.close()
        raise
    finally:
        if own_pool is not None:
            own_pool.shutdown()
    bar.close()
    rows = _ordered(points, done)
    if target is not None:
        write_csv(rows, target, schema)
    return rows


def _ordered(points: Sequence[Point], done: dict[tuple[str, ...], Row]) -> list[Row]:
    keys = [point.key for point in points if point.key in done]
    inside = set(keys)
    return [done[key] for key in keys] + [row for key, row in done.items() if key not in inside]


def _format(value: Any) -> str:
    """A CSV cell: ``""`` for ``None``, ``true``/``false``, a float's shortest repr, else ``str``."""
    kind = type(value)
    if kind is float:  # most cells: no isinstance chain for them
        return repr(value)
    if kind is str:
        return value
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return str(value)


def _parse(text: str, kind: type) -> Any:
    """A CSV cell as ``kind``; :class:`ValueError` if it is not one."""
    if text == "":
        return None if kind is not str else ""
    if kind is bool:
        if text not in ("true", "false"):
            raise ValueError(f"not true/false: {text!r}")
        return text == "true"
    if kind is int:
        return int(text)
    if kind is float:
        return float(text)
    return text


def csv_text(rows: Sequence[Row], schema: Schema) -> str:
    """The rows as CSV text: the schema's columns first, then any extra keys in order of appearance."""
    names = list(schema.columns)
    known = set(names)
    for row in rows:
        if not row.keys() <= known:
            for name in row:
                if name not in known:
                    known.add(name)
                    names.append(name)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(names)
    writer.writerows([_format(row.get(name)) for name in names] for row in rows)
    return buffer.getvalue()


def write_csv(rows: Sequence[Row], path: str | Path, schema: Schema) -> Path:
    """Write rows atomically (temporary file + rename), replacing ``path``.

    Raises:
        OutputError: If the folder cannot be written.
    """
    return write_text(path, csv_text(rows, schema))


def read_csv(path: str | Path, schema: Schema, *, torn: str = "raise") -> list[Row]:
    """Read a sweep CSV back into typed rows (floats, ints, bools; empty cells as ``None``).

    Every row is checked: its cells have the schema's types, its numeric key columns are finite
    and it has as many cells as the header. A file cut while it was written (a crash outside
    this package's atomic writes, a copy that stopped) ends in a torn row: with
    ``torn="drop"`` that last row is dropped with a note on stderr (its point is run again);
    any other bad row is an error.

    Args:
        path: The CSV.
        schema: Its columns.
        torn: ``"raise"`` or ``"drop"``: what to do with a bad last row.

    Raises:
        ResultFileError: If the file is missing, not text, lacks the key columns, or has a bad row
            (the message names the line and the column).
    """
    source = Path(path)
    try:
        text = source.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        reason = getattr(error, "strerror", None) or "not UTF-8 text"
        raise ResultFileError(
            f"cannot read sweep file {str(source)!r} ({reason}); give a CSV written by a sweep"
        ) from None
    try:
        table = list(csv.reader(io.StringIO(text, newline="")))
    except csv.Error as error:
        raise ResultFileError(f"{str(source)!r} is not a sweep CSV ({error}); delete it or drop --resume") from None
    header = table[0] if table else []
    missing = [name for name in schema.key_columns if name not in header]
    if missing or len(set(header)) != len(header):
        detail = f"missing columns {missing}" if missing else "repeated column names"
        raise ResultFileError(f"{str(source)!r} is not a sweep CSV ({detail}); delete it or drop --resume")
    body = table[1:]
    if body and torn == "drop" and not text.endswith("\n"):  # the writer ends every row with a newline
        print(f"clik-pin: note: {str(source)!r} ends in a torn row (line {len(body) + 1}, cut before its end); "
              "dropped it, its point is run again", file=sys.stderr)
        body = body[:-1]
    rows: list[Row] = []
    for number, cells in enumerate(body, start=2):
        try:
            rows.append(_typed_row(header, cells, schema))
        except ValueError as error:
            raise ResultFileError(
                f"{str(source)!r} line {number} is not a sweep row ({error}); delete the line or the file, "
                "or drop --resume"
            ) from None
    return rows


def _typed_row(header: list[str], cells: list[str], schema: Schema) -> Row:
    """One CSV row as typed values; :class:`ValueError` naming the bad column."""
    if len(cells) != len(header):
        raise ValueError(f"{len(cells)} cells, the header has {len(header)}")
    row: Row = {}
    for name, cell in zip(header, cells, strict=True):
        if name in schema.retired:
            continue
        kind = schema.column_types.get(name, str)
        try:
            row[name] = _parse(cell, kind)
        except ValueError:
            raise ValueError(f"column {name!r} is {cell!r}, not a {kind.__name__}") from None
    for name in schema.key_columns:
        value = row[name]
        if schema.column_types[name] in (float, int) and value is not None and not math.isfinite(value):
            raise ValueError(f"key column {name!r} is {value!r}, not finite")
    return row
