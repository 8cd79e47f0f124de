"""The compiled closed loop: the model's own kernels and the law's, compiled by numba.

Nothing here re-types an equation.  The electrical equation (1), the drive limits,
friction and eq. (2) (D = M + N J N and its Cholesky solve) are the loop-form kernels
of :mod:`rled.model.plant`, :mod:`rled.model.friction` and :mod:`rled.core.linalg`,
which the reference path runs in Python; the control law is the one its
:class:`~rled.control.protocol.LawKernel` gives (Proposition 1's (8)-(9), a baseline's,
or :data:`HELD`, the voltage held by a zero-order hold).  Here they are registered with
numba (``register_jitable``: the same function objects, compiled where a compiled
caller uses them).  The rigid-body terms M(q), C(q, q̇)q̇, g(q) are the robot's own, as
exact trigonometric polynomials (:mod:`rled.model.rigid_body`).

A loop's parameters are one row of numbers: the plant's per-joint rows
(:data:`PLANT_ROWS`), the friction width, the robot's rigid-body coefficients, the law's
block (:attr:`rled.control.protocol.CompiledLaw.block`), and, for a law with a gravity
model, that model's coefficients of g(q); the integer structure (:data:`HEADER`, then
the rigid-body terms) goes apart.  This module holds the factories: the compiled entry
points of one law are made, and cached by numba, in a module of their own
(:mod:`rled.sim.generated`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba.extending import register_jitable

from rled.control.model_terms import law_work_size, model_offsets, model_size
from rled.control.protocol import LawKernel
from rled.core.linalg import cholesky_solve
from rled.core.validation import FloatArray, IntArray
from rled.model.friction import friction_torque
from rled.model.plant import add_reflected_inertia, armature_rate, drive_voltage, link_acceleration
from rled.model.rigid_body import (
    dynamics_rate,
    gravity_sum,
    mass_coriolis,
    rigid_body_terms,
    trig_table,
)
from rled.sim.rosenbrock import specialised

_registered: set[int] = set()


def register(*functions: Any) -> None:
    """Register loop-form kernels with numba (once each), compiled once and called where
    used (inlined into each caller, numba typed them again in every one: measured, the
    generic kernels of adaptive PD compiled in 140 s inlined and 72 s called, for runs
    within the machine's noise on LSODA and about 10 % slower on RODAS)."""
    for f in functions:
        if id(f) not in _registered:
            register_jitable(error_model="numpy")(f)
            _registered.add(id(f))


register(
    cholesky_solve, add_reflected_inertia, link_acceleration, armature_rate, drive_voltage,
    friction_torque, rigid_body_terms, trig_table, gravity_sum, mass_coriolis, dynamics_rate,
    model_offsets, model_size, law_work_size,
)  # fmt: skip

#: Per-joint rows the plant supplies (drives, friction, driver limits).
PLANT_ROWS = (
    "resistance", "inductance", "Kb", "Km", "reflected_inertia", "viscous_friction",
    "coulomb_friction", "friction_ratio", "current_limit", "voltage_limit",
)  # fmt: skip
(_R, _L, _KB, _KM, _JR, _FV, _FC, _RATIO, _ILIM, _VLIM) = range(len(PLANT_ROWS))
_NR = len(PLANT_ROWS)
#: The integer structure's header: joints n, law states, rigid-body terms K (of M) and G
#: (of g), frequencies F, the model terms the law uses (a bit mask of
#: :data:`MODEL_TERMS`), the law block's length, and the columns p of its regressor.
HEADER = ("n", "n_states", "mass_terms", "gravity_terms", "frequencies", "model_terms",
          "block", "regressor_columns")  # fmt: skip
_H = len(HEADER)
#: The terms of its robot model a law can use (:data:`rled.control.model_terms.
#: MODEL_TERMS`), by bit.
_GRAVITY, _REGRESSOR, _REGRESSOR_RATE, _DYNAMICS, _DYNAMICS_RATE = 1, 2, 4, 8, 16


@register_jitable(inline="always", error_model="numpy")
def work_size(ints: IntArray) -> int:
    """Scratch of one loop evaluation: u, applied u, four n-blocks of the plant, the
    law's model terms and scratch (:mod:`rled.control.model_terms`), and the rigid-body
    table (3F + 6n)."""
    n, nf, p = int(ints[0]), int(ints[4]), int(ints[7])
    return 6 * n + model_size(n, p) + law_work_size(n, p) + 3 * nf + 6 * n


@register_jitable(inline="always", error_model="numpy")
def _row_blocks(p: FloatArray, ints: IntArray) -> tuple[Any, ...]:
    """The blocks of one parameter row (the layout :meth:`rled.sim.packing.CompiledModel.
    pack` writes): per-joint plant rows (:data:`PLANT_ROWS`, n), friction width, the
    rigid-body coefficients m_a, m_b (K,) and g_a, g_b (G,), the law's block, then its
    model's coefficients: ĝ_a, ĝ_b (G each, if it uses any model term), Y's a, b (p G
    each, for the regressor or its rate) and M̂'s a, b (K each, for the dynamics or their
    rate); absent ones empty."""
    n, nk, ng, flags, b, cols = ints[0], ints[2], ints[3], ints[5], ints[6], ints[7]
    vec = p[: _NR * n].reshape((_NR, n))
    o = _NR * n
    width = p[o]
    o += 1
    m_a, m_b = p[o : o + nk], p[o + nk : o + 2 * nk]
    o += 2 * nk
    g_a, g_b = p[o : o + ng], p[o + ng : o + 2 * ng]
    o += 2 * ng
    lp = p[o : o + b]
    o += b
    # sizes without branches (numba's IR inlining of a branch warns): 0 where unused
    gg = ng * min(flags, 1)
    gh_a, gh_b = p[o : o + gg], p[o + gg : o + 2 * gg]
    o += 2 * gg
    yy = cols * ng * min((flags >> 1) & 3, 1)
    ya, yb = p[o : o + yy], p[o + yy : o + 2 * yy]
    o += 2 * yy
    mm = nk * min(flags >> 3, 1)
    return (vec, width, m_a, m_b, g_a, g_b, lp, gh_a, gh_b, ya, yb, p[o : o + mm],
            p[o + mm : o + 2 * mm])  # fmt: skip


@register_jitable(inline="always", error_model="numpy")
def _structure(
    ints: IntArray,
) -> tuple[IntArray, IntArray, IntArray, IntArray, IntArray, IntArray]:
    """The rigid-body structure after :data:`HEADER`: frequencies (F, n), then the terms
    of M (term, row, column) and of g (term, row)."""
    n, nk, ng, nf = ints[0], ints[2], ints[3], ints[4]
    o = _H
    freqs = ints[o : o + nf * n].reshape((nf, n))
    o += nf * n
    m_term, m_row = ints[o : o + nk], ints[o + nk : o + 2 * nk]
    m_col = ints[o + 2 * nk : o + 3 * nk]
    o += 3 * nk
    return freqs, m_term, m_row, m_col, ints[o : o + ng], ints[o + ng : o + 2 * ng]


@register_jitable(error_model="numpy")
def _model_terms(
    p: FloatArray, ints: IntArray, table: FloatArray, dq: FloatArray, model: FloatArray
) -> None:
    """The law's model terms (:mod:`rled.control.model_terms`) at (q, q̇) into ``model``,
    exactly, from the plant's trigonometric ``table`` at (q, q̇)
    (:func:`rled.model.rigid_body.trig_table`) and the model's coefficients on the same
    terms: ĝ, Y, Ẏ, M̂, Ĉq̇, P and r, those the law uses."""
    n, ng, nf, flags, cols = ints[0], ints[3], ints[4], ints[5], ints[7]
    blocks = _row_blocks(p, ints)
    gh_a, gh_b, ya, yb, mh_a, mh_b = blocks[7:]
    freqs, m_term, m_row, m_col, g_term, g_row = _structure(ints)
    _, oy, ody, om, oc, op, orr = model_offsets(n, model.shape[0])
    for k in range(model.shape[0]):
        model[k] = 0.0
    if flags & _GRAVITY:
        gravity_sum(g_term, g_row, gh_a, gh_b, table, nf, model[:n])
    if flags & (_REGRESSOR | _REGRESSOR_RATE):
        for c in range(cols):
            for t in range(ng):
                k, r = g_term[t], g_row[t]
                a, b = ya[c * ng + t], yb[c * ng + t]
                if flags & _REGRESSOR:
                    model[oy + r * cols + c] += a * table[k] + b * table[nf + k]
                if flags & _REGRESSOR_RATE:
                    model[ody + r * cols + c] += (b * table[k] - a * table[nf + k]) * table[
                        2 * nf + k
                    ]
    if flags & _DYNAMICS:
        mass_coriolis(dq, freqs, m_term, m_row, m_col, mh_a, mh_b, table,
                      model[om:oc].reshape((n, n)), model[oc:op])  # fmt: skip
    if flags & _DYNAMICS_RATE:
        dynamics_rate(dq, freqs, m_term, m_row, m_col, mh_a, mh_b, g_term, g_row, gh_a, gh_b,
                      table, model[op:orr].reshape((n, n)), model[orr:])  # fmt: skip


def loop_kernels(law: LawKernel) -> tuple[Any, Any]:
    """The closed loop of ``law`` in :func:`rled.sim.rosenbrock.make_integrator`'s form:
    ``rhs(y, args, out)``, ẏ of y = (i, q, q̇, x_c) for ``args = (p, ints, work, mass)``
    (work of :func:`work_size`, mass (n, n)), and ``voltage(y, args, out)``, the applied
    voltage (n,) (``args`` starting with p, ints); both jitable, named after the law.
    The law's kernels get its model terms (:func:`model_size`) in place of the model."""
    if id(law) in _LOOPS:
        return _LOOPS[id(law)]
    register(*law.helpers, law.voltage, law.rate)
    law_voltage, law_rate = law.voltage, law.rate
    modelled = bool(law.uses)  # a constant: a law with no model terms compiles none

    @register_jitable(error_model="numpy")
    def rhs(y: FloatArray, args: Any, out: FloatArray) -> None:
        p, ints, work, mass = args
        n, flags, cols = ints[0], ints[5], ints[7]
        freqs, m_term, m_row, m_col, g_term, g_row = _structure(ints)
        blocks = _row_blocks(p, ints)
        vec, width, m_a, m_b, g_a, g_b, lp = blocks[:7]
        i, q, dq, xc = y[:n], y[n : 2 * n], y[2 * n : 3 * n], y[3 * n :]
        u, ua, tmp = work[:n], work[n : 2 * n], work[2 * n : 3 * n]
        h, g, f = work[3 * n : 4 * n], work[4 * n : 5 * n], work[5 * n : 6 * n]
        o = 6 * n + model_size(n, cols)
        e = o + law_work_size(n, cols)
        model, scratch, table = work[6 * n : o], work[o:e], work[e:]
        rigid_body_terms(
            q, dq, freqs, m_term, m_row, m_col, m_a, m_b, g_term, g_row, g_a, g_b, table,
            mass, h, g,
        )  # fmt: skip
        if modelled and flags != 0:
            _model_terms(p, ints, table, dq, model)
        law_voltage(q, dq, i, xc, lp, model, scratch, u)
        drive_voltage(u, i, dq, vec[_R], vec[_KB], vec[_ILIM], vec[_VLIM], ua)
        armature_rate(ua, i, dq, vec[_R], vec[_KB], vec[_L], out[:n])
        friction_torque(dq, vec[_FV], vec[_FC], width, vec[_RATIO], f)
        for j in range(n):
            out[n + j] = dq[j]
        link_acceleration(vec[_KM], i, h, g, f, vec[_JR], mass, tmp, out[2 * n : 3 * n])
        law_rate(q, dq, i, xc, u, lp, model, scratch, out[3 * n :])

    @register_jitable(error_model="numpy")
    def voltage(y: FloatArray, args: Any, out: FloatArray) -> None:
        p, ints = args[0], args[1]
        n, flags, cols = ints[0], ints[5], ints[7]
        blocks = _row_blocks(p, ints)
        vec, lp = blocks[0], blocks[6]
        i, q, dq, xc = y[:n], y[n : 2 * n], y[2 * n : 3 * n], y[3 * n :]
        model, u = np.zeros(model_size(n, cols)), np.empty(n)
        scratch = np.empty(law_work_size(n, cols))
        if modelled and flags != 0:
            freqs = _structure(ints)[0]
            table = np.empty(3 * freqs.shape[0] + 6 * n)
            trig_table(q, dq, freqs, table)
            _model_terms(p, ints, table, dq, model)
        law_voltage(q, dq, i, xc, lp, model, scratch, u)
        drive_voltage(u, i, dq, vec[_R], vec[_KB], vec[_ILIM], vec[_VLIM], out)

    _LOOPS[id(law)] = (specialised(rhs, law.voltage), specialised(voltage, law.voltage))
    return _LOOPS[id(law)]


_LOOPS: dict[int, tuple[Any, Any]] = {}


def _held_voltage(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, lp: FloatArray,
    model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """The held command: u = x_c, the voltage a zero-order hold set for the interval."""
    for j in range(q.shape[0]):
        out[j] = xc[j]


def _held_rate(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, u: FloatArray,
    lp: FloatArray, model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """The held command does not move within an interval."""
    for j in range(xc.shape[0]):
        out[j] = 0.0


#: The plant under a zero-order hold: no law, the voltage held in the loop state (n).
HELD = LawKernel(voltage=_held_voltage, rate=_held_rate, name="rled.sim.kernels:HELD")
