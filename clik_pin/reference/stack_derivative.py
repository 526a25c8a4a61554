r"""∂Δθ/∂θ of a prioritized task stack's law: what Newton needs on several levels (eq. 26 generalised).

A stack with levels 1..L (:class:`clik_pin.inverse.StackInverse`) computes its step by the
Siciliano–Slotine recursion, rows scaled by √w (A = S·J, b = S·r), P₀ = I, v₀ = 0:

.. math::
    B_l = A_l P_{l-1}, \quad ρ_l = b_l - A_l v_{l-1}, \quad
    G_l = B_l B_l^T + λ_l^2 I, \quad w_l = G_l^{-1} ρ_l, \quad
    v_l = v_{l-1} + B_l^T w_l, \quad P_l = P_{l-1} - B_l^+ B_l,

with λ₁ = 0 (the minimum-norm first level; ρ₁ = b₁, B₁ = A₁) and λ_l of the singularity-robust
damping of the lower levels, λ² = λ_max²(1 − (σ_min/ε)²) below ε (B_lᵀG_l⁻¹ is then that
inverse: Σ σᵢ/(σᵢ² + λ²) vᵢuᵢᵀ). Δθ = v_L. Along one tangent direction (∂ = ∂/∂θ_i, with
∂A = S·∂_iJ and ∂b = S·∂_i r given) every line differentiates in closed form:

.. math::
    ∂B_l = ∂A_l P_{l-1} + A_l ∂P_{l-1}, \quad ∂ρ_l = ∂b_l - ∂A_l v_{l-1} - A_l ∂v_{l-1},

    ∂v_l = ∂v_{l-1} + ∂B_l^T w_l + B_l^T G_l^{-1}\,(∂ρ_l - ∂B_l B_l^T w_l - B_l ∂B_l^T w_l - ∂(λ_l^2)\, w_l),

    ∂P_l = ∂P_{l-1} - (N_l\, ∂B_l^T B_l^{+T} + B_l^+ ∂B_l\, N_l), \quad N_l = I - B_l^+ B_l,

the last the derivative of the projector B⁺B onto B's row space at constant rank, and
∂(λ²) = −2λ_max² σ_min ∂σ_min/ε², ∂σ_min = u_minᵀ ∂B v_min, where the damping is active
(0 < σ_min < ε; λ is constant where σ_min ≡ 0). For one level the first line is the weighted
minimum-norm derivative of eq. (26): ∂_iJ# t = −J#(∂_iJ)Δθ + N(∂_iJ)ᵀw.

This is the readable reference; the compiled core's twin is ``Inverse::levels_derivative``
(``src/clik_core/inverse.hpp``), and the tests hold both against central finite differences.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from clik_pin.exceptions import InvalidArgument
from clik_pin.inverse import StackInverse
from clik_pin.reference.inverse import PROJECTOR_RANK_TOLERANCE, singularity_robust_damping


def prioritized_velocity_jacobian(
    inverse: StackInverse,
    jacobian: NDArray[np.float64],
    task_vector: NDArray[np.float64],
    jacobian_derivatives: NDArray[np.float64],
    task_vector_derivatives: NDArray[np.float64],
) -> NDArray[np.float64]:
    """∂Δθ/∂θ_i of Δθ = J#·r for the stack's prioritized inverse, every direction i at once.

    Args:
        inverse: The stack's inverse, prioritized, its first level minimum-norm.
        jacobian: J, shape (m, n) (the free columns under held joints).
        task_vector: r, shape (m,): t of eq. (8), or s·t − J_S·Δθ_S under held joints.
        jacobian_derivatives: ∂_iJ for each direction i, shape (d, m, n).
        task_vector_derivatives: ∂_i r for each direction i, shape (m, d) (α·E for the law).

    Returns:
        ∂Δθ/∂θ, shape (n, d): column i the derivative along direction i.

    Raises:
        InvalidArgument: If a lower level without damping (λ_max = 0) is rank-deficient, where
            the step is not differentiable.
    """
    rows, n = jacobian.shape
    scale = np.ones(rows) if inverse.row_scale is None else inverse.row_scale
    a_all = scale[:, None] * jacobian
    b_all = scale * task_vector
    da_all = scale[None, :, None] * jacobian_derivatives
    db_all = (scale[:, None] * task_vector_derivatives).T  # (d, m)
    directions = da_all.shape[0]
    velocity = np.zeros(n)
    d_velocity = np.zeros((directions, n))
    projector = np.eye(n)
    d_projector = np.zeros((directions, n, n))
    start = 0
    for level, size in enumerate(inverse.level_sizes):
        rows_l = slice(start, start + size)
        start += size
        a, da = a_all[rows_l], da_all[:, rows_l]
        block = a @ projector  # B_l (B₁ = A₁: P₀ = I)
        d_block = da @ projector + np.einsum("mn,dnk->dmk", a, d_projector)
        rest = b_all[rows_l] - a @ velocity  # ρ_l
        d_rest = db_all[:, rows_l] - da @ velocity - d_velocity @ a.T
        u, sigma, vt = np.linalg.svd(block, full_matrices=False)  # once, for the damping and the projector
        lam2, d_lam2 = _damping(inverse, level, d_block, u, sigma, vt)
        gram = block @ block.T + lam2 * np.eye(size)
        w = np.linalg.solve(gram, rest)
        step = block.T @ w
        inner = d_rest - d_block @ step - (block @ np.einsum("dmn,m->dn", d_block, w).T).T - d_lam2[:, None] * w
        d_velocity = d_velocity + np.einsum("dmn,m->dn", d_block, w) + np.linalg.solve(gram, inner.T).T @ block
        velocity = velocity + step
        if level + 1 == len(inverse.level_sizes):
            break
        rank = int(np.count_nonzero(sigma > PROJECTOR_RANK_TOLERANCE * sigma[0])) if sigma.size else 0
        if rank == n:
            break  # no null space left: the lower levels add nothing, nor do their derivatives
        pseudo = np.linalg.pinv(block, rcond=PROJECTOR_RANK_TOLERANCE)  # B⁺, (n, size)
        null = np.eye(n) - pseudo @ block
        d_row_space = null @ np.transpose(d_block, (0, 2, 1)) @ pseudo.T + pseudo @ d_block @ null
        projector = projector - vt[:rank].T @ vt[:rank]
        d_projector = d_projector - d_row_space
    return d_velocity.T


def _damping(
    inverse: StackInverse, level: int, d_block: NDArray[np.float64],
    u: NDArray[np.float64], sigma: NDArray[np.float64], vt: NDArray[np.float64],
) -> tuple[float, NDArray[np.float64]]:
    """λ_l² of a level and its derivative per direction, shape (d,): 0 for the minimum-norm first level.

    ``u``, ``sigma``, ``vt`` are the level block's thin SVD B = U·diag(σ)·Vᵀ.
    """
    directions = d_block.shape[0]
    if level == 0:
        return 0.0, np.zeros(directions)
    lower = inverse.lower
    size, n = d_block.shape[1:]
    smallest = float(sigma[-1]) if size <= n else 0.0
    lam = singularity_robust_damping(smallest, lower.threshold, lower.max_damping)
    if lam == 0.0 and (size > n or smallest == 0.0):
        raise InvalidArgument(
            "Newton's derivative of a rank-deficient priority level needs its damping (level_max_damping > 0)"
        )
    if lam == 0.0 or size > n or smallest == 0.0:
        return lam**2, np.zeros(directions)
    d_smallest = np.einsum("m,dmn,n->d", u[:, -1], d_block, vt[-1])  # ∂σ_min = u_minᵀ ∂B v_min
    return lam**2, -2.0 * lower.max_damping**2 * smallest * d_smallest / lower.threshold**2
