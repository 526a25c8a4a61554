r"""Tracking errors in the path's own basis: regular and two singular directions (Section 4).

The paper expresses the error e[k] = x_d[k] − f(θ[k]) of a position task, at each step k, in
an orthonormal basis attached to the path:

1. the *regular* direction u_reg[k] = Δx_d[k] / ‖Δx_d[k]‖ (the direction of motion);
2. the *first singular* direction u_sin1[k] ⊥ u_reg[k];
3. the *second singular* direction u_sin2[k] = u_reg[k] × u_sin1[k] (right-handed).

The paper does not say which perpendicular it took as u_sin1. Here it is a parameter,
``first_singular``: a reference vector r whose component perpendicular to u_reg[k] is
normalised (one Gram-Schmidt step),

.. math::
    u_{sin1}[k] = \frac{r - (r·u_{reg}[k])\,u_{reg}[k]}{‖r - (r·u_{reg}[k])\,u_{reg}[k]‖}.

The default is r = world z, :data:`DEFAULT_FIRST_SINGULAR`: u_sin1 then lies in the vertical
plane of the motion and u_sin2 is horizontal, normal to it. If r is (nearly) parallel to
u_reg[k], the world x axis and then y are tried instead, in that order.

For the paper's path (eq. 50, in the plane x = 0, from θ[0] = (0, 0, π/2)) the arm never leaves
that plane, so with the default the error has no sin2 component at all (it is exactly 0 for
every method and gain) and all of the singular error is in sin1. Any other choice of r only
splits that one signal between the two singular components with fixed weights.

The per-run summary of the paper is max_k |e_reg[k]|, max_k |e_sin1[k]|, max_k |e_sin2[k]|.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument
from clik_pin.paper.constants import DIRECTIONS
from clik_pin.result import Result
from clik_pin.validation import as_matrix, as_vector

#: Default reference vector r of the first singular direction: world z (vertical).
DEFAULT_FIRST_SINGULAR = (0.0, 0.0, 1.0)
#: Fallback reference vectors, tried in order when r is parallel to the path direction.
FALLBACK_REFERENCES = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
#: A reference counts as parallel to u_reg when its perpendicular part is shorter than this.
PARALLEL_TOLERANCE = 1e-9  # [-], on unit vectors


@dataclass(frozen=True)
class Decomposition:
    """The error of a run in the path basis.

    Attributes:
        basis: Orthonormal bases, shape (K+1, 3, 3); ``basis[k]`` has rows u_reg[k],
            u_sin1[k], u_sin2[k].
        components: Error components (e_reg, e_sin1, e_sin2) per step, shape (K+1, 3) [m].
    """

    basis: NDArray[np.float64]
    components: NDArray[np.float64]

    @property
    def maxima(self) -> NDArray[np.float64]:
        """max_k |e_c[k]| for c = reg, sin1, sin2, shape (3,) [m]."""
        return np.max(np.abs(self.components), axis=0)

    @property
    def log10_maxima(self) -> NDArray[np.float64]:
        """log10 of :attr:`maxima`, shape (3,); −inf where a component is identically 0."""
        with np.errstate(divide="ignore"):
            return np.log10(self.maxima)

    def as_dict(self) -> dict[str, float]:
        """``{"max_reg", "max_sin1", "max_sin2", "log10_reg", "log10_sin1", "log10_sin2"}``."""
        out: dict[str, float] = {}
        maxima = self.maxima
        with np.errstate(divide="ignore"):
            logs = np.log10(maxima)  # log10_maxima, without computing the maxima again
        for name, value, log in zip(DIRECTIONS, maxima, logs, strict=True):
            out[f"max_{name}"] = float(value)
            out[f"log10_{name}"] = float(log)
        return out


def path_basis(directions: npt.ArrayLike, first_singular: npt.ArrayLike | None = None) -> NDArray[np.float64]:
    """Orthonormal path bases from path directions (Section 4's three basis vectors).

    Args:
        directions: Path velocities Δx_d[k], shape (K+1, 3) [m/s or m per step; only the
            direction is used]. A zero row takes the direction of the nearest earlier non-zero
            row (the start of a path at rest takes the first non-zero one).
        first_singular: Reference vector r of the first singular direction, shape (3,);
            world z (:data:`DEFAULT_FIRST_SINGULAR`) by default.

    Returns:
        Bases, shape (K+1, 3, 3): rows u_reg, u_sin1, u_sin2 of each step.

    Raises:
        InvalidArgument: If ``directions`` is not (K+1, 3), is all zero, or ``first_singular``
            is zero or not of shape (3,).
    """
    velocity = as_matrix(directions, "directions", 3)
    reference = as_vector(DEFAULT_FIRST_SINGULAR if first_singular is None else first_singular, "first_singular", 3)
    if not np.linalg.norm(reference) > 0:
        raise InvalidArgument("first_singular must be a non-zero vector, e.g. (0, 0, 1)")
    reference = reference / np.linalg.norm(reference)
    norms = np.linalg.norm(velocity, axis=1)
    nonzero = np.flatnonzero(norms > 0)
    if nonzero.size == 0:
        raise InvalidArgument("the path never moves (every Δx_d[k] is zero), so it has no regular direction")
    basis = np.empty((velocity.shape[0], 3, 3))
    last = int(nonzero[0])
    for k in range(velocity.shape[0]):
        if norms[k] > 0:
            last = k
        u_reg = velocity[last] / norms[last]
        for candidate in (reference, *map(np.asarray, FALLBACK_REFERENCES)):
            perpendicular = candidate - float(candidate @ u_reg) * u_reg
            length = float(np.linalg.norm(perpendicular))
            if length > PARALLEL_TOLERANCE:
                break
        u_sin1 = perpendicular / length
        basis[k] = (u_reg, u_sin1, _cross(u_reg, u_sin1))
    return basis


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[float, float, float]:
    """The cross product a × b of two 3-vectors, rounded as ``np.cross`` rounds it, without its call overhead."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return (a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0)


def directions_from_samples(x_desired: npt.ArrayLike) -> NDArray[np.float64]:
    """Path directions from the desired positions: x_d[k+1] − x_d[k], the last one repeated.

    Args:
        x_desired: x_d[k], shape (K+1, 3) [m], K ≥ 1.

    Returns:
        Forward differences, shape (K+1, 3) [m per step].

    Raises:
        InvalidArgument: With fewer than two samples.
    """
    samples = as_matrix(x_desired, "x_desired", 3)
    if samples.shape[0] < 2:
        raise InvalidArgument("need at least two desired positions to get a path direction; pass directions=Δx_d")
    forward = np.diff(samples, axis=0)
    return np.vstack([forward, forward[-1:]])


def decompose_errors(
    error: npt.ArrayLike,
    directions: npt.ArrayLike,
    first_singular: npt.ArrayLike | None = None,
) -> Decomposition:
    """Express position errors in the path basis.

    Args:
        error: Errors e[k] = x_d[k] − f(θ[k]), shape (K+1, 3) [m].
        directions: Path directions Δx_d[k], shape (K+1, 3) (see :func:`path_basis`).
        first_singular: Reference vector of the first singular direction (see
            :func:`path_basis`).

    Returns:
        The bases and the components e_c[k] = u_c[k] · e[k].

    Raises:
        InvalidArgument: If the shapes differ or are not (K+1, 3).
    """
    errors = as_matrix(error, "error", 3)
    basis = path_basis(directions, first_singular)
    if basis.shape[0] != errors.shape[0]:
        raise InvalidArgument(
            f"error and directions must have the same number of rows, got {errors.shape[0]} and {basis.shape[0]}"
        )
    return Decomposition(basis=basis, components=np.einsum("kij,kj->ki", basis, errors))


def decompose(
    result: Result,
    directions: npt.ArrayLike | None = None,
    first_singular: npt.ArrayLike | None = None,
) -> Decomposition:
    """The error decomposition of Section 4 for a position-task run.

    Args:
        result: A run of a 3-D position task (``result.error`` of shape (K+1, 3)).
        directions: Δx_d[k], shape (≥K+1, 3), e.g. ``path.dx_d`` (only the first K+1 rows
            are used, so a run that stopped early works). By default the directions are the
            forward differences of ``result.x_desired`` (:func:`directions_from_samples`),
            which for a straight line at constant speed give the same basis as Δx_d.
        first_singular: Reference vector of the first singular direction, shape (3,);
            world z by default (see the module docstring).

    Returns:
        The bases and components; ``.maxima`` is the paper's per-run summary.

    Raises:
        InvalidArgument: If the run is not a 3-D position task, or the shapes do not fit.
    """
    if result.error.ndim != 2 or result.error.shape[1] != 3:
        raise InvalidArgument(f"the decomposition needs a 3-D position task, got errors of shape {result.error.shape}")
    rows = result.error.shape[0]
    if directions is None:
        if rows >= 2:
            path_directions = directions_from_samples(result.x_desired)
        else:
            raise InvalidArgument("the run has a single sample; pass directions=path.dx_d")
    else:
        path_directions = as_matrix(directions, "directions", 3)
        if path_directions.shape[0] < rows:
            raise InvalidArgument(
                f"directions has {path_directions.shape[0]} rows, the run {rows}; pass the path's dx_d"
            )
        path_directions = path_directions[:rows]
    return decompose_errors(result.error, path_directions, first_singular)
