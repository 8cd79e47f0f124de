"""The text of the kernel modules :mod:`rled.sim.generated` writes and imports: a loop
structure's straight-line kernels, a law's generic kernels, and the RODAS entry points
every loop shares.

A kernel module's ``rhs``, ``jac`` and ``voltage`` have the signature of a
:data:`rled.sim.entries.KERNEL` callback and are plain functions until its
``callbacks()`` compiles them (numba ``cfunc``, cached on disk): importing a module,
as :func:`rled.sim.plan.plan` does to resolve a path, compiles nothing.  The shared
entry points take the tuple ``callbacks()`` returns as their last argument, ``kern``.
"""

from __future__ import annotations

import hashlib
import math
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from rled.control import sampled as control_sampled
from rled.control.protocol import LawKernel
from rled.core import linalg
from rled.model import friction, plant, rigid_body
from rled.sim import (
    elimination,
    entries,
    kernels,
    metrics_kernel,
    rosenbrock,
    sampled_kernel,
    tableaus,
    trace,
)


def law_modules(law: LawKernel) -> list[ModuleType]:
    """The modules of ``law``'s functions (their ``math`` is traced too).

    Parameters
    ----------
    law : LawKernel
        The law.
    """
    names = {f.__module__ for f in (law.voltage, law.rate, *law.helpers)}
    return [sys.modules[name] for name in sorted(names)]


def _expr(v: Any) -> str:
    if isinstance(v, trace.Node):
        return f"t{v.index}"
    x = float(v)
    return repr(x) if math.isfinite(x) else ("math.inf" if x > 0 else "-math.inf")


_INFIX = {"add": "+", "sub": "-", "mul": "*", "div": "/"}


def _lines(values: list[Any]) -> list[str]:
    """Assignments of every node the values depend on, in order."""
    out = []
    for node in trace.live(values):
        op, a = node.op, node.args
        if op in ("y", "p"):
            rhs = f"{op}[{a[0]}]"
        elif op in _INFIX:
            rhs = f"{_expr(a[0])} {_INFIX[op]} {_expr(a[1])}"
        elif op == "neg":
            rhs = f"-{_expr(a[0])}"
        elif op == "abs":
            rhs = f"abs({_expr(a[0])})"
        else:
            rhs = f"math.{op}({_expr(a[0])})"
        out.append(f"    t{node.index} = {rhs}")
    return out


#: The parameters of a :data:`rled.sim.entries.KERNEL` callback.
_PARAMETERS = "y, p, ints, work, mass, out, w, n_p, n_i, n_w"


def _function(
    name: str, values: list[Any], targets: list[str], preamble: tuple[str, ...] = ()
) -> list[str]:
    """A kernel ``name`` that runs ``preamble``, then writes ``values`` to
    ``out[target]`` (reading ``y[k]``, ``p[k]`` through the pointers).  Compiled on its
    own (:func:`_callbacks`): a large loop's Jacobian (the UR5's 26,000 lines) compiles
    once, and every entry point calls it."""
    head = ["", "", f"def {name}({_PARAMETERS}):", *preamble]
    body = [f"    out[{t}] = {_expr(v)}" for t, v in zip(targets, values, strict=True)]
    return head + _lines(values) + body


def _callbacks(exact: bool) -> list[str]:
    """``callbacks()``: the module's ``rhs``, ``jac`` and ``voltage`` compiled as
    :data:`rled.sim.entries.KERNEL` callbacks on first use, each handed over as a
    :class:`rled.sim.entries.Callback` (its numba type made once), and whether ``jac``
    is the exact Jacobian (the shared entries' ``kern`` without the LU's callbacks,
    :func:`linear_source`)."""
    return [
        "", "", "_CALLBACKS = []", "", "",
        "def callbacks():",
        '    """rhs, jac, voltage as C callbacks (compiled once, cached, typed once), and',
        '    whether jac is exact: the kern of the shared entry points, but the LU."""',
        "    if not _CALLBACKS:",
        '        compiled = numba.cfunc(KERNEL, cache=True, error_model="numpy")',
        "        kernels = (Callback(compiled(f)) for f in (rhs, jac, voltage))",
        f"        _CALLBACKS.append((*kernels, {exact}))",
        "    return _CALLBACKS[0]", "",
    ]  # fmt: skip


def linear_source(nonzeros: list[tuple[int, int]] | None, width: int) -> str:
    """The module of RODAS's iteration-matrix LU for one Jacobian structure
    (:mod:`rled.sim.elimination`): ``factor`` and ``solve`` as straight-line code and
    ``callbacks()``, the two compiled as :data:`rled.sim.entries.FACTOR` and
    :data:`rled.sim.entries.SOLVE` callbacks (the last two of the shared entries'
    ``kern``).  Where the structure is unknown (``nonzeros`` None: the generic kernels
    difference the Jacobian) or its factorisation would exceed :data:`MAX_UPDATES`
    multiply-adds, a ``factor`` that declines, so the dense LU serves.  One module per
    structure, shared by every loop that has it (numba compiles it once per machine).

    Parameters
    ----------
    nonzeros : list of (int, int) or None
        The Jacobian's entries that may be nonzero.
    width : int
        w.
    """
    plan = None if nonzeros is None else elimination.elimination_plan(nonzeros, width)
    if plan is None or plan.updates > MAX_UPDATES:
        body = ["def factor(a, rec):", "    return False", "", "",
                "def solve(a, rec, b):", "    pass  # never called: factor declines"]  # fmt: skip
    else:
        assert nonzeros is not None
        body = [*elimination.factor_source(plan, nonzeros), "", "",
                *elimination.solve_source(plan)]  # fmt: skip
    what = f"RODAS's iteration-matrix LU, w = {width}"
    return "\n".join([
        f'"""{what}, made by rled.sim.generated; do not edit."""',
        f"# built on {_fingerprint(None)}",
        "import math", "import numba",
        "from rled.sim.entries import FACTOR, SOLVE, Callback", "", "", *body, "", "",
        "_CALLBACKS = []", "", "",
        "def callbacks():",
        '    """factor and solve as C callbacks (compiled once, cached, typed once)."""',
        "    if not _CALLBACKS:",
        '        lu = numba.cfunc(FACTOR, cache=True, error_model="numpy")(factor)',
        '        lu_solve = numba.cfunc(SOLVE, cache=True, error_model="numpy")(solve)',
        "        _CALLBACKS.append((Callback(lu), Callback(lu_solve)))",
        "    return _CALLBACKS[0]", "",
    ])  # fmt: skip


#: The largest structured LU written out (multiply-adds of a factorisation); the
#: paper's arm needs 30.
MAX_UPDATES = 4_000


def _generic_kernels() -> list[str]:
    """A generic module's ``rhs`` and ``voltage`` over the law's loop kernels (the
    arrays rebuilt on the pointers) and a ``jac`` that is never called: the shared
    entries difference ``rhs`` for the Jacobian."""
    arrays = ("    ints = numba.carray(ints, (n_i,))", "    n = ints[0]",
              "    args = (numba.carray(p, (n_p,)), ints, numba.carray(work, (n_w,)),",
              "            numba.carray(mass, (n, n)))",
              "    y = numba.carray(y, (w,))")  # fmt: skip
    return [
        "", "", f"def rhs({_PARAMETERS}):", *arrays,
        "    _rhs(y, args, numba.carray(out, (w,)))", "", "",
        f"def jac({_PARAMETERS}):",
        "    pass  # never called: callbacks() says this module has no exact Jacobian", "", "",
        f"def voltage({_PARAMETERS}):", *arrays,
        "    _voltage(y, args, numba.carray(out, (n,)))",
        *_callbacks(exact=False),
    ]  # fmt: skip


def _head(law: LawKernel | None, what: str) -> list[str]:
    """The first lines of a kernel module of ``law`` (``None``: the shared entries)."""
    name = "every loop" if law is None else law.name
    return [
        f'"""{what} of {name}, made by rled.sim.generated; do not edit."""',
        f"# built on {_fingerprint(law)}",
        "import math", "import numba", "import numpy as np",
        "from rled.sim.entries import KERNEL, Callback, batch_of, call",
        "from rled.sim.kernels import loop_kernels",
    ]  # fmt: skip


def shared_source() -> str:
    """The Rosenbrock entry points every loop shares (:mod:`rled.sim.entries`): ``loop``,
    ``loops``, ``summaries``, ``voltages`` and ``sampled`` (the held plant's sampled
    loop, :func:`rled.sim.sampled_kernel.sampled_loop`), each taking the loop's
    callbacks last, one by one (``*callbacks()``: numba types a tuple of first-class
    functions with a note that they are experimental, on every call).  Compiled once per
    machine for every law and robot."""
    lines = ["from rled.sim import entries", "from rled.sim.sampled_kernel import sampled_loop"]
    sampled = ("sampled", ", ".join(sampled_kernel.ARGUMENTS[:-1]), "sampled_loop")
    for name, arguments, target in (*((n, a, f"entries.{n}") for n, a in _SHARED), sampled):
        lines += ["", "", '@numba.njit(cache=True, error_model="numpy")',
                  f"def {name}({arguments}, {_KERN}):",
                  f"    return {target}({arguments}, ({_KERN}))"]  # fmt: skip
    return "\n".join(_head(None, "RODAS entry points") + lines + [""])


#: The shared entry points of :mod:`rled.sim.entries` and their arguments.
_SHARED = (
    ("loop", "p, ints, y0, times, method, rtol, atol, h0, max_evaluations, divergence_limit, "
             "out, record, stats"),
    ("loops", "P, ints, Y0, times, method, rtol, atol, max_evaluations, divergence_limit, out, "
              "records, status, stats"),
    ("summaries", "P, ints, Y0, times, method, rtol, atol, max_evaluations, divergence_limit, "
                  "q_desired, band, results, records, status, stats"),
    ("voltages", "Y, P, ints, U"),
)  # fmt: skip

#: The callbacks of ``kern``, one argument each.
_KERN = "rhs, jac, voltage, exact, factor, solve"

#: The names of the shared entry points.
SHARED = (*(name for name, _ in _SHARED), "sampled")


def source(law: LawKernel, outputs: list[Any], jac: list[list[Any]], voltage: list[Any]) -> str:
    """The generated module of a loop of ``law``: ``rhs``, ``jac``, ``voltage`` as
    straight-line kernels (:func:`_function`), ``callbacks()`` for the shared entry
    points, and ``jacobian(y, p, out)``, ∂f/∂y at y for the parameter row p, for Python.

    Parameters
    ----------
    law : LawKernel
        The law traced.
    outputs : list
        Traced f(y), length w.
    jac : list of list
        Traced ∂f/∂y, w × w.
    voltage : list
        Traced applied voltage, length n.
    """
    w = len(outputs)
    entries = trace.nonzero_entries(jac)
    rhs = _function("rhs", outputs, [str(i) for i in range(w)])
    jacobian = _function("jac", [v for _, _, v in entries], [str(i * w + k) for i, k, _ in entries],
                         (f"    for k in range({w * w}):", "        out[k] = 0.0"))  # fmt: skip
    applied = _function("voltage", voltage, [str(j) for j in range(len(voltage))])
    tail = [
        *_callbacks(exact=True), "",
        "def jacobian(y, p, out):",
        '    """∂f/∂y (w, w) at y for the parameter row p, from Python."""',
        "    dummies = (np.zeros(1, np.int64), np.zeros(1), np.zeros((1, 1)))",
        "    call(callbacks()[1], y, (p, *dummies), out)", "",
    ]  # fmt: skip
    return "\n".join(_head(law, "Kernels generated for one loop structure") + rhs + jacobian
                     + applied + tail)  # fmt: skip


def generic_source(law: LawKernel) -> str:
    """The generic kernel module of ``law``: its loop (:func:`rled.sim.kernels.
    loop_kernels`) as kernels for the shared RODAS entries, which difference ``rhs`` for
    the Jacobian (:func:`_generic_kernels`), and ``lsoda_rhs``, ``lsoda_jacobian`` for
    LSODA (:func:`rled.sim.entries.batch_of`).

    Parameters
    ----------
    law : LawKernel
        The law.
    """
    module, attribute = law.name.split(":")
    lsoda = ", ".join(("y", "t", "P", "ints", "status", "limits", "out"))
    body = [
        f"from {module} import {attribute} as _law", "",
        "_rhs, _voltage = loop_kernels(_law)",
        *_generic_kernels(), "",
        "_batch_rhs, _batch_jacobian = batch_of(_rhs, _voltage)", "",
        '@numba.njit(cache=True, error_model="numpy")',
        f"def lsoda_rhs({lsoda}):", f"    return _batch_rhs({lsoda})", "", "",
        '@numba.njit(cache=True, error_model="numpy")',
        f"def lsoda_jacobian({lsoda}):", f"    return _batch_jacobian({lsoda})", "",
    ]  # fmt: skip
    return "\n".join(_head(law, "Generic kernels") + body)


def _fingerprint(law: LawKernel | None) -> str:
    """SHA-256 of the sources a kernel module of ``law`` compiles in (the model's and
    the law's kernels; for the shared entries, ``None``, the integrator, the methods'
    coefficients written into it, and the observers): part of its text, so an upgraded
    rled never loads a stale compiled copy (numba's cache checks only the file that
    holds the function, not what it calls)."""
    key = id(law)
    if key not in _FINGERPRINTS:
        shared = (entries, rosenbrock, tableaus, elimination, metrics_kernel, sampled_kernel,
                  control_sampled)  # fmt: skip
        model = (kernels, entries, rigid_body, plant, friction, linalg)
        sources = shared if law is None else (*model, *law_modules(law))
        text = b"".join(Path(m.__file__ or "").read_bytes() for m in sources)
        _FINGERPRINTS[key] = hashlib.sha256(text).hexdigest()[:16]
    return _FINGERPRINTS[key]


_FINGERPRINTS: dict[int, str] = {}
