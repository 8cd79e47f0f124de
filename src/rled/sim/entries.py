"""The compiled entry points' factories: the stacked loops and their banded Jacobian
for LSODA, over a law's ``rhs`` (:func:`rled.sim.kernels.loop_kernels`), and, over the
Rosenbrock integrator (:func:`rled.sim.rosenbrock.make_integrator`), the true-peak
observer, one loop, a batch, and a batch reduced to its metrics.

The Rosenbrock entries are compiled **once for every loop**, not once per loop structure:
a loop's kernels reach them as values, the tuple ``kern`` = (rhs, jac, voltage, exact,
factor, solve) of compiled C callbacks, the first three of one signature,
:data:`KERNEL` (numba's first-class functions; ``exact`` says whether ``jac`` is the
exact Jacobian or the integrator differences ``rhs``; ``factor`` and ``solve``, of
:data:`FACTOR` and :data:`SOLVE`, are the structured LU of its iteration matrix,
:mod:`rled.sim.elimination`, or a ``factor`` that declines).  Bound into the integrator
instead, the kernels made numba type and lower the integrator, its observer and the metrics
again for every structure, 25-50 s each (measured, issue 27).  An entry that takes
``kern`` is typed by the callbacks' signatures alone, so its compiled (and cached) code
serves every law and robot.  Each factory names its closures after what it binds
(:func:`rled.sim.rosenbrock.specialised`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import types
from numba.core.types.function_type import WrapperAddressProtocol
from numba.extending import intrinsic, register_jitable, typeof_impl

from rled.core.validation import FloatArray, IntArray
from rled.sim.kernels import work_size
from rled.sim.metrics_kernel import ENERGY_FIELD, run_metrics
from rled.sim.rosenbrock import dense_value, make_integrator, specialised

_POINTER = types.CPointer(types.float64)  # type: ignore[no-untyped-call]
_INT_POINTER = types.CPointer(types.int64)  # type: ignore[no-untyped-call]
#: A loop's kernel as a C callback, ``f(y, p, ints, work, mass, out, w, n_p, n_i, n_w)``:
#: the data of the loop state y (w,), its parameter row (n_p,), its structure (n_i,),
#: scratch of :func:`rled.sim.kernels.work_size` (n_w,), an (n, n) scratch, and ``out``:
#: f(y) (w,) for ``rhs``, ∂f/∂y (w, w) for ``jac``, the applied voltage (n,) for
#: ``voltage``.  Raw pointers, so that a call costs what a C call costs (an array
#: argument made numba count references on every call: measured, 2x the run time).
KERNEL = types.void(_POINTER, _POINTER, _INT_POINTER, _POINTER, _POINTER, _POINTER,
                    types.int64, types.int64, types.int64, types.int64)  # fmt: skip
#: A loop's structured LU of W = I/(hγ) − J (:mod:`rled.sim.elimination`) as C
#: callbacks: ``factor(a, rec) -> bool`` on W (w, w) in place, ``solve(a, rec, b)``.
FACTOR = types.boolean(_POINTER, _POINTER)
SOLVE = types.void(_POINTER, _POINTER, _POINTER)


class Callback(WrapperAddressProtocol):
    """A compiled kernel (a numba ``cfunc``) passed to the shared entries as a
    first-class function whose numba type is made once, not on every call.

    Numba types a ``cfunc`` argument afresh at each call of a jitted function from
    Python (a new ``FunctionType`` and its signature's checks, about 0.15 ms each): the
    sampled loop in Python calls ``loop`` once a hold with three of them, and that was
    about a third of its time (:mod:`rled.sim.zoh`).  This wrapper has the same type
    and address (numba's wrapper address protocol), so the compiled entries are the
    same ones and compute the same numbers; :func:`_typeof_callback` hands numba the
    type made here.

    Parameters
    ----------
    cfunc : numba CFunc
        The kernel.
    """

    def __init__(self, cfunc: Any) -> None:
        self.cfunc = cfunc
        self.numba_type = types.FunctionType(cfunc._sig)

    def __wrapper_address__(self) -> int:
        """The kernel's C address."""
        return int(self.cfunc.address)

    def signature(self) -> Any:
        """The kernel's numba signature."""
        return self.cfunc._sig

    @property
    def ctypes(self) -> Any:
        """The kernel as a ctypes function, for a call from Python (:func:`call`)."""
        return self.cfunc.ctypes


@typeof_impl.register(Callback)
def _typeof_callback(val: Callback, c: Any) -> Any:
    return val.numba_type


@intrinsic
def _at(typingctx: Any, array: Any, offset: Any) -> Any:
    """A pointer to element ``offset`` of a C-contiguous array's data, no view made (a
    view costs numba a reference count, measured at 70 ns a row)."""
    signature = types.CPointer(array.dtype)(array, offset)  # type: ignore[no-untyped-call]

    def codegen(context: Any, builder: Any, sig: Any, args: Any) -> Any:
        return builder.gep(context.make_array(array)(context, builder, args[0]).data, [args[1]])

    return signature, codegen


@register_jitable(inline="always", error_model="numpy")
def _call(f: Any, y: FloatArray, k: int, args: Any, out: FloatArray, j: int) -> None:
    """``f`` (a :data:`KERNEL` callback) at row k of the C-contiguous states ``y``
    (T, w), or at y (w,) for k = 0, into row j of ``out``; ``args`` = (p, ints, work,
    mass, ...)."""
    p, ints, work, mass = args[0], args[1], args[2], args[3]
    w = y.shape[-1]
    at: Any = _at  # an intrinsic: typed by numba, not by its Python signature
    f(at(y, k * w), at(p, 0), at(ints, 0), at(work, 0), at(mass, 0), at(out, j * out.shape[-1]),
      w, p.shape[0], ints.shape[0], work.shape[0])  # fmt: skip


def call(callback: Any, y: FloatArray, args: tuple[Any, ...], out: FloatArray) -> None:
    """A :data:`KERNEL` callback called from Python (tests, linearisation): y (w,),
    ``args`` = (p, ints, work, mass) as numpy arrays, ``out`` receiving its result.

    Parameters
    ----------
    callback : Callback or numba cfunc
        A kernel module's ``rhs``, ``jac`` or ``voltage``.
    y : ndarray, shape (w,)
        Loop state.
    args : tuple of ndarray
        Parameter row, structure, scratch, (n, n) scratch.
    out : ndarray
        Receives the result (C-contiguous).
    """
    arrays = [np.ascontiguousarray(a) for a in (y, *args[:4])]
    if not (out.flags.c_contiguous and out.flags.writeable):
        raise ValueError("out must be a writeable C-contiguous array")
    function = callback.ctypes
    types6 = function.argtypes[:6]
    pointers = [a.ctypes.data_as(t) for a, t in zip((*arrays, out), types6, strict=True)]
    function(*pointers, arrays[0].size, arrays[1].size, arrays[2].size, arrays[3].size)


def batch_of(rhs: Any, voltage: Any) -> tuple[Any, Any]:
    """ẏ of S stacked loops and its banded Jacobian, for LSODA (``odeint``'s argument
    order), from ``rhs`` and ``voltage`` of :func:`loop_kernels`; jitable.

    The stacked state is the S loops' states (w each), then their electrical energies
    (n each), of rates u_j i_j: the applied voltage and the loop's first n states, the
    currents.  ``batch_rhs(y, t, P, ints, status, limits, out)``: frozen loops stay put;
    ``status[s] = (kind, t)``: 0 running, 1 diverged, 2 budget used up; ``limits`` =
    (divergence limit, evaluation budget, evaluations so far).
    ``batch_jacobian`` (same arguments): ∂ẏ/∂y by forward differences, one loop's block
    at a time, in LSODA's banded storage ``jac[i − j + w − 1, j] = ∂f_i/∂y_j`` (block
    diagonal, so half-bandwidth w − 1): one call replaces the 2w − 1 calls LSODA would
    make to difference the band itself.  The energies' rows and columns are zero: no
    state depends on them, and their rows enter only LSODA's Newton iteration matrix
    (:func:`rled.sim.compiled.lsoda` leaves them out of the error test).
    """

    @register_jitable(error_model="numpy")
    def batch_rhs(
        y: FloatArray, t: float, P: FloatArray, ints: IntArray, status: FloatArray,
        limits: FloatArray, out: FloatArray,
    ) -> FloatArray:  # fmt: skip
        n = ints[0]
        S = P.shape[0]
        w = y.shape[0] // S - n
        limits[2] += 1.0
        if limits[2] > limits[1]:
            for s in range(S):
                if status[s, 0] == 0.0:
                    status[s, 0], status[s, 1] = 2.0, t
        work = np.empty(work_size(ints))
        mass = np.empty((n, n))
        u = np.empty(n)
        for s in range(S):
            ys, outs = y[s * w : (s + 1) * w], out[s * w : (s + 1) * w]
            power = out[S * w + s * n : S * w + (s + 1) * n]
            if status[s, 0] == 0.0:
                big = 0.0
                for k in range(w):
                    big = max(big, abs(ys[k]))
                if not big <= limits[0]:  # also catches NaN
                    status[s, 0], status[s, 1] = 1.0, t
            if status[s, 0] != 0.0:
                outs[:] = 0.0
                power[:] = 0.0
                continue
            args = (P[s], ints, work, mass)
            rhs(ys, args, outs)
            voltage(ys, args, u)
            for j in range(n):
                power[j] = u[j] * ys[j]
        return out

    @register_jitable(error_model="numpy")
    def batch_jacobian(
        y: FloatArray, t: float, P: FloatArray, ints: IntArray, status: FloatArray,
        limits: FloatArray, out: FloatArray,
    ) -> FloatArray:  # fmt: skip
        n = ints[0]
        S = P.shape[0]
        w = y.shape[0] // S - n
        limits[2] += w + 1.0
        jac = np.zeros((2 * w - 1, y.shape[0]))
        work = np.empty(work_size(ints))
        mass = np.empty((n, n))
        f0, f1, yp = np.empty(w), np.empty(w), np.empty(w)
        for s in range(S):
            if status[s, 0] != 0.0:
                continue
            ys = y[s * w : (s + 1) * w]
            args = (P[s], ints, work, mass)
            rhs(ys, args, f0)
            yp[:] = ys
            for k in range(w):
                h = 1.4901161193847656e-08 * max(abs(ys[k]), 1.0)  # √(machine ε) scaled
                yp[k] = ys[k] + h
                rhs(yp, args, f1)
                yp[k] = ys[k]
                for i in range(w):
                    jac[w - 1 + i - k, s * w + k] = (f1[i] - f0[i]) / h
        return jac

    return specialised(batch_rhs, rhs), specialised(batch_jacobian, rhs)


# --- The closed loop under a Rosenbrock method (rled.sim.rosenbrock), one loop a thread

#: Layout of a loop's record, each row (n,): max |u_j| [V], its time, max |i_j| [A], its
#: time, the electrical energy ∫ u_j i_j dt so far [J], and u_j i_j at the last step's
#: end [W] (the next step's first Simpson point).
RECORD_FIELDS = ("voltage", "voltage_time", "current", "current_time", "energy", "power")
#: Rows of the record, and the row of the energy.
RECORD_ROWS, ENERGY = len(RECORD_FIELDS), RECORD_FIELDS.index("energy")
#: Points of an accepted step where the peaks are sampled (its end included); a sample
#: inside it that beats the record is refined by golden-section search on the dense output.
PEAK_SAMPLES = 8
#: Golden-section iterations: the bracket of two samples shrinks to 0.618^40 ≈ 5e-9 of it.
GOLDEN_ITERATIONS = 40


def peaks_of(voltage: Any) -> Any:
    """A step observer for :func:`rled.sim.rosenbrock.make_integrator` that tracks max |u_j|
    and max |i_j| of the simulated signal in ``record`` (:data:`RECORD_FIELDS`, shape
    (6n,)): at the start (h = 0), then on each accepted step's dense output at
    :data:`PEAK_SAMPLES` points, refined by golden-section search where a sample inside
    the step beats the record.  ``voltage(y, args, out)`` gives the applied voltage.

    It also integrates the electrical energy ∫ u_j i_j dt of the same signal: on each
    step, composite Simpson on those samples and the step's start (8 subintervals of
    h/8; its error, h (h/8)⁴ max|(u i)⁗| / 180 = h⁵ max|(u i)⁗| / 737,280 a step, is far
    below the integrator's own), with no further evaluation."""

    @register_jitable(error_model="numpy")
    def signal(cont: FloatArray, theta: float, args: Any, y: FloatArray, ua: FloatArray,
               which: int, j: int) -> float:  # fmt: skip
        """|u_j| (which = 0) or |i_j| (which = 1) of the dense output at θ."""
        dense_value(cont, theta, y)
        if which == 1:
            return float(abs(y[j]))
        voltage(y, args, ua)
        return float(abs(ua[j]))

    @register_jitable(error_model="numpy")
    def observe(t0: float, h: float, cont: FloatArray, args: Any, record: FloatArray) -> None:
        n = record.shape[0] // RECORD_ROWS
        y, ua = np.empty(cont.shape[1]), np.empty(n)
        rec = record.reshape((RECORD_ROWS, n))
        best, at = np.full((2, n), -1.0), np.zeros((2, n), dtype=np.int64)
        samples = 1 if h == 0.0 else PEAK_SAMPLES
        panel = h / (3.0 * PEAK_SAMPLES)  # Simpson: (Δ/3)(p₀ + 4p₁ + 2p₂ + … + p₈)
        for k in range(1, samples + 1):
            dense_value(cont, k / samples, y)
            voltage(y, args, ua)
            for j in range(n):
                for which, v in ((0, abs(ua[j])), (1, abs(y[j]))):
                    if v > best[which, j]:
                        best[which, j], at[which, j] = v, k
                power = ua[j] * y[j]
                if h == 0.0:
                    rec[ENERGY, j], rec[ENERGY + 1, j] = 0.0, power
                elif k == samples:
                    rec[ENERGY, j] += panel * (rec[ENERGY + 1, j] + power)
                    rec[ENERGY + 1, j] = power
                else:
                    rec[ENERGY, j] += panel * (4.0 if k % 2 else 2.0) * power
        golden = 0.6180339887498949
        for which in range(2):
            for j in range(n):
                b, theta = best[which, j], at[which, j] / samples
                if h == 0.0:
                    rec[2 * which, j], rec[2 * which + 1, j] = b, t0
                    continue
                k = at[which, j]
                if k < PEAK_SAMPLES and b > rec[2 * which, j]:
                    lo, hi = (k - 1) / PEAK_SAMPLES, (k + 1) / PEAK_SAMPLES
                    a1, b1 = hi - golden * (hi - lo), lo + golden * (hi - lo)
                    fa = signal(cont, a1, args, y, ua, which, j)
                    fb = signal(cont, b1, args, y, ua, which, j)
                    for _ in range(GOLDEN_ITERATIONS):
                        if fa >= fb:
                            hi, b1, fb = b1, a1, fa
                            a1 = hi - golden * (hi - lo)
                            fa = signal(cont, a1, args, y, ua, which, j)
                        else:
                            lo, a1, fa = a1, b1, fb
                            b1 = lo + golden * (hi - lo)
                            fb = signal(cont, b1, args, y, ua, which, j)
                    if max(fa, fb) > b:
                        b, theta = (fa, a1) if fa >= fb else (fb, b1)
                if b > rec[2 * which, j]:
                    rec[2 * which, j] = b
                    rec[2 * which + 1, j] = t0 + theta * h

    specialised(signal, voltage)
    return specialised(observe, voltage)


@register_jitable(error_model="numpy")
def _rhs(y: FloatArray, args: Any, out: FloatArray) -> None:
    """ẏ by the loop's ``rhs`` callback; ``args`` = (p, ints, work, mass, kern)."""
    _call(args[4][0], y, 0, args, out, 0)


@register_jitable(error_model="numpy")
def _jacobian(y: FloatArray, args: Any, out: FloatArray) -> None:
    """∂f/∂y by the loop's ``jac`` callback."""
    _call(args[4][1], y, 0, args, out, 0)


@register_jitable(error_model="numpy")
def applied_voltage(y: FloatArray, args: Any, out: FloatArray) -> None:
    """The applied voltage by the loop's ``voltage`` callback."""
    _call(args[4][2], y, 0, args, out, 0)


@register_jitable(error_model="numpy")
def applied_voltages(states: FloatArray, args: Any, out: FloatArray) -> None:
    """The applied voltage (T, n) of every row of the states (T, w), C-contiguous."""
    for k in range(states.shape[0]):
        _call(args[4][2], states, k, args, out, k)


@register_jitable(error_model="numpy")
def _exact(args: Any) -> bool:
    """Whether the loop's ``jac`` is exact (else the integrator differences ``rhs``)."""
    return args[4][3]  # type: ignore[no-any-return]


@register_jitable(error_model="numpy")
def _factor(args: Any, mat: FloatArray, rec: FloatArray) -> bool:
    """W factored in place by the loop's ``factor``, or False (the dense LU serves)."""
    at: Any = _at
    return args[4][4](at(mat, 0), at(rec, 0))  # type: ignore[no-any-return]


@register_jitable(error_model="numpy")
def _solve(args: Any, mat: FloatArray, rec: FloatArray, b: FloatArray) -> None:
    """b ← W⁻¹ b by the loop's ``solve`` callback, on :func:`_factor`'s factors."""
    at: Any = _at
    args[4][5](at(mat, 0), at(rec, 0), at(b, 0))


#: The Rosenbrock integrator over any loop's callbacks, peaks tracked (:func:`peaks_of`).
integrate = make_integrator(_rhs, peaks_of(applied_voltage), _jacobian, _exact, (_factor, _solve))


@register_jitable(error_model="numpy")
def loop_args(p: FloatArray, ints: IntArray, kern: Any) -> tuple[Any, ...]:
    """The ``args`` of one loop's callbacks: its row, structure, scratch and ``kern``."""
    n = ints[0]
    return p, ints, np.empty(work_size(ints)), np.empty((n, n)), kern


@register_jitable(error_model="numpy")
def loop(
    p: FloatArray, ints: IntArray, y0: FloatArray, times: FloatArray, method: FloatArray,
    rtol: float, atol: float, h0: float, max_evaluations: float, divergence_limit: float,
    out: FloatArray, record: FloatArray, stats: IntArray, kern: Any,
) -> tuple[int, float]:  # fmt: skip
    """One closed loop (parameter row ``p``, callbacks ``kern``) on the Rosenbrock method
    of constants ``method`` (:attr:`rled.sim.tableaus.Tableau.constants`) from y0 over
    ``times``, first step h0 [s]: states into ``out`` (T, w), peaks and energy into
    ``record`` (6n, :data:`RECORD_FIELDS`), counts into ``stats``; returns the status
    and the time reached."""
    return integrate(  # type: ignore[no-any-return]
        loop_args(p, ints, kern), method, y0, times, rtol, atol, h0, False, max_evaluations,
        divergence_limit, out, record, stats,
    )  # fmt: skip


@register_jitable(error_model="numpy")
def loops(
    P: FloatArray, ints: IntArray, Y0: FloatArray, times: FloatArray, method: FloatArray,
    rtol: float, atol: float, max_evaluations: float, divergence_limit: float,
    out: FloatArray, records: FloatArray, status: FloatArray, stats: IntArray, kern: Any,
) -> None:  # fmt: skip
    """S closed loops, each on its own steps (:func:`loop`), one after the other.

    Not ``prange``: numba's thread pools do not survive the fork of the Monte Carlo's
    worker processes (measured: the pool's workers die), and those processes already
    use the cores.  Arguments: parameter rows P (S, p), ints, initial states Y0 (S, w),
    output times, the ``method``'s constants, rtol, atol, max_evaluations,
    divergence_limit, then ``out`` (S, T, w) receiving the states, ``records`` (S, 6n)
    the peaks and energies (:data:`RECORD_FIELDS`), ``status`` (S, 2) each loop's status
    and time reached, ``stats`` (S, :data:`rled.sim.rosenbrock.COUNTS`) its counts;
    ``kern`` the callbacks."""
    for s in range(P.shape[0]):
        code, t = loop(
            P[s], ints, Y0[s], times, method, rtol, atol, 1e-6, max_evaluations,
            divergence_limit, out[s], records[s], stats[s], kern,
        )  # fmt: skip
        status[s, 0], status[s, 1] = code, t


@register_jitable(error_model="numpy")
def summaries(
    P: FloatArray, ints: IntArray, Y0: FloatArray, times: FloatArray, method: FloatArray,
    rtol: float, atol: float, max_evaluations: float, divergence_limit: float,
    q_desired: FloatArray, band: float, results: FloatArray, records: FloatArray,
    status: FloatArray, stats: IntArray, kern: Any,
) -> None:  # fmt: skip
    """S closed loops, each on its own steps (:func:`loop`), each reduced to its
    set-point metrics (:func:`rled.sim.metrics_kernel.run_metrics`) on its samples as
    soon as it is integrated, so no trajectory is kept.

    Arguments as :func:`loops`'s, but for ``out``: ``q_desired`` (n,) [rad] and ``band``
    (the relative settling band), then ``results`` (S, 6, n) receiving the metrics
    (:data:`rled.sim.metrics_kernel.FIELDS`), the energy that of the signal (the
    record's, :func:`peaks_of`).
    """
    n = ints[0]
    states, u = np.empty((times.shape[0], Y0.shape[1])), np.empty((times.shape[0], n))
    for s in range(P.shape[0]):
        code, t = loop(
            P[s], ints, Y0[s], times, method, rtol, atol, 1e-6, max_evaluations,
            divergence_limit, states, records[s], stats[s], kern,
        )  # fmt: skip
        status[s, 0], status[s, 1] = code, t
        applied_voltages(states, loop_args(P[s], ints, kern), u)
        run_metrics(
            times, states[:, n : 2 * n], states[:, 2 * n : 3 * n], states[:, :n], u,
            q_desired, band, results[s],
        )  # fmt: skip
        for j in range(n):  # the signal's energy, not the samples' trapezoid
            results[s, ENERGY_FIELD, j] = records[s, ENERGY * n + j]


@register_jitable(error_model="numpy")
def voltages(Y: FloatArray, P: FloatArray, ints: IntArray, U: FloatArray, kern: Any) -> None:
    """Applied voltages ``U`` (S, T, n) of the loop states ``Y`` (S, T, w), rows P (S, p)."""
    for s in range(P.shape[0]):
        applied_voltages(Y[s], loop_args(P[s], ints, kern), U[s])
