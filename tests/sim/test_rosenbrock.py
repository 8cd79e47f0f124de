"""The Rosenbrock integrator on standard problems, with each of its methods (RODAS5P and
RODAS, :mod:`rled.sim.tableaus`), independently of rled's model.

References: scipy's Radau (and DOP853) at tight tolerance, and closed-form solutions.
The problems run on the integrator every loop runs on, the shared ``loop`` entry
(:mod:`rled.sim.entries`), as C callbacks of its one signature, as a loop's kernels
reach it; the fixed-step order tests, which no entry offers, on one integrator bound to
its problem (:func:`rled.sim.rosenbrock.make_integrator`).  Each bound integrator is a
cold compile, about 30 s, so the suite binds one, for y' = A y + B y∘y.
"""

from __future__ import annotations

import functools
import math
from fractions import Fraction

import numba
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from rled.sim import rosenbrock as ros
from rled.sim.entries import FACTOR, KERNEL, RECORD_ROWS, SOLVE
from rled.sim.generated import linear_module, shared_module
from rled.sim.tableaus import RODAS5P, TABLEAUS, Tableau

#: Every method, each test run with each.
METHODS = pytest.mark.parametrize("method", list(TABLEAUS.values()), ids=list(TABLEAUS))


@numba.njit
def _no_observer(t0, h, cont, args, record):  # type: ignore[no-untyped-def]
    record[0] += 1.0


@numba.njit
def _quadratic(y, args, out):  # type: ignore[no-untyped-def]
    """f(y) = A y + B (y∘y), args = (A, B)."""
    a, b = args
    for i in range(y.shape[0]):
        s = 0.0
        for j in range(y.shape[0]):
            s += a[i, j] * y[j] + b[i, j] * y[j] * y[j]
        out[i] = s


@numba.njit
def _quadratic_jacobian(y, args, out):  # type: ignore[no-untyped-def]
    """∂f/∂y = A + 2 B diag(y): Rosenbrock methods keep their order only on the exact
    Jacobian (forward differences, 1e-8 off, floor the error near 1e-10)."""
    a, b = args
    for i in range(y.shape[0]):
        for j in range(y.shape[0]):
            out[i, j] = a[i, j] + 2.0 * b[i, j] * y[j]


@numba.njit
def _solve_quadratic(a, b, tab, y0, times, rtol, atol, h0, fixed):  # type: ignore[no-untyped-def]
    out = np.empty((times.size, y0.size))
    record, stats = np.zeros(1), np.zeros(ros.COUNTS, dtype=np.int64)
    status, _ = _QUADRATIC((a, b), tab, y0, times, rtol, atol, h0, fixed,
                           1e9, 1e300, out, record, stats)  # fmt: skip
    return out, status, stats, record


def _solve_linear(a, method, y0, times, rtol, atol, h0, fixed):  # type: ignore[no-untyped-def]
    """y' = A y by ``method``: states, status, counts and the observer's record."""
    return _solve_quadratic(a, np.zeros_like(a), method.constants, y0, times, rtol, atol,
                            h0, fixed)  # fmt: skip


_QUADRATIC = ros.make_integrator(_quadratic, _no_observer, _quadratic_jacobian)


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
def _saturated(y, p, ints, work, mass, out, w, n_p, n_i, n_w):  # type: ignore[no-untyped-def]
    """y₀' = −e/(1 + |e|), e = y₀ − 1 (smooth: C¹ at e = 0), and y₁' = −y₁."""
    x, f = _view(y, w), _view(out, w)
    e = x[0] - 1.0
    f[0] = -e / (1.0 + math.sqrt(e * e))
    f[1] = -x[1]


@numba.cfunc(KERNEL)
def _saturated_jacobian(y, p, ints, work, mass, out, w, n_p, n_i, n_w):  # type: ignore[no-untyped-def]
    """Its Jacobian by the chain rule through √(e²), as a trace derives it: 0·∞ = NaN
    at e = 0 exactly, where the true derivative is −1."""
    x, jac = _view(y, w), _view(out, w * w)
    e = x[0] - 1.0
    r = math.sqrt(e * e)
    dr = e / r if r > 0.0 else e * math.inf  # d√(e²)/de, 0·∞ at e = 0
    jac[0] = -1.0 / (1.0 + r) + e / (1.0 + r) ** 2 * dr
    jac[1], jac[2], jac[3] = 0.0, 0.0, -1.0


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


def _solve(rhs, jac, exact, p, y0, times, rtol, atol, method=RODAS5P, budget=1e9,  # type: ignore[no-untyped-def]
           limit=1e300, linear=None):  # fmt: skip
    """``rhs`` (and ``jac`` where ``exact``; ``linear`` the factor and solve of W, else
    the LU module that declines, so the dense LU serves) from y0 over ``times`` by
    ``method`` on the shared loop entry: its states, status, counts and the time
    reached."""
    linear = linear_module().callbacks() if linear is None else linear
    out = np.empty((times.size, y0.size))
    record, stats = np.zeros(RECORD_ROWS), np.zeros(ros.COUNTS, dtype=np.int64)
    status, t = shared_module().loop(
        np.asarray(p, dtype=float), _INTS, y0.copy(), times, method.constants, rtol, atol,
        1e-6, budget, limit, out, record, stats, rhs, jac, _nothing, exact, *linear,
    )  # fmt: skip
    return out, status, stats, t


def _solve_robertson(method, y0, times, rtol, atol):  # type: ignore[no-untyped-def]
    out, status, stats, _ = _solve(_robertson, _nothing, False, [0.0], y0, times, rtol, atol,
                                   method)  # fmt: skip
    return out, status, stats


def _solve_vdp(method, mu, y0, times, rtol, atol, budget):  # type: ignore[no-untyped-def]
    return _solve(_van_der_pol, _nothing, False, [mu], y0, times, rtol, atol, method, budget)


def _solve_vdp_exact(method, mu, y0, times, rtol, atol):  # type: ignore[no-untyped-def]
    out, status, stats, _ = _solve(_van_der_pol, _van_der_pol_jacobian, True, [mu], y0, times,
                                   rtol, atol, method)  # fmt: skip
    return out, status, stats


def _solve_blow_up(method, times, limit):  # type: ignore[no-untyped-def]
    out, status, _, t = _solve(_square, _nothing, False, [0.0], np.ones(1), times, 1e-8, 1e-8,
                               method, limit=limit)  # fmt: skip
    return out, status, t


def _stiff_linear() -> np.ndarray:
    """A non-normal stiff matrix with eigenvalues −1, −10, −1e3, −1e5 (and coupling)."""
    rng = np.random.default_rng(3)
    v = rng.normal(size=(4, 4)) + 4 * np.eye(4)
    return np.asarray(v @ np.diag([-1.0, -10.0, -1e3, -1e5]) @ np.linalg.inv(v))


def _observed_orders(
    method: Tableau, a: np.ndarray, b: np.ndarray, y0: np.ndarray, exact: np.ndarray,
    end: float, counts: tuple[int, ...],
) -> np.ndarray:  # fmt: skip
    """log2 of the ratios of the global errors at ``end`` with fixed steps end/count."""
    errors = []
    for steps in counts:
        out, status, _, _ = _solve_quadratic(a, b, method.constants, y0, np.array([0.0, end]),
                                             1.0, 1.0, end / steps, True)  # fmt: skip
        assert status == 0
        errors.append(np.abs(out[-1] - exact).max())
    return np.asarray(np.log2(np.array(errors[:-1]) / np.array(errors[1:])))


def _stability(method: Tableau, z: complex | Fraction) -> complex | Fraction:
    """R(z), one step of the method's stages (module docstring of rled.sim.rosenbrock)
    on y' = λy, y₀ = 1, z = hλ, h = 1, worked out here from its coefficients alone; in
    exact rational arithmetic on the coefficients' binary values for a Fraction z."""
    exact = isinstance(z, Fraction)
    num = Fraction if exact else float
    k: list[complex | Fraction] = []
    arg: complex | Fraction = num(1)
    for i in range(method.stages):
        arg = num(1) + sum((num(method.a[i, j]) * k[j] for j in range(i)), num(0))
        rhs = z * arg + sum((num(method.c[i, j]) * k[j] for j in range(i)), num(0))
        k.append(rhs / (num(1) / num(method.gamma) - z))
    return arg + k[-1]


def _exp(z: Fraction, terms: int = 40) -> Fraction:
    """e^z by its Taylor series, exactly to far below the double precision."""
    total, term = Fraction(0), Fraction(1)
    for n in range(terms):
        total, term = total + term, term * z / (n + 1)
    return total


@METHODS
def test_the_coefficients_give_an_l_stable_method(method: Tableau) -> None:
    """From the coefficients, independently of the integrator: R(z) matches e^z to
    O(z^{p+1}) near 0 (halving z divides the error by at least 2^{p+1}: RODAS5P's
    matches to one order more), |R| ≤ 1 on the imaginary axis (A-stability) and
    R(z) → 0 as z → −∞ (L-stability)."""
    zs = [Fraction(1, 5), Fraction(1, 10), Fraction(1, 20)]
    errors = [abs(float(Fraction(_stability(method, z)) - _exp(z))) for z in zs]  # type: ignore[arg-type]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(rates > method.order + 0.8), rates
    axis = [abs(_stability(method, 1j * y)) for y in np.logspace(-3, 6, 200)]
    assert max(axis) <= 1.0 + 1e-12
    assert abs(_stability(method, -1e8)) < 1e-6


@METHODS
def test_order_on_a_linear_problem(method: Tableau) -> None:
    """Fixed steps h, h/2, h/4: the global error on y' = A y falls at least as h^p, p
    the method's order (log2 ratio ≥ p; RODAS 4; RODAS5P, whose stability function
    matches e^z to one order more than the method, about 6)."""
    a = np.array([[0.0, 1.0], [-4.0, -0.4]])
    y0 = np.array([1.0, 0.0])
    orders = _observed_orders(method, a, np.zeros_like(a), y0, expm(a * 2.0) @ y0, 2.0,
                              (8, 16, 32, 64))  # fmt: skip
    assert np.all(orders > method.order - 0.3) and np.all(orders < method.order + 1.5), orders


@METHODS
def test_order_on_a_nonlinear_problem(method: Tableau) -> None:
    """The global error on y' = B y∘y falls as h^p (log2 ratio ≈ p): a linear problem
    tests only the stability function's order conditions, this one the method's
    coupling conditions too.  Against DOP853 at rtol 1e-13."""
    b = np.array([[0.0, 0.6], [-0.4, 0.3]])
    y0 = np.array([0.8, -0.5])

    def f(t: float, y: np.ndarray) -> np.ndarray:
        return np.asarray(b @ (y * y))

    exact = solve_ivp(f, (0.0, 2.0), y0, method="DOP853", rtol=1e-13, atol=1e-15).y[:, -1]
    orders = _observed_orders(method, np.zeros_like(b), b, y0, exact, 2.0, (32, 64, 128))
    assert np.all(np.abs(orders - method.order) < 0.3), orders


@METHODS
def test_stiff_linear_system_against_its_exponential(method: Tableau) -> None:
    """y' = A y with eigenvalues down to −1e5: every output within 10 tolerances of
    expm(A t) y₀, in a few hundred steps (an explicit method would need ~1e5)."""
    a = _stiff_linear()
    y0 = np.array([1.0, -2.0, 0.5, 3.0])
    times = np.linspace(0.0, 5.0, 51)
    out, status, stats, record = _solve_linear(a, method, y0, times, 1e-8, 1e-10, 1e-6, False)
    assert status == 0
    exact = np.array([expm(a * t) @ y0 for t in times])
    assert np.abs(out - exact).max() < 1e-6
    assert stats[ros.NACCEPT] < 2000
    assert record[0] == stats[ros.NACCEPT] + 1  # the observer saw the start and every step


@METHODS
def test_robertson_against_radau(method: Tableau) -> None:
    """Robertson's chemical kinetics to t = 1e5 (Hairer-Wanner II, Section IV.1)."""
    y0 = np.array([1.0, 0.0, 0.0])
    times = np.array([0.0, 0.4, 4.0, 40.0, 400.0, 4e3, 4e4, 1e5])
    out, status, _ = _solve_robertson(method, y0, times, 1e-8, 1e-14)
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


@METHODS
def test_van_der_pol_stiff_against_radau(method: Tableau) -> None:
    """Van der Pol, y'' − μ(1 − y²)y' + y = 0, μ = 1000, over about two relaxation
    periods ((3 − 2 ln 2) μ ≈ 1614 each)."""
    out, status, _, _ = _solve_vdp(method, 1000.0, VDP_START, VDP_TIMES, 1e-8, 1e-8, 1e9)
    assert status == 0
    assert np.abs(out[:, 0] - _van_der_pol_radau()).max() < 1e-5


@METHODS
def test_an_exact_jacobian_replaces_the_differences(method: Tableau) -> None:
    """With the Jacobian given (derived by hand here), the same Van der Pol run agrees with
    Radau, and f is evaluated once per Jacobian (at y₀) and s − 1 times per set of s
    stages: no differences."""
    out, status, stats = _solve_vdp_exact(method, 1000.0, VDP_START, VDP_TIMES, 1e-8, 1e-8)
    assert status == 0
    assert np.abs(out[:, 0] - _van_der_pol_radau()).max() < 1e-5
    assert stats[ros.NFEV] == stats[ros.NJEV] + (method.stages - 1) * stats[ros.NLU]


def test_the_jacobian_is_chosen_at_run_time_where_asked() -> None:
    """The same callbacks, the exact Jacobian among them: with ``exact`` true RODAS5P
    calls it (f once per Jacobian and seven times per set of stages), with it false it
    differences f (w more evaluations per Jacobian) and never calls it; both agree with
    Radau."""
    runs = {}
    for exact in (True, False):
        out, status, stats, _ = _solve(_van_der_pol, _van_der_pol_jacobian, exact, [1000.0],
                                       VDP_START, VDP_TIMES, 1e-8, 1e-8)  # fmt: skip
        assert status == 0
        assert np.abs(out[:, 0] - _van_der_pol_radau()).max() < 1e-5
        runs[exact] = stats
    w = VDP_START.size
    assert runs[True][ros.NFEV] == runs[True][ros.NJEV] + 7 * runs[True][ros.NLU]
    assert runs[False][ros.NFEV] == (1 + w) * runs[False][ros.NJEV] + 7 * runs[False][ros.NLU]


@METHODS
def test_dense_output_between_steps(method: Tableau) -> None:
    """Outputs far denser than the steps are the interpolant's (of order 3 for RODAS, 4
    for RODAS5P), within 10 tolerances."""
    a = np.array([[-1.0, 0.0], [0.0, -0.1]])
    y0 = np.array([1.0, 1.0])
    times = np.linspace(0.0, 10.0, 1001)
    out, status, stats, _ = _solve_linear(a, method, y0, times, 1e-7, 1e-10, 1e-6, False)
    assert status == 0 and stats[ros.NACCEPT] < 200  # 5 outputs per step or more
    exact = np.exp(np.outer(times, [-1.0, -0.1]))
    assert np.abs(out - exact).max() < 1e-6  # within 10 tolerances


@METHODS
def test_budget_is_reported(method: Tableau) -> None:
    out, status, _, t = _solve_vdp(method, 1000.0, np.array([2.0, 0.0]),
                                   np.array([0.0, 3000.0]), 1e-8, 1e-8, 500.0)  # fmt: skip
    assert status == ros.BUDGET and 0.0 < t < 3000.0
    # the last row holds the state reached at t, the stop time (scipy's Radau to t)
    ref = solve_ivp(
        lambda _, y: [y[1], 1000.0 * (1 - y[0] ** 2) * y[1] - y[0]], (0.0, t),
        [2.0, 0.0], method="Radau", rtol=1e-11, atol=1e-11,
    )  # fmt: skip
    np.testing.assert_allclose(out[-1], ref.y[:, -1], rtol=1e-5, atol=1e-7)


@METHODS
def test_a_jacobian_that_is_not_finite_falls_back_to_differences(method: Tableau) -> None:
    """Started on e = 0, where the given Jacobian is NaN: every step takes forward
    differences instead (w more evaluations per Jacobian), y₀ stays at 1 and y₁ follows
    e^(−t); before, such a run stopped with a step-size underflow (the adaptive PD and
    backstepping at q = q_d to the last bit)."""
    times = np.linspace(0.0, 5.0, 11)
    out, status, stats, _ = _solve(_saturated, _saturated_jacobian, True, [0.0],
                                   np.array([1.0, 1.0]), times, 1e-8, 1e-10, method)  # fmt: skip
    assert status == 0
    np.testing.assert_array_equal(out[:, 0], 1.0)
    np.testing.assert_allclose(out[:, 1], np.exp(-times), rtol=1e-6)
    s = method.stages
    assert stats[ros.NFEV] == 3 * stats[ros.NJEV] + (s - 1) * stats[ros.NLU]  # 1 + w each


@METHODS
@pytest.mark.parametrize(("limit", "expected"), [(1e300, ros.STEP_UNDERFLOW), (1e6, ros.DIVERGED)])
def test_finite_time_blow_up_is_reported(method: Tableau, limit: float, expected: int) -> None:
    """y' = y², y(0) = 1 blows up at t = 1: the steps shrink to nothing there, or the
    state passes the divergence limit first; either way the run stops at t ≈ 1."""
    out, status, t = _solve_blow_up(method, np.array([0.0, 2.0]), limit)
    assert status == expected
    assert t == pytest.approx(1.0, abs=1e-5)
    if expected == ros.DIVERGED:  # the state reported is the one beyond the limit
        # a shift δ of the blow-up time changes y = 1/(1 − t) by y δ relative: 1e-2 at
        # y = 1e6 is a shift of 1e-8, the tolerance
        assert limit < out[-1, 0] == pytest.approx(1.0 / (1.0 - t), rel=1e-2)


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
    """RODAS5P with the structured LU written for the Jacobian's structure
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
