"""Dependent columns named by a stated order, not by rounding (the fresh-machine issue):
regressors whose dependencies are known in closed form, with their columns permuted."""

from __future__ import annotations

import numpy as np
import pytest

from rled.core.dependence import dependence
from rled.core.errors import ParameterError

#: A gear ratio N: the rotor column is N² times the link-inertia column (N² q̈ and q̈).
N = 15.0


def regressor(rng: np.random.Generator, rows: int = 400) -> tuple[np.ndarray, list[str]]:
    """Columns x, y, 3x − 0.5y, z, N² x, 0, v: rank 4, and the relations in closed form."""
    x, y, z, v = rng.normal(size=(4, rows))
    A = np.column_stack([x, y, 3.0 * x - 0.5 * y, z, N**2 * x, np.zeros(rows), v])
    return A, ["x", "y", "w", "z", "rotor", "zero", "v"]


def test_the_combinations_are_the_closed_form_ones(rng: np.random.Generator) -> None:
    A, names = regressor(rng)
    dep = dependence(A)
    assert dep.kept.tolist() == [0, 1, 3, 6] and dep.dropped.tolist() == [2, 4, 5]
    # A θ = x (θx + 3θw + N²θr) + y (θy − 0.5θw) + z θz + v θv
    expected = np.zeros((4, 7))
    expected[0, [0, 2, 4]] = [1.0, 3.0, N**2]
    expected[1, [1, 2]] = [1.0, -0.5]
    expected[2, 3] = expected[3, 6] = 1.0
    np.testing.assert_allclose(dep.transfer, expected, rtol=1e-12, atol=1e-12)
    assert [dep.combination(k, names) for k in range(4)] == [
        "x + 3*w + 225*rotor",
        "y - 0.5*w",
        "z",
        "v",
    ]
    assert [dep.absorbs(k) for k in range(4)] == [True, True, False, False]
    np.testing.assert_allclose(A[:, dep.kept] @ dep.transfer, A, atol=1e-12)


@pytest.mark.parametrize("seed", range(5))
def test_a_permutation_of_the_columns_gives_the_same_report(seed: int) -> None:
    """The same columns in another arrangement, ranked by the same names, give the same
    combinations (what the rounding of a pivoted QR could not promise)."""
    rng = np.random.default_rng(seed)
    A, names = regressor(rng)
    reference = dependence(A)
    want = sorted(reference.combination(k, names) for k in range(reference.rank))
    perm = rng.permutation(A.shape[1])
    shuffled = [names[c] for c in perm]
    # the ranking follows the names, wherever their columns now stand
    order = [shuffled.index(name) for name in names]
    dep = dependence(A[:, perm], order=order)
    assert sorted(dep.combination(k, shuffled) for k in range(dep.rank)) == want


def test_the_order_decides_which_of_two_collinear_columns_is_kept(
    rng: np.random.Generator,
) -> None:
    """Ranked first, the rotor column is kept and absorbs x at 1/N²: the same subspace."""
    A, _ = regressor(rng)
    dep = dependence(A, order=[4, 0, 1, 2, 3, 5, 6])
    assert 4 in dep.kept and 0 in dep.dropped
    k = int(np.searchsorted(dep.kept, 4))
    assert dep.transfer[k, 0] == pytest.approx(1.0 / N**2, rel=1e-12)


def test_noise_below_the_tolerance_does_not_split_a_dependency(
    rng: np.random.Generator,
) -> None:
    A, names = regressor(rng)
    A[:, 4] += 1e-12 * rng.normal(size=A.shape[0])
    assert "x + 3*w + 225*rotor" in {dependence(A).combination(k, names) for k in range(4)}


def test_bad_input_is_refused() -> None:
    with pytest.raises(ParameterError, match="permutation of the 2 columns"):
        dependence(np.eye(2), order=[0, 0])
    with pytest.raises(ParameterError, match="non-finite"):
        dependence(np.array([[1.0, np.nan]]))
