"""The paper's integration methods as a table of update-law weights (eqs. 5, 35, 39, 43).

Every method is the weighted-average update law (43),

.. math::
    θ[k+1] = θ[k] ⊕ T_s ((1-ϑ) Δθ[k] + ϑ Δθ[k+1]),

and differs only in its weight ϑ and in whether Δθ[k+1] is iterated to the implicit
solution (Algorithm 1 steps 2-4) or taken from the first guess of eq. (13):

=======  ====  ========  =====================================
name     ϑ     implicit  paper
=======  ====  ========  =====================================
ee       0     no        explicit Euler, eq. (5)
et       ½     no        explicit trapezoid, eq. (39), step 1 only
ie       1     yes       implicit Euler, eq. (35)
it       ½     yes       implicit trapezoid, eq. (39)
theta    ϑ     yes       weighted average (ϑ-method), eq. (43)
=======  ====  ========  =====================================

ϑ = 0 means explicit Euler and ϑ = 1 implicit Euler (codebases disagree on this).
"""

from __future__ import annotations

from dataclasses import dataclass

from clik_pin.exceptions import InvalidArgument, UnknownName
from clik_pin.validation import in_unit_interval


@dataclass(frozen=True)
class Method:
    """One integration method: the weight ϑ of Δθ[k+1] in the update law, and implicitness.

    Attributes:
        name: CLI name, one of :data:`METHOD_NAMES`.
        weight: ϑ ∈ [0, 1].
        implicit: Whether Δθ[k+1] is solved for (Algorithm 1) rather than guessed (eq. 13).
        order: Order of accuracy of the underlying integration rule.
    """

    name: str
    weight: float
    implicit: bool
    order: int

    @property
    def label(self) -> str:
        """Short label for tables and legends, e.g. ``"it"`` or ``"theta=0.65"``."""
        return f"theta={self.weight:g}" if self.name == "theta" else self.name


#: The fixed methods by name; ``theta`` takes its weight from the caller.
METHODS: dict[str, Method] = {
    "ee": Method("ee", 0.0, implicit=False, order=1),
    "et": Method("et", 0.5, implicit=False, order=2),
    "ie": Method("ie", 1.0, implicit=True, order=1),
    "it": Method("it", 0.5, implicit=True, order=2),
}

#: Every method name the API and the CLI accept.
METHOD_NAMES: tuple[str, ...] = ("ee", "ie", "et", "it", "theta")


def get_method(name: str, theta: float | None = None) -> Method:
    """The method called ``name``; ``"theta"`` needs ``theta`` (ϑ ∈ [0, 1]).

    Raises:
        UnknownName: If ``name`` is not a method; the message lists them.
        InvalidArgument: If ``theta`` is missing, outside [0, 1], or given with another method.
    """
    if name not in METHOD_NAMES:
        raise UnknownName("method", name, METHOD_NAMES)
    if name == "theta":
        if theta is None:
            raise InvalidArgument("method 'theta' needs its weight: pass theta=ϑ with 0 <= ϑ <= 1 (--theta)")
        weight = in_unit_interval(theta, "theta")
        return Method("theta", weight, implicit=True, order=2 if weight == 0.5 else 1)
    if theta is not None:
        raise InvalidArgument(f"theta is only used by method 'theta', not by {name!r}; drop it or use method 'theta'")
    return METHODS[name]
