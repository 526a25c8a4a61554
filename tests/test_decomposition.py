"""Tests of clik_pin.paper.decomposition: orthonormal path bases and exact reconstruction."""

from __future__ import annotations

import numpy as np
import pytest

import clik_pin
from clik_pin.paper.decomposition import decompose, decompose_errors, directions_from_samples, path_basis
from clik_pin.exceptions import InvalidArgument
from clik_pin.paper import run_scenario

ORTHO_TOL = 1e-12  # [-]: Gram-Schmidt + cross product on unit vectors, rounding only
RECON_TOL = 1e-12  # [m]
N_SAMPLES = 50


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(20240503)


def test_basis_is_orthonormal_and_right_handed(rng: np.random.Generator) -> None:
    directions = rng.normal(size=(N_SAMPLES, 3))
    basis = path_basis(directions, first_singular=rng.normal(size=3))
    for k in range(N_SAMPLES):
        np.testing.assert_allclose(basis[k] @ basis[k].T, np.eye(3), atol=ORTHO_TOL)
        assert np.linalg.det(basis[k]) == pytest.approx(1.0, abs=ORTHO_TOL)
        np.testing.assert_allclose(basis[k][0], directions[k] / np.linalg.norm(directions[k]), atol=ORTHO_TOL)


def test_components_reconstruct_the_error(rng: np.random.Generator) -> None:
    directions = rng.normal(size=(N_SAMPLES, 3))
    errors = rng.normal(size=(N_SAMPLES, 3))
    decomposition = decompose_errors(errors, directions)
    rebuilt = np.einsum("kij,ki->kj", decomposition.basis, decomposition.components)
    np.testing.assert_allclose(rebuilt, errors, atol=RECON_TOL)
    np.testing.assert_allclose(
        np.linalg.norm(decomposition.components, axis=1), np.linalg.norm(errors, axis=1), atol=RECON_TOL
    )


def test_default_first_singular_lies_in_the_vertical_plane_of_the_motion() -> None:
    direction = np.array([0.0, 0.5, -1.0])
    basis = path_basis(np.tile(direction, (3, 1)))[0]
    # Independent truth: the unit vector ⊥ d in the plane span(d, z) with a positive z part.
    expected = np.array([0.0, 1.0, 0.5]) / np.linalg.norm([0.0, 1.0, 0.5])
    np.testing.assert_allclose(basis[1], expected, atol=ORTHO_TOL)
    np.testing.assert_allclose(np.abs(basis[2]), [1.0, 0.0, 0.0], atol=ORTHO_TOL)


def test_reference_parallel_to_the_path_falls_back_to_x() -> None:
    basis = path_basis([[0.0, 0.0, 2.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(basis[0][1], [1.0, 0.0, 0.0], atol=ORTHO_TOL)


def test_zero_direction_takes_the_previous_one() -> None:
    basis = path_basis([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    np.testing.assert_allclose(basis[1], basis[0])


def test_forward_differences_repeat_the_last() -> None:
    samples = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 2.0, 0.0]])
    np.testing.assert_allclose(directions_from_samples(samples), [[1, 0, 0], [0, 2, 0], [0, 2, 0]])


def test_paper_run_has_no_error_out_of_the_plane_and_keeps_the_norm() -> None:
    result = run_scenario("paper", method="ee", alpha=5.0)
    decomposition = decompose(result)
    # The path lies in x = 0 and joint 1 never moves by symmetry: the x error is exactly 0.
    assert np.all(result.error[:, 0] == 0.0)
    assert decomposition.maxima[2] == 0.0
    np.testing.assert_allclose(
        np.linalg.norm(decomposition.components, axis=1), np.linalg.norm(result.error, axis=1), atol=RECON_TOL
    )
    assert decomposition.as_dict()["log10_sin2"] == -np.inf


def test_the_choice_of_first_singular_only_rotates_the_singular_plane() -> None:
    result = run_scenario("paper", method="it", alpha=5.0)
    default = decompose(result)
    tilted = decompose(result, first_singular=(1.0, 1.0, 1.0))
    np.testing.assert_allclose(tilted.components[:, 0], default.components[:, 0], atol=RECON_TOL)
    np.testing.assert_allclose(
        np.hypot(tilted.components[:, 1], tilted.components[:, 2]), np.abs(default.components[:, 1]), atol=RECON_TOL
    )


def test_bad_input_is_rejected_with_a_message() -> None:
    with pytest.raises(InvalidArgument, match="never moves"):
        path_basis(np.zeros((3, 3)))
    with pytest.raises(InvalidArgument, match="non-zero"):
        path_basis(np.ones((3, 3)), first_singular=(0.0, 0.0, 0.0))
    with pytest.raises(InvalidArgument, match="same number of rows"):
        decompose_errors(np.zeros((2, 3)), np.ones((3, 3)))
    with pytest.raises(InvalidArgument, match="shape"):
        decompose_errors(np.zeros((2, 2)), np.ones((2, 2)))
