"""The structured LU of RODAS's iteration matrix (rled.sim.elimination), independently
of rled's model: against numpy's LAPACK solve, on patterns drawn at random, and the
Markowitz order and the growth test on matrices whose answer is derived by hand."""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np
import pytest

from rled.sim import elimination


def _compiled(matrix: np.ndarray) -> tuple[Callable[..., bool], Callable[..., None]]:
    """factor and solve written for the structure of ``matrix``, compiled."""
    nonzeros = list(zip(*np.nonzero(matrix), strict=True))
    plan = elimination.elimination_plan(nonzeros, matrix.shape[0])
    text = "\n".join(elimination.factor_source(plan, nonzeros) + elimination.solve_source(plan))
    space: dict[str, object] = {"math": math}
    exec(text, space)  # the generated code under test
    compile = numba.njit(error_model="numpy")  # as the kernels are (1/0 = inf, no raise)
    return compile(space["factor"]), compile(space["solve"])  # type: ignore[return-value]


def _factored(matrix: np.ndarray) -> tuple[bool, np.ndarray, np.ndarray, Callable[..., None]]:
    """Whether ``matrix`` is factored on its plan, the factors, 1/u_kk, and the solve."""
    factor, solve = _compiled(matrix)
    a, rec = matrix.ravel().copy(), np.empty(matrix.shape[0])
    return bool(factor(a, rec)), a, rec, solve


@pytest.mark.parametrize("seed", range(4))  # each structure compiles in 2-4 s
def test_solves_agree_with_lapack_on_random_structures(seed: int) -> None:
    """A random structure (w from 3 to 14, about a third of the entries), values that need
    no pivoting (rows dominated by the diagonal): the factors are kept, and the solution
    of three right-hand sides is numpy's to rounding."""
    rng = np.random.default_rng(seed)
    w = int(rng.integers(3, 15))
    matrix = rng.normal(size=(w, w)) * (rng.random((w, w)) < 0.35)
    np.fill_diagonal(matrix, np.abs(matrix).sum(axis=1) + rng.uniform(0.5, 2.0, w))
    factor, solve = _compiled(matrix)
    a, rec = matrix.ravel().copy(), np.empty(w)
    assert factor(a, rec)
    for _ in range(3):
        b = rng.normal(size=w)
        x = b.copy()
        solve(a, rec, x)
        np.testing.assert_allclose(x, np.linalg.solve(matrix, b), rtol=1e-12, atol=1e-14)


def test_an_arrow_is_ordered_leaves_first_with_no_fill() -> None:
    """A hub coupled to every other node (row and column 0 full) and a diagonal: each
    leaf has (r − 1)(c − 1) = 1 and the hub (w − 1)², so the leaves go first, each
    updating only the hub's entry (2 multiply-adds: its multiplier and the hub), until
    the hub and the last leaf are left, tied at 1, and the hub (the lower index) goes
    first.  Natural order (hub first) would fill the whole matrix."""
    w = 7
    pattern = [(0, j) for j in range(1, w)] + [(i, 0) for i in range(1, w)]
    plan = elimination.elimination_plan(pattern, w)
    assert list(plan.order) == [*range(1, w - 1), 0, w - 1]
    assert plan.updates == 2 * (w - 1)


@pytest.mark.parametrize(
    "matrix",
    [np.array([[1e-12, 1.0], [1.0, 1.0]]), np.array([[0.0, 1.0], [1.0, 0.0]]),
     np.array([[np.nan, 1.0], [1.0, 2.0]])],
    ids=["small pivot", "zero pivot", "not finite"],
)  # fmt: skip
def test_factors_that_would_grow_are_refused(matrix: np.ndarray) -> None:
    """The first pivot is the (0, 0) entry (both have (r − 1)(c − 1) = 1; ties go to the
    lowest index).  At 1e-12 the factors' ‖ |L| |U| ‖∞ is about 1e12 ‖A‖∞, at 0 there
    is no pivot, at NaN no number: each is refused, and the dense LU with partial
    pivoting (its fallback) solves the first two as LAPACK does."""
    ok, *_ = _factored(matrix)
    assert not ok
    if np.isfinite(matrix).all():
        a, piv, b = matrix.copy(), np.empty(2, dtype=np.int64), np.array([1.0, 2.0])
        assert elimination.dense_factor(a, piv)
        x = b.copy()
        elimination.dense_solve(a, piv, x)
        np.testing.assert_allclose(x, np.linalg.solve(matrix, b), rtol=1e-14)


def test_growth_within_the_bound_is_kept() -> None:
    """A pivot 1/4 of the entry below it (multiplier 4) whose row is short: the factors'
    row sums stay within GROWTH ‖A‖∞, so they are kept, and the solve is exact for
    this 2 × 2 (entries and solution exact in binary)."""
    matrix = np.array([[1.0, 0.5], [4.0, 8.0]])  # L = [[1, 0], [4, 1]], U = [[1, .5], [0, 6]]
    ok, a, rec, solve = _factored(matrix)
    assert ok
    np.testing.assert_array_equal(a, [1.0, 0.5, 4.0, 6.0])
    x = np.array([2.0, 20.0])
    solve(a, rec, x)
    np.testing.assert_allclose(x, np.linalg.solve(matrix, [2.0, 20.0]), rtol=1e-15)
