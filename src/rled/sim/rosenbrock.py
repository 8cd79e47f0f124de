"""Stiffly accurate Rosenbrock methods of the RODAS family, for numba-compiled callers.

The methods are :class:`rled.sim.tableaus.Tableau` records (RODAS5P, Steinebach 2023, the
default; RODAS, Hairer-Wanner 1996).  One compiled integrator serves both: each method's
stages are written out with its coefficients in them (:func:`stage_source`), and a run
picks its method by the constants it passes (:attr:`rled.sim.tableaus.Tableau.constants`).

For an autonomous system y' = f(y), one step of size h from y₀ of an s-stage method
solves, with W = I/(hγ) − J and J = ∂f/∂y(y₀),

    W k_i = f(y₀ + Σ_{j<i} a_ij k_j) + Σ_{j<i} (c_ij / h) k_j,      i = 1, …, s,

the solution is y₁ = y₀ + Σ_{j<s} a_sj k_j + k_s (both methods are stiffly accurate: the
last stage's argument is the embedded solution), and k_s is the local error estimate.
The error norm is the root mean square of k_s / (atol + rtol max(|y₀|, |y₁|)); the step
size follows Hairer-Wanner's controller with Gustafsson's predictive refinement (eq.
IV.8.21; 1/5 ≤ h_new/h ≤ 6, safety 0.9), with the exponent 1/(q + 1) of the embedded
order q, and after a rejection the step is not allowed to grow.  Dense output on
[t₀, t₀ + h], θ = (t − t₀)/h, with K_r = Σ_j h_rj k_j:

    y(θ) = (1 − θ) y₀ + θ (y₁ + (1 − θ)(K₁ + θ (K₂ + θ K₃)))

(RODAS has no K₃: its third row of h_rj is zero).

The Jacobian is the caller's ``jacobian`` where it gives one (derived from the same
definition as ``fun``: :mod:`rled.sim.generated`) and it is finite, else forward
differences of ``fun`` itself (RODAS's increment √(10⁻¹⁶ max(10⁻⁵, |y_k|))).
W is factored by the caller's structured LU where it gives one and accepts the
factorisation (:mod:`rled.sim.elimination`: a generated loop's, on its Jacobian's
structure), else by dense LU with partial pivoting.

Everything here is ``register_jitable``: :func:`make_integrator` binds a right-hand
side ``fun(y, args, out)`` and a step observer ``observe(t0, h, cont, args, record)``
into an integrator that a caller's compiled (and cached) entry point calls, with the
method's :attr:`rled.sim.tableaus.Tableau.constants` as an argument.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba.extending import register_jitable

from rled.core.validation import FloatArray
from rled.sim.elimination import dense_factor, dense_solve
from rled.sim.tableaus import TABLEAUS

#: Rows of the dense output's coefficients ``cont``: y₀, y₁, K₁, K₂, K₃.
DENSE_ROWS = 5


#: Step-size control (RODAS's defaults): h/h_new within [1/6, 5], so the step grows at
#: most 6-fold and shrinks at most 5-fold; safety factor.
FAC_MAX, FAC_MIN, SAFETY = 5.0, 1.0 / 6.0, 0.9
#: Unit roundoff RODAS's coefficients are given to.
UROUND = 1e-16

#: Status codes of :func:`integrate` (0: reached the end).
DIVERGED, BUDGET, STEP_UNDERFLOW, SINGULAR = 1, 2, 3, 4
#: ``stats`` entries: right-hand sides, Jacobians, LU decompositions, accepted, rejected,
#: LU decompositions by the caller's structured factorisation; and their number.
NFEV, NJEV, NLU, NACCEPT, NREJECT, NSTRUCTURED = range(6)
COUNTS = 6


@register_jitable(error_model="numpy")
def dense_value(cont: FloatArray, theta: float, out: FloatArray) -> None:
    """The dense output at θ ∈ [0, 1] of the last step (module docstring).

    Parameters
    ----------
    cont : ndarray, shape (5, w)
        y₀, y₁, K₁, K₂, K₃ of the step.
    theta : float
        (t − t₀)/h.
    out : ndarray, shape (w,)
        Receives y(θ).
    """
    s1 = 1.0 - theta
    for k in range(out.shape[0]):
        inner = cont[2, k] + theta * (cont[3, k] + theta * cont[4, k])
        out[k] = cont[0, k] * s1 + theta * (cont[1, k] + s1 * inner)


@register_jitable(error_model="numpy")
def _iteration_matrix(jac: FloatArray, h: float, gamma: float, out: FloatArray) -> None:
    """W = I/(hγ) − J into ``out``."""
    inv = 1.0 / (h * gamma)
    w = jac.shape[0]
    for i in range(w):
        for j in range(w):
            out[i, j] = -jac[i, j]
        out[i, i] += inv


def make_integrator(
    fun: Any, observe: Any, jacobian: Any = None, exact: Any = None, linear: Any = None
) -> Any:
    """The Rosenbrock integrator specialised for a right-hand side and a step observer
    (module docstring), for any :class:`rled.sim.tableaus.Tableau`.

    The functions are bound here, so the integrator is plain compiled code with no call
    through a pointer of its own; ``fun`` may itself call callbacks that ride in
    ``args`` (numba's first-class functions, typed by their signature), which is how
    :mod:`rled.sim.entries` gets one integrator for every loop.  The closures made here
    are named after ``fun`` (:func:`specialised`), so that two cached callers compiled in
    different processes never link each other's integrator.

    Parameters
    ----------
    fun : compiled function
        ``fun(y, args, out)``: writes f(y), shape (w,), into ``out``.
    observe : compiled function
        ``observe(t0, h, cont, args, record)``: called with h = 0 and ``cont[1]`` = y₀
        before the first step, then after every accepted step with its dense-output
        coefficients ``cont`` (shape (5, w), :func:`dense_value`).
    jacobian : compiled function, optional
        ``jacobian(y, args, out)``: writes ∂f/∂y, shape (w, w), into ``out``; without it,
        forward differences of ``fun``.
    exact : compiled function, optional
        ``exact(args) -> bool``: whether to call ``jacobian`` for these ``args`` (else
        forward differences), decided at run time; without it, always.
    linear : tuple of compiled functions, optional
        ``(factor, solve)`` for W = I/(hγ) − J: ``factor(args, mat, rec) -> bool``
        factors ``mat`` (w, w) in place, or returns False (``mat`` spoilt), and
        ``solve(args, mat, rec, b)`` solves with its factors, ``rec`` (w,) its scratch
        (:mod:`rled.sim.elimination`'s structured LU).  Where it declines, and without
        it, dense LU with partial pivoting.

    Returns
    -------
    callable
        ``integrate(args, method, y0, times, rtol, atol, h0, fixed_step, max_evaluations,
        divergence_limit, out, record, stats) -> (status, t)``, jitable.
    """

    @register_jitable(error_model="numpy")
    def _differences(y: FloatArray, f0: FloatArray, args: Any, jac: FloatArray,
                     scratch: FloatArray) -> int:  # fmt: skip
        """∂f/∂y by forward differences of ``fun`` at y (RODAS's increments); returns the
        evaluations of ``fun`` it made."""
        w = y.shape[0]
        for k in range(w):
            saved = y[k]
            delta = math.sqrt(UROUND * max(1e-5, abs(saved)))
            y[k] = saved + delta
            fun(y, args, scratch)
            y[k] = saved
            for i in range(w):
                jac[i, k] = (scratch[i] - f0[i]) / delta
        return int(w)

    @register_jitable(error_model="numpy")
    def _exact(y: FloatArray, f0: FloatArray, args: Any, jac: FloatArray,
               scratch: FloatArray) -> int:  # fmt: skip
        """∂f/∂y from ``jacobian``, no evaluation of ``fun``; where an entry is not
        finite at this (finite) y, forward differences instead.  The chain rule can give
        0·∞ where f itself is smooth: a law's ε q̃/(1 + ‖q̃‖) at q = q_d to the last bit
        (the adaptive PD's and backstepping's, d‖q̃‖ = q̃ dq̃ / ‖q̃‖), which stopped such
        runs near the end with a step-size underflow."""
        jacobian(y, args, jac)
        zero = 0.0  # NaN (so != 0) if an entry is ±∞ or NaN; no branch per entry
        for i in range(jac.shape[0]):
            for k in range(jac.shape[1]):
                zero += jac[i, k] * 0.0
        if zero != 0.0:
            return _differences(y, f0, args, jac, scratch)
        return 0

    @register_jitable(error_model="numpy")
    def _either(y: FloatArray, f0: FloatArray, args: Any, jac: FloatArray,
                scratch: FloatArray) -> int:  # fmt: skip
        """``jacobian`` where ``exact(args)``, else forward differences."""
        if exact(args):
            return _exact(y, f0, args, jac, scratch)
        return _differences(y, f0, args, jac, scratch)

    _jacobian = _differences if jacobian is None else (_exact if exact is None else _either)

    @register_jitable(error_model="numpy")
    def _declined(args: Any, mat: FloatArray, rec: FloatArray) -> bool:
        """No structured factorisation: the dense one serves."""
        return False

    @register_jitable(error_model="numpy")
    def _unused(args: Any, mat: FloatArray, rec: FloatArray, b: FloatArray) -> None:
        """Never called: :func:`_declined` declines every factorisation."""

    _factor, _structured_solve = (_declined, _unused) if linear is None else linear

    @register_jitable(error_model="numpy")
    def _solve(args: Any, mat: FloatArray, piv: np.ndarray, rec: FloatArray,
               structured: bool, b: FloatArray) -> None:  # fmt: skip
        """b ← W⁻¹ b with this step's factors, structured or dense."""
        if structured:
            _structured_solve(args, mat, rec, b)
        else:
            dense_solve(mat, piv, b)

    space = {"__name__": __name__, "fun": fun, "_solve": _solve}
    exec(stage_source(), space)  # the stages of every method, written out
    _stages, _dense_rows = (register_jitable(error_model="numpy")(space[name])
                            for name in ("_stages", "_dense_rows"))  # fmt: skip

    @register_jitable(error_model="numpy")
    def integrate(
        args: Any, method: FloatArray, y0: FloatArray, times: FloatArray, rtol: float,
        atol: float, h0: float, fixed_step: bool, max_evaluations: float,
        divergence_limit: float, out: FloatArray, record: FloatArray, stats: np.ndarray,
    ) -> tuple[int, float]:  # fmt: skip
        """Integrate y' = fun(y) from ``times[0]`` over ``times`` (module docstring).

        Parameters
        ----------
        args : any
            Passed through to ``fun`` and ``observe``.
        method : ndarray, shape (4,)
            The method's constants (:attr:`rled.sim.tableaus.Tableau.constants`).
        y0 : ndarray, shape (w,)
            Initial state at ``times[0]``.
        times : ndarray, shape (T,)
            Increasing output times; the run ends at ``times[-1]``.
        rtol, atol : float
            Tolerances of the error norm.
        h0 : float
            First step size (the step when ``fixed_step``).
        fixed_step : bool
            Take steps of h0 (the last one shortened to end on ``times[-1]``) without error
            control: for convergence-order tests.
        max_evaluations : float
            Budget of ``fun`` evaluations.
        divergence_limit : float
            An accepted state with a component beyond this (or non-finite) stops the run.
        out : ndarray, shape (T, w)
            Receives the state at every output time; after a failure, the outputs not
            reached hold the last state (for :data:`DIVERGED`, the one beyond the limit).
        record : ndarray
            The observer's accumulator.
        stats : ndarray, int64, shape (:data:`COUNTS`,)
            Receives the counts (:data:`NFEV`, …).

        Returns
        -------
        status : int
            0, or :data:`DIVERGED`, :data:`BUDGET`, :data:`STEP_UNDERFLOW`, :data:`SINGULAR`.
        t : float
            Time reached [s].
        """
        w, gamma, exponent = y0.shape[0], method[0], method[1]
        index, s = int(method[2]), int(method[3])
        T = times.shape[0]
        y, ynew = y0.copy(), np.empty(w)
        dy0, dy = np.empty(w), np.empty(w)
        k = np.empty((s, w))
        cont = np.zeros((DENSE_ROWS, w))  # the start is observed through cont[1] alone
        jac, mat = np.empty((w, w)), np.empty((w, w))
        piv, rec = np.empty(w, dtype=np.int64), np.empty(w)
        stats[:] = 0
        t, t_end = times[0], times[-1]
        out[0] = y
        cont[1] = y
        observe(t, 0.0, cont, args, record)
        nxt = 1
        h = min(abs(h0), t_end - t)
        h_acc, err_acc = 0.0, 0.0
        reject, accepted = False, 0
        while t < t_end:
            if stats[NFEV] > max_evaluations:
                out[nxt:] = y
                return BUDGET, t
            if 0.1 * h <= abs(t) * UROUND:
                out[nxt:] = y
                return STEP_UNDERFLOW, t
            last = t + 1.0001 * h >= t_end
            if last:
                h = t_end - t
            fun(y, args, dy0)
            stats[NFEV] += _jacobian(y, dy0, args, jac, dy) + 1
            stats[NJEV] += 1
            singular = 0
            while True:  # stages, repeated with a smaller h after a rejection
                _iteration_matrix(jac, h, gamma, mat)
                stats[NLU] += 1
                structured = _factor(args, mat, rec)
                stats[NSTRUCTURED] += structured
                if not structured:
                    _iteration_matrix(jac, h, gamma, mat)
                if not (structured or dense_factor(mat, piv)):
                    singular += 1
                    if singular >= 5:
                        out[nxt:] = y
                        return SINGULAR, t
                    h *= 0.5
                    reject, last = True, False
                    continue
                _stages(args, index, y, ynew, dy0, dy, k, mat, piv, rec, structured, h)
                stats[NFEV] += s - 1
                err = 0.0
                for i in range(w):
                    sk = atol + rtol * max(abs(y[i]), abs(ynew[i]))
                    err += (k[s - 1, i] / sk) ** 2
                err = math.sqrt(err / w)
                if fixed_step:
                    err, fac, h_new = 0.0, 1.0, h0
                elif err == err:  # finite
                    fac = max(FAC_MIN, min(FAC_MAX, err**exponent / SAFETY))
                    h_new = h / fac
                else:
                    fac, err = FAC_MAX, math.inf
                    h_new = h / fac
                if err <= 1.0:
                    break
                reject, last = True, False  # rejected: the Jacobian at y still holds
                h = h_new
                if accepted >= 1:
                    stats[NREJECT] += 1
                if 0.1 * h <= abs(t) * UROUND:
                    out[nxt:] = y
                    return STEP_UNDERFLOW, t
            # accepted
            accepted += 1
            stats[NACCEPT] += 1
            if not fixed_step:
                if accepted > 1:  # Gustafsson's predictive controller
                    fac_g = (h_acc / h) * (err**2 / err_acc) ** exponent / SAFETY
                    h_new = h / max(fac, max(FAC_MIN, min(FAC_MAX, fac_g)))
                h_acc, err_acc = h, max(0.01, err)
            for i in range(w):
                cont[0, i] = y[i]
                cont[1, i] = ynew[i]
            _dense_rows(index, k, cont)
            t_new = t_end if last else t + h
            while nxt < T and times[nxt] <= t_new:
                dense_value(cont, (times[nxt] - t) / h, out[nxt])
                nxt += 1
            big = 0.0
            for i in range(w):
                big = max(big, abs(ynew[i]))
            if not big <= divergence_limit:  # also NaN
                out[nxt:] = ynew
                return DIVERGED, t_new
            observe(t, h, cont, args, record)
            y[:] = ynew
            t = t_new
            if reject:
                h_new = min(h_new, h)
            reject = False
            h = min(h_new, t_end - times[0])
        out[nxt:] = y
        return 0, t

    for f in (_differences, _exact, _either, _declined, _unused, _solve, _stages, _dense_rows):
        specialised(f, fun)
    return specialised(integrate, fun)


def stage_source() -> str:
    """The source of ``_stages(args, index, y, ynew, dy0, dy, k, mat, piv, rec,
    structured, h)``, the stages of one step (module docstring) for the method of that
    index (:attr:`rled.sim.tableaus.Tableau.index`), and of ``_dense_rows(index, k,
    cont)``, its dense output's K₁, K₂, K₃ into ``cont[2:5]``: straight-line code with
    each method's coefficients written in (read from an array in loops instead, a step
    of RODAS took 0.3 µs longer, measured), over ``fun`` and ``_solve`` (b ← W⁻¹ b)."""

    def terms(row: FloatArray, head: str = "") -> str:
        parts = [head] if head else []
        parts += [f"{float(v)!r} * k[{j}, m]" for j, v in enumerate(row) if v != 0.0]
        return " + ".join(parts) or "0.0"

    stages = ["def _stages(args, index, y, ynew, dy0, dy, k, mat, piv, rec, structured, h):",
              "    w, ih = y.shape[0], 1.0 / h"]  # fmt: skip
    dense = ["def _dense_rows(index, k, cont):", "    w = k.shape[1]"]
    for t in TABLEAUS.values():
        s = t.stages
        body = ["for m in range(w):", "    k[0, m] = dy0[m]",
                "_solve(args, mat, piv, rec, structured, k[0])"]  # fmt: skip
        for i in range(1, s):
            body += ["for m in range(w):", f"    ynew[m] = {terms(t.a[i, :i], 'y[m]')}",
                     "fun(ynew, args, dy)", "for m in range(w):",
                     f"    k[{i}, m] = dy[m] + ih * ({terms(t.c[i, :i])})",
                     f"_solve(args, mat, piv, rec, structured, k[{i}])"]  # fmt: skip
        body += ["for m in range(w):", f"    ynew[m] += k[{s - 1}, m]", "return"]
        stages += [f"    if index == {t.index}:", *("        " + line for line in body)]
        rows = [f"        cont[{2 + r}, m] = {terms(t.dense[r])}" for r in range(3)]
        dense += [f"    if index == {t.index}:", "        for m in range(w):",
                  *("    " + line for line in rows), "        return"]  # fmt: skip
    return "\n".join([*stages, "", *dense, ""])


def specialised(closure: Any, bound: Any) -> Any:
    """``closure``, renamed after the function ``bound`` it was made for.

    numba names a compiled function by its module, qualified name and a counter that
    restarts in every process, and a cached library keeps those names.  Two closures of
    one factory, made for different functions and cached by different processes, would
    then meet under one name in a third process that loads both, and one would run the
    other's code.  Naming each closure after what it binds keeps them apart.

    Parameters
    ----------
    closure : function
        A function made by a factory (not yet compiled).
    bound : function
        The function it specialises (its module and name make the tag).
    """
    tag = "".join(ch if ch.isalnum() else "_" for ch in f"{bound.__module__}.{bound.__qualname__}")
    closure.__qualname__ = f"{closure.__qualname__}_for_{tag}"
    return closure
