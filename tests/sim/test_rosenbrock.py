"""The RODAS integrator on standard problems, independently of rled's model.

References: scipy's Radau at tight tolerance, and closed-form solutions.  The problems
run on the integrator every loop runs on, the shared ``loop`` entry (:mod:`rled.sim.
entries`), as C callbacks of its one signature, as a loop's kernels reach it; the
fixed-step order test, which no entry offers, on one integrator bound to its problem
(:func:`rled.sim.rosenbrock.make_integrator`).  Each bound integrator is a cold compile
of RODAS, about 30 s, so the suite binds one.
"""

from __future__ import annotations

import functools

import numba
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from rled.sim import rosenbrock as ros
from rled.sim.entries import FACTOR, KERNEL, RECORD_ROWS, SOLVE
from rled.sim.generated import linear_module, shared_module


@numba.njit
def _no_observer(t0, h, cont, args, record):  # type: ignore[no-untyped-def]
    record[0] += 1.0


@numba.njit
def _linear(y, args, out):  # type: ignore[no-untyped-def]
    a = args
    for i in range(y.shape[0]):
        s = 0.0
        for j in range(y.shape[0]):
            s += a[i, j] * y[j]
        out[i] = s


@numba.njit
def _solve_linear(a, y0, times, rtol, atol, h0, fixed):  # type: ignore[no-untyped-def]
    out = np.empty((times.size, y0.size))
    record, stats = np.zeros(1), np.zeros(ros.COUNTS, dtype=np.int64)
    status, _ = _LINEAR(a, y0, times, rtol, atol, h0, fixed,
                              1e9, 1e300, out, record, stats)  # fmt: skip
    return out, status, stats, record


_LINEAR = ros.make_integrator(_linear, _no_observer)


@numba.njit
def _view(pointer, size):  # type: ignore[no-untyped-def]
    return numba.carray(pointer, (size,))


@numba.cfunc(KERNEL)
def _robertson(y, p, ints, work, mass, out, w, n_p, n_i, n_w):  # type: ignore[no-untyped-def]
    x, f = _view(y, w), _view(out, w)
    f[0] = -0.04 * x[0] + 1e4 * x[1] * x[2]
    f[2] = 3e7 * x[1] * x[1]
    f[1] = -f[0] - f[2]


@numba.cfunc(KERNEL)
def _van_der_pol(y, p, ints, work, mass, out, w, n_p, n_i, n_w):  # type: ignore[no-untyped-def]
    x, f, mu = _view(y, w), _view(out, w), p[0]
    f[0] = x[1]
    f[1] = mu * (1.0 - x[0] * x[0]) * x[1] - x[0]


@numba.cfunc(KERNEL)
def _van_der_pol_jacobian(y, p, ints, work, mass, out, w, n_p, n_i, n_w):  # type: ignore[no-untyped-def]
    x, jac, mu = _view(y, w), _view(out, w * w), p[0]  # (w, w), row-major
    jac[0], jac[1] = 0.0, 1.0
    jac[2] = -2.0 * mu * x[0] * x[1] - 1.0
    jac[3] = mu * (1.0 - x[0] * x[0])


@numba.cfunc(KERNEL)
def _square(y, p, ints, work, mass, out, w, n_p, n_i, n_w):  # type: ignore[no-untyped-def]
    out[0] = y[0] * y[0]


@numba.cfunc(KERNEL)
def _nothing(y, p, ints, work, mass, out, w, n_p, n_i, n_w):  # type: ignore[no-untyped-def]
    """The ``voltage`` of a problem with none (the peak observer reads it), and the
    ``jac`` of one that RODAS differences (never called)."""
    out[0] = 0.0


#: A structure row with n = 1 and nothing else, for the entry's scratch.
_INTS = np.array([1, 0, 0, 0, 0, 0, 0, 0], dtype=np.int64)


def _solve(rhs, jac, exact, p, y0, times, rtol, atol, budget=1e9, limit=1e300,  # type: ignore[no-untyped-def]
           linear=None):  # fmt: skip
    """``rhs`` (and ``jac`` where ``exact``; ``linear`` the factor and solve of W, else
    the LU module that declines, so the dense LU serves) from y0 over ``times`` on the
    shared loop entry: its states, status, counts and the time reached."""
    linear = linear_module().callbacks() if linear is None else linear
    out = np.empty((times.size, y0.size))
    record, stats = np.zeros(RECORD_ROWS), np.zeros(ros.COUNTS, dtype=np.int64)
    status, t = shared_module().loop(
        np.asarray(p, dtype=float), _INTS, y0.copy(), times, rtol, atol, 1e-6, budget, limit,
        out, record, stats, rhs, jac, _nothing, exact, *linear,
    )  # fmt: skip
    return out, status, stats, t


def _solve_robertson(y0, times, rtol, atol):  # type: ignore[no-untyped-def]
    out, status, stats, _ = _solve(_robertson, _nothing, False, [0.0], y0, times, rtol, atol)
    return out, status, stats


def _solve_vdp(mu, y0, times, rtol, atol, budget):  # type: ignore[no-untyped-def]
    return _solve(_van_der_pol, _nothing, False, [mu], y0, times, rtol, atol, budget)


def _solve_vdp_exact(mu, y0, times, rtol, atol):  # type: ignore[no-untyped-def]
    out, status, stats, _ = _solve(_van_der_pol, _van_der_pol_jacobian, True, [mu], y0, times,
                                   rtol, atol)  # fmt: skip
    return out, status, stats


def _solve_blow_up(times, limit):  # type: ignore[no-untyped-def]
    out, status, _, t = _solve(_square, _nothing, False, [0.0], np.ones(1), times, 1e-8, 1e-8,
                               limit=limit)  # fmt: skip
    return out, status, t


def _stiff_linear() -> np.ndarray:
    """A non-normal stiff matrix with eigenvalues −1, −10, −1e3, −1e5 (and coupling)."""
    rng = np.random.default_rng(3)
    v = rng.normal(size=(4, 4)) + 4 * np.eye(4)
    return np.asarray(v @ np.diag([-1.0, -10.0, -1e3, -1e5]) @ np.linalg.inv(v))


def test_order_four_on_a_linear_problem() -> None:
    """Fixed steps h, h/2, h/4: the global error falls as h⁴ (log2 ratio ≈ 4)."""
    a = np.array([[0.0, 1.0], [-4.0, -0.4]])
    y0 = np.array([1.0, 0.0])
    exact = expm(a * 2.0) @ y0
    errors = []
    for steps in (20, 40, 80, 160):
        out, status, _, _ = _solve_linear(a, y0, np.array([0.0, 2.0]), 1.0, 1.0, 2.0 / steps,
                                          True)  # fmt: skip
        assert status == 0
        errors.append(np.abs(out[-1] - exact).max())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.7) and np.all(orders < 4.5), orders


def test_stiff_linear_system_against_its_exponential() -> None:
    """y' = A y with eigenvalues down to −1e5: every output within 10 tolerances of
    expm(A t) y₀, in a few hundred steps (an explicit method would need ~1e5)."""
    a = _stiff_linear()
    y0 = np.array([1.0, -2.0, 0.5, 3.0])
    times = np.linspace(0.0, 5.0, 51)
    out, status, stats, record = _solve_linear(a, y0, times, 1e-8, 1e-10, 1e-6, False)
    assert status == 0
    exact = np.array([expm(a * t) @ y0 for t in times])
    assert np.abs(out - exact).max() < 1e-6
    assert stats[ros.NACCEPT] < 2000
    assert record[0] == stats[ros.NACCEPT] + 1  # the observer saw the start and every step


def test_robertson_against_radau() -> None:
    """Robertson's chemical kinetics to t = 1e5 (Hairer-Wanner II, Section IV.1)."""
    y0 = np.array([1.0, 0.0, 0.0])
    times = np.array([0.0, 0.4, 4.0, 40.0, 400.0, 4e3, 4e4, 1e5])
    out, status, _ = _solve_robertson(y0, times, 1e-8, 1e-14)
    assert status == 0
    ref = solve_ivp(
        lambda t, y: [-0.04 * y[0] + 1e4 * y[1] * y[2],
                      0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] ** 2, 3e7 * y[1] ** 2],
        (0.0, 1e5), y0, method="Radau", t_eval=times, rtol=1e-12, atol=1e-16,
    )  # fmt: skip
    assert np.allclose(out, ref.y.T, rtol=1e-5, atol=1e-12)
    assert np.allclose(out.sum(axis=1), 1.0, atol=1e-9)  # mass is conserved


VDP_START, VDP_TIMES = np.array([2.0, 0.0]), np.linspace(0.0, 3000.0, 31)


@functools.cache
def _van_der_pol_radau() -> np.ndarray:
    """y of Van der Pol (μ = 1000) at VDP_TIMES by scipy's Radau at rtol 1e-11 (about
    15 s, so once)."""
    ref = solve_ivp(
        lambda t, y: [y[1], 1000.0 * (1 - y[0] ** 2) * y[1] - y[0]], (0.0, 3000.0),
        VDP_START, method="Radau", t_eval=VDP_TIMES, rtol=1e-11, atol=1e-11,
    )  # fmt: skip
    return np.asarray(ref.y[0])


def test_van_der_pol_stiff_against_radau() -> None:
    """Van der Pol, y'' − μ(1 − y²)y' + y = 0, μ = 1000, over about two relaxation
    periods ((3 − 2 ln 2) μ ≈ 1614 each)."""
    out, status, _, _ = _solve_vdp(1000.0, VDP_START, VDP_TIMES, 1e-8, 1e-8, 1e9)
    assert status == 0
    assert np.abs(out[:, 0] - _van_der_pol_radau()).max() < 1e-5


def test_an_exact_jacobian_replaces_the_differences() -> None:
    """With the Jacobian given (derived by hand here), the same Van der Pol run agrees with
    Radau, and f is evaluated once per Jacobian (at y₀) and five times per set of stages:
    no differences."""
    out, status, stats = _solve_vdp_exact(1000.0, VDP_START, VDP_TIMES, 1e-8, 1e-8)
    assert status == 0
    assert np.abs(out[:, 0] - _van_der_pol_radau()).max() < 1e-5
    assert stats[ros.NFEV] == stats[ros.NJEV] + 5 * stats[ros.NLU]


def test_the_jacobian_is_chosen_at_run_time_where_asked() -> None:
    """The same callbacks, the exact Jacobian among them: with ``exact`` true RODAS
    calls it (f once per Jacobian and five times per set of stages), with it false
    RODAS differences f (w more evaluations per Jacobian) and never calls it; both agree
    with Radau."""
    runs = {}
    for exact in (True, False):
        out, status, stats, _ = _solve(_van_der_pol, _van_der_pol_jacobian, exact, [1000.0],
                                       VDP_START, VDP_TIMES, 1e-8, 1e-8)  # fmt: skip
        assert status == 0
        assert np.abs(out[:, 0] - _van_der_pol_radau()).max() < 1e-5
        runs[exact] = stats
    w = VDP_START.size
    assert runs[True][ros.NFEV] == runs[True][ros.NJEV] + 5 * runs[True][ros.NLU]
    assert runs[False][ros.NFEV] == (1 + w) * runs[False][ros.NJEV] + 5 * runs[False][ros.NLU]


def test_dense_output_between_steps() -> None:
    """Outputs far denser than the steps are the interpolant's, accurate to order 3."""
    a = np.array([[-1.0, 0.0], [0.0, -0.1]])
    y0 = np.array([1.0, 1.0])
    times = np.linspace(0.0, 10.0, 1001)
    out, status, stats, _ = _solve_linear(a, y0, times, 1e-7, 1e-10, 1e-6, False)
    assert status == 0 and stats[ros.NACCEPT] < 200  # 5 outputs per step or more
    exact = np.exp(np.outer(times, [-1.0, -0.1]))
    assert np.abs(out - exact).max() < 1e-6  # within 10 tolerances


def test_budget_is_reported() -> None:
    out, status, _, t = _solve_vdp(1000.0, np.array([2.0, 0.0]), np.array([0.0, 3000.0]),
                                       1e-8, 1e-8, 500.0)  # fmt: skip
    assert status == ros.BUDGET and 0.0 < t < 3000.0
    # the last row holds the state reached at t, the stop time (scipy's Radau to t)
    ref = solve_ivp(
        lambda _, y: [y[1], 1000.0 * (1 - y[0] ** 2) * y[1] - y[0]], (0.0, t),
        [2.0, 0.0], method="Radau", rtol=1e-11, atol=1e-11,
    )  # fmt: skip
    np.testing.assert_allclose(out[-1], ref.y[:, -1], rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize(("limit", "expected"), [(1e300, ros.STEP_UNDERFLOW), (1e6, ros.DIVERGED)])
def test_finite_time_blow_up_is_reported(limit: float, expected: int) -> None:
    """y' = y², y(0) = 1 blows up at t = 1: the steps shrink to nothing there, or the
    state passes the divergence limit first; either way the run stops at t ≈ 1."""
    out, status, t = _solve_blow_up(np.array([0.0, 2.0]), limit)
    assert status == expected
    assert t == pytest.approx(1.0, abs=1e-5)
    if expected == ros.DIVERGED:  # the state reported is the one beyond the limit
        assert limit < out[-1, 0] == pytest.approx(1.0 / (1.0 - t), rel=1e-3)


@numba.cfunc(KERNEL)
def _matrix(y, p, ints, work, mass, out, w, n_p, n_i, n_w):  # type: ignore[no-untyped-def]
    """f(y) = A y, A row-major in the parameter row."""
    for i in range(w):
        s = 0.0
        for j in range(w):
            s += p[i * w + j] * y[j]
        out[i] = s


@numba.cfunc(KERNEL)
def _matrix_jacobian(y, p, ints, work, mass, out, w, n_p, n_i, n_w):  # type: ignore[no-untyped-def]
    for k in range(w * w):
        out[k] = p[k]


def _chain() -> np.ndarray:
    """A stiff chain: node k couples to k ± 1, rates from −1 to −1e4, and a far coupling
    (0 ↔ 5) that fills in."""
    w = 6
    a = np.diag(-np.logspace(0, 4, w)) + np.diag(np.full(w - 1, 3.0), 1)
    a += np.diag(np.full(w - 1, -2.0), -1)
    a[0, 5], a[5, 0] = 1.0, -1.5
    return a


def test_a_structured_lu_gives_the_dense_run() -> None:
    """RODAS with the structured LU written for the Jacobian's structure
    (rled.sim.elimination) on y' = A y: every W factored by it, and the run the dense
    LU's to rounding and within 10 tolerances of expm(A t) y₀."""
    from rled.sim import elimination

    a = _chain()
    nonzeros = list(zip(*np.nonzero(a), strict=True))
    plan = elimination.elimination_plan(nonzeros, a.shape[0])
    text = "\n".join(elimination.factor_source(plan, nonzeros) + elimination.solve_source(plan))
    space: dict[str, object] = {"math": __import__("math")}
    exec(text, space)  # the generated code under test
    linear = (numba.cfunc(FACTOR)(space["factor"]), numba.cfunc(SOLVE)(space["solve"]))
    y0 = np.linspace(1.0, -1.0, a.shape[0])
    times = np.linspace(0.0, 3.0, 31)
    runs = {}
    for name, pair in (("structured", linear), ("dense", None)):
        out, status, stats, _ = _solve(_matrix, _matrix_jacobian, True, a.ravel(), y0, times,
                                       1e-8, 1e-10, linear=pair)  # fmt: skip
        assert status == 0
        runs[name] = (out, stats)
    (out, stats), (dense, dense_stats) = runs["structured"], runs["dense"]
    assert stats[ros.NSTRUCTURED] == stats[ros.NLU] > 0 and dense_stats[ros.NSTRUCTURED] == 0
    np.testing.assert_allclose(out, dense, rtol=1e-9, atol=1e-12)
    exact = np.array([expm(a * t) @ y0 for t in times])
    assert np.abs(out - exact).max() < 1e-7
