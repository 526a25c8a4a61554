"""How a run stops: the divergence rule and the words of each stop reason, in one place.

A run (Python path or compiled core) stops early when θ or e is no longer finite, a joint
coordinate or the error norm passes a bound (:class:`StopRule`), or the task Jacobian is singular
with ``on_singular="stop"``. The compiled core reports the reason as a code (``enum class Stop``
in ``src/clik_core/records.hpp``); :func:`core_stop_reason` words it as the Python path does.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from clik_pin.exceptions import SingularJacobian

#: A run stops when the task error norm exceeds this: the method has blown up.
MAX_ERROR = 1e6  # [task unit]
#: A run stops when a joint coordinate exceeds this in magnitude.
MAX_CONFIGURATION = 1e6  # [rad or m]
#: The stop reason when θ or e became NaN or infinite.
NON_FINITE = "values became non-finite"
#: The compiled core's stop codes (records.hpp, ``enum class Stop``); 0 is "no stop".
CORE_STOP_KINDS = {1: "non-finite", 2: "configuration", 3: "error", 4: "singular"}


@dataclass(frozen=True)
class StopRule:
    """When a run counts as diverged and stops (it then returns what it has, marked).

    Attributes:
        max_error: Largest allowed ‖e[k]‖₂ [task unit].
        max_configuration: Largest allowed |θ_i[k]| [rad or m].
    """

    max_error: float = MAX_ERROR
    max_configuration: float = MAX_CONFIGURATION

    def check(self, q: npt.NDArray[np.float64], error: npt.NDArray[np.float64]) -> str:
        """Why θ[k] and e[k] mean divergence, or ``""`` if they do not."""
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(error))):
            return NON_FINITE
        if float(np.max(np.abs(q))) > self.max_configuration:
            return self.configuration_message()
        norm = float(np.linalg.norm(error))
        if norm > self.max_error:
            return self.error_message(norm)
        return ""

    def configuration_message(self) -> str:
        """The stop reason when a joint coordinate exceeded :attr:`max_configuration`."""
        return f"a joint coordinate exceeded {self.max_configuration:g}"

    def error_message(self, norm: float) -> str:
        """The stop reason when ‖e‖ = ``norm`` exceeded :attr:`max_error`."""
        return f"the tracking error exploded (‖e‖ = {norm:.3g} > {self.max_error:g})"


def core_stop_reason(records: Mapping[str, Any], rule: StopRule, on_singular: str) -> str:
    """The stop reason of the compiled core's records, worded as the Python path words it (``""``: none).

    Raises:
        SingularJacobian: For a singular Jacobian with ``on_singular="raise"``.
    """
    kind = CORE_STOP_KINDS.get(int(records["stop"]), "")
    if kind == "singular":
        k = int(records["singular_k"])
        error = SingularJacobian(None if k < 0 else k, float(records["stop_value"]))
        if on_singular == "raise":
            raise error
        return str(error)
    if kind == "non-finite":
        return NON_FINITE
    if kind == "configuration":
        return rule.configuration_message()
    if kind == "error":
        return rule.error_message(float(records["stop_value"]))
    return ""
