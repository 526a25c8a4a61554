"""How many iterations of Algorithm 1 (steps 2-3) an implicit step does."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

from clik_pin.exceptions import InvalidArgument
from clik_pin.validation import bounded_int, finite, positive

#: Default cap on iterations when stopping on a tolerance.
DEFAULT_CAP = 1000
#: Most iterations of one step: what the compiled core's ``int`` holds.
MAX_ITERATIONS = 2**31 - 1
#: With a fixed iteration count, a step counts as converged if its last alteration is below this.
CONVERGED_ALTERATION = 1e-8  # [rad] (∞-norm of the tangent vector)


@dataclass(frozen=True)
class IterationRule:
    """A rule for the number of iterations of an implicit step.

    Exactly one of three forms:

    - ``IterationRule.from_paper()``: M = ⌊5(1+α)⌋ iterations, eq. (52);
    - ``IterationRule.fixed(M)``: M iterations;
    - ``IterationRule.tolerance(tol, cap)``: iterate until the alteration of θ̃[k+1]
      (∞-norm) is at most ``tol``, at most ``cap`` times (Algorithm 1, step 4).

    With a fixed count, a step counts as converged when its last alteration is at most
    :data:`CONVERGED_ALTERATION`.

    Attributes:
        count: Fixed iteration count, or ``None``.
        tol: Alteration tolerance, or ``None``.
        cap: Iteration cap with a tolerance.
        paper: Whether the count follows eq. (52).
    """

    count: int | None = None
    tol: float | None = None
    cap: int = DEFAULT_CAP
    paper: bool = False

    @classmethod
    def from_paper(cls) -> IterationRule:
        """M = ⌊5(1+α)⌋, eq. (52)."""
        return cls(paper=True)

    @classmethod
    def fixed(cls, count: int) -> IterationRule:
        """Exactly ``count`` iterations."""
        return cls(count=bounded_int(count, "iteration count", 1, MAX_ITERATIONS))

    @classmethod
    def tolerance(cls, tol: float, cap: int = DEFAULT_CAP) -> IterationRule:
        """Iterate until the alteration is ≤ ``tol``, at most ``cap`` times."""
        return cls(tol=positive(tol, "iteration tolerance"), cap=bounded_int(cap, "iteration cap", 1, MAX_ITERATIONS))

    @classmethod
    def parse(cls, text: str | int | IterationRule) -> IterationRule:
        """Parse ``"paper"``, ``"30"`` or ``"tol:1e-10"`` / ``"tol:1e-10,cap:200"``.

        Raises:
            InvalidArgument: If the text is none of these forms.
        """
        if isinstance(text, IterationRule):
            return text
        if isinstance(text, int) and not isinstance(text, bool):
            return cls.fixed(text)
        if type(text) is str and cls is IterationRule:  # a rule is immutable: each text is read once
            return _parsed_text(text)
        return cls._read(text)

    @classmethod
    def _read(cls, text: object) -> IterationRule:
        """:meth:`parse` of a text (or anything that ``str`` makes one of)."""
        spec = str(text).strip().lower()
        if spec == "paper":
            return cls.from_paper()
        if spec.lstrip("+-").isdigit():
            return cls.fixed(int(spec))
        if spec.startswith("tol:"):
            parts = [part.split(":", 1) for part in spec.split(",")]
            names = [part[0].strip() for part in parts]
            if any(len(part) != 2 for part in parts) or set(names) - {"tol", "cap"} or len(set(names)) != len(names):
                raise InvalidArgument(
                    f"cannot read iteration rule {text!r}: give tol:X once and cap:N at most once, "
                    "e.g. tol:1e-10 or tol:1e-10,cap:200"
                )
            fields = {name: part[1] for name, part in zip(names, parts, strict=True)}
            try:
                tol = float(fields["tol"])
                cap = int(fields.get("cap", DEFAULT_CAP))
            except ValueError:
                raise InvalidArgument(
                    f"cannot read iteration rule {text!r}; write e.g. tol:1e-10 or tol:1e-10,cap:200"
                ) from None
            return cls.tolerance(tol, cap)
        raise InvalidArgument(f"unknown iteration rule {text!r}; use paper, a count such as 30, or tol:1e-10[,cap:200]")

    def budget(self, alpha: float) -> tuple[int, float | None]:
        """``(max_iterations, tol)`` for gain ``alpha`` [1/s].

        Raises:
            InvalidArgument: If the paper's rule at ``alpha`` exceeds :data:`MAX_ITERATIONS` (or α is not finite).
        """
        if self.paper:
            gain = finite(alpha, "alpha")
            count = 5.0 * (1.0 + gain)
            if not count <= MAX_ITERATIONS:
                raise InvalidArgument(
                    f"the paper's rule M = floor(5(1+α)) gives {count:.3g} iterations per step at α = {gain:g}, more "
                    f"than {MAX_ITERATIONS}; give a smaller α or another rule (e.g. tol:1e-10,cap:1000)"
                )
            return math.floor(count), None
        if self.count is not None:
            return self.count, None
        return self.cap, self.tol

    @property
    def label(self) -> str:
        """The rule as :meth:`parse` reads it."""
        if self.paper:
            return "paper"
        if self.count is not None:
            return str(self.count)
        return f"tol:{self.tol:g},cap:{self.cap}"


@lru_cache(maxsize=64)
def _parsed_text(text: str) -> IterationRule:
    """``IterationRule.parse(text)``, remembered (a run's spec, stepper and solver each parse the same text)."""
    return IterationRule._read(text)
