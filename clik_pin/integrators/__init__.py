"""Integration methods (their weights ϑ in the update law 11) and the solvers of the implicit step, as configurations.

The core integrates; the plain integrator is :mod:`clik_pin.reference.integrator`.
"""

from __future__ import annotations

from collections.abc import Callable

from clik_pin.exceptions import UnknownName
from clik_pin.integrators.base import ImplicitSolver, StepRecord
from clik_pin.integrators.fixed_point import FixedPoint
from clik_pin.integrators.iteration import IterationRule
from clik_pin.integrators.methods import METHOD_NAMES, METHODS, Method, get_method
from clik_pin.integrators.newton import Newton, QuasiNewton
from clik_pin.integrators.space import ConfigurationSpace, PinocchioSpace, VectorSpace

#: Implicit-step solvers by name; each factory takes the iteration rule.
SOLVERS: dict[str, Callable[[IterationRule], ImplicitSolver]] = {
    "fixed-point": FixedPoint,
    "newton": Newton,
    "quasi-newton": QuasiNewton,
}


def make_solver(name: str, iterations: IterationRule | str | int = "paper") -> ImplicitSolver:
    """The implicit solver called ``name`` with iteration rule ``iterations``.

    Raises:
        UnknownName: If there is no such solver; the message lists them.
    """
    if name not in SOLVERS:
        raise UnknownName("solver", name, SOLVERS)
    return SOLVERS[name](IterationRule.parse(iterations))


__all__ = [
    "METHODS",
    "METHOD_NAMES",
    "SOLVERS",
    "ConfigurationSpace",
    "FixedPoint",
    "ImplicitSolver",
    "IterationRule",
    "Method",
    "Newton",
    "PinocchioSpace",
    "QuasiNewton",
    "StepRecord",
    "VectorSpace",
    "get_method",
    "make_solver",
]
