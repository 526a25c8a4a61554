"""The exception family of clik_pin.

Every error the package raises on purpose derives from :class:`ClikError`, so a caller
can catch one class. Errors caused by a bad argument also derive from ``ValueError``.
Messages are one line: what was wrong, and what would be right.

Each class has an ``exit_code`` for the command line: 2 for usage errors (a bad argument, an
input file that is missing or not what it should be, an output that cannot or must not be
written: the command line has to change), 1 for runs that failed (a singular Jacobian, an
iteration that did not converge in strict mode).
"""

from __future__ import annotations

from collections.abc import Iterable


class ClikError(Exception):
    """Base class of every error raised by clik_pin.

    Attributes:
        exit_code: The command line's exit code for this error (1: the run failed).
    """

    exit_code: int = 1


class InvalidArgument(ClikError, ValueError):
    """An argument has the wrong shape, type, range or value (exit code 2)."""

    exit_code = 2


class UnknownName(InvalidArgument):
    """A name (method, solver, task, scenario, robot, frame) is not one of the valid ones.

    Attributes:
        kind: What was looked up, e.g. ``"method"``.
        name: The name that was given.
        valid: The names that exist.
    """

    def __init__(self, kind: str, name: object, valid: Iterable[str], hint: str = "") -> None:
        self.kind = kind
        self.name = name
        self.valid = sorted(valid)
        listing = ", ".join(self.valid) if self.valid else "(none)"
        message = f"unknown {kind} {name!r}; valid {kind}s: {listing}"
        if hint:
            message += f" ({hint})"
        super().__init__(message)


class FrameNotFound(UnknownName):
    """A frame name is not in the model; the message lists the frames that exist."""

    def __init__(self, name: object, valid: Iterable[str]) -> None:
        super().__init__("frame", name, valid)


class RobotLoadError(ClikError):
    """A robot description (URDF path, example-robot-data name) could not be loaded (exit code 2)."""

    exit_code = 2


class SingularJacobian(ClikError):
    """The task Jacobian is singular at a step, so its generalized inverse does not exist.

    Attributes:
        k: The step index where it happened (``None`` when not inside a run).
        measure: The singularity measure that fell below the threshold (see
            :func:`clik_pin.inverse.singularity_measure`).
    """

    #: How the message begins: a run stopped by this error is recognised by its stop reason.
    MESSAGE_START = "task Jacobian is singular"

    def __init__(self, k: int | None, measure: float, hint: str = "") -> None:
        self.k = k
        self.measure = measure
        where = f"at step k={k}" if k is not None else ""
        message = (
            f"{self.MESSAGE_START} {where} (singularity measure {measure:.3g}); "
            "start away from singular configurations or use a damped inverse"
        )
        if hint:
            message += f" ({hint})"
        super().__init__(message.replace("  ", " "))


class NotConverged(ClikError):
    """An implicit step's iteration did not converge and the caller asked to be strict.

    Attributes:
        k: The step index.
        iterations: Iterations done.
        alteration: The last alteration, [rad] (∞-norm).
    """

    def __init__(self, k: int, iterations: int, alteration: float) -> None:
        self.k = k
        self.iterations = iterations
        self.alteration = alteration
        super().__init__(
            f"implicit step k={k} did not converge after {iterations} iterations "
            f"(last alteration {alteration:.3g}); lower alpha or use --solver newton"
        )


class ResultFileError(ClikError):
    """A result file is missing, truncated, or not a clik_pin result (exit code 2)."""

    exit_code = 2


class OutputError(ClikError):
    """An output file or folder cannot be written, or exists and must not be overwritten (exit code 2)."""

    exit_code = 2


class ClikWarning(UserWarning):
    """A warning from clik_pin: the run goes on, but something the caller should know happened."""
