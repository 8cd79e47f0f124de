"""The closed loop's right-hand side and Jacobian as generated straight-line code, per
loop structure (issue 16).

Every law's loop (:func:`rled.sim.kernels.loop_kernels`) gets a module of compiled entry
points, its *generic* kernels (:func:`generic_module`).  Its right-hand side costs about
0.7 µs a call, of which 0.15 µs is arithmetic: the rest is numba reference-counting the
array views it cuts from the parameter row on every call.  Here the same function is
also traced once per loop structure
(:mod:`rled.sim.trace`): the joints' loops and the robot's Fourier terms unroll, what is
zero or infinite in every loop of the batch (absent friction, absent limits) folds
away, and the parameters stay reads ``p[k]`` of the row, so one compiled kernel serves
every plant of a box and every gain set of a search.  The exact Jacobian comes from the
same trace by forward-mode differentiation.  Both are written to a module in rled's
cache directory (``$RLED_CACHE_DIR``, else ``$XDG_CACHE_HOME/rled`` or
``~/.cache/rled``), named by the hash of its source, and compiled by numba with
``cache=True``: a structure (and a law's generic module) compiles once per machine.
Where that folder cannot be written, a warning says so and the modules are compiled in
a temporary folder, again in each process.

RODAS (:mod:`rled.sim.rosenbrock`) then runs on them; a loop the trace cannot
specialise (a finite driver limit, conditional integration, Coulomb friction that
varies between loops) keeps the generic kernels, and the run's
:class:`~rled.sim.trajectory.SolverStats` says which ran.
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import os
import sys
import tempfile
import warnings
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from rled.control import sampled as control_sampled
from rled.control.protocol import LawKernel
from rled.core import linalg
from rled.core.errors import RLEDWarning
from rled.core.validation import FloatArray, IntArray
from rled.model import friction, plant, rigid_body
from rled.sim import entries, kernels, metrics_kernel, rosenbrock, sampled_kernel, trace

#: Largest trace (nodes of f, ∂f/∂y and the voltage) generated unless asked for
#: (``simulation.kernel = "generated"``).  Beyond it the Jacobian's straight-line code
#: takes about a minute to compile, once (measured: the UR5's 22,404 nodes, 26,000
#: lines, 49-71 s, 0.6 GB), and by default the generic kernels serve instead.
MAX_NODES = 5_000

_loaded: dict[str, ModuleType] = {}
_traces: dict[tuple[Any, ...], tuple[Any, int] | None] = {}
_kernels: dict[tuple[Any, ...], ModuleType | None] = {}
_generic: dict[int, ModuleType] = {}


def cache_dir() -> Path:
    """Where generated kernels and numba's cache of them live."""
    root = os.environ.get("RLED_CACHE_DIR")
    if root:
        return Path(root)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "rled"


def bound_entries(params: FloatArray) -> dict[int, float]:
    """The parameter entries that are 0 or ±inf in every row: the trace binds them.

    Parameters
    ----------
    params : ndarray, shape (S, p)
        The loops' rows (:class:`rled.sim.packing.CompiledModel`).
    """
    first = params[0]
    same = np.all(params == first, axis=0)
    fixed = same & ((first == 0.0) | np.isinf(first))
    return {int(k): float(first[k]) for k in np.flatnonzero(fixed)}


def traced_loop(
    law: LawKernel, ints: IntArray, n_params: int, bound: dict[int, float], width: int
) -> tuple[list[Any], list[list[Any]], list[Any]]:
    """f(y) of the loop of ``law`` (:func:`rled.sim.kernels.loop_kernels`), ∂f/∂y and the
    applied voltage (the kernel's own, which it leaves in its scratch), traced.

    Parameters
    ----------
    law : LawKernel
        The law's kernels.
    ints : ndarray, int
        The loop structure.
    n_params : int
        Length of a parameter row.
    bound : dict
        Entries of the row known when tracing (:func:`bound_entries`).
    width : int
        State size w.

    Raises
    ------
    rled.sim.trace.UntraceableError
        The kernel branches on a value that is not known.
    """
    graph = trace.Graph()
    y = graph.inputs("y", width)
    p = graph.inputs("p", n_params)
    for k, v in bound.items():
        p[k] = v
    n = int(ints[0])
    work = np.zeros(kernels.work_size(ints), dtype=object)
    mass = np.zeros((n, n), dtype=object)
    out = np.zeros(width, dtype=object)
    rhs, _ = kernels.loop_kernels(law)
    with trace.tracing([rigid_body, linalg, friction, *_law_modules(law)]):
        rhs(y, (p, ints, work, mass), out)
    outputs = list(out)
    return outputs, trace.jacobian(outputs, width), list(work[n : 2 * n])


def _law_modules(law: LawKernel) -> list[ModuleType]:
    """The modules of ``law``'s functions (their ``math`` is traced too)."""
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


def _function(
    name: str, values: list[Any], targets: list[str], preamble: tuple[str, ...] = ()
) -> list[str]:
    """A compiled ``name(y, args, out)`` that runs ``preamble``, then writes ``values`` to
    ``out[target]``.  Compiled and cached on its own, not inlined into each entry point:
    a large loop's Jacobian (the UR5's 26,000 lines) then compiles once, not once per
    entry (measured: 77 s for a second entry inlined, 11 s calling it)."""
    head = ["", "", '@numba.njit(cache=True, error_model="numpy")', f"def {name}(y, args, out):",
            "    p = args[0]", *preamble]  # fmt: skip
    body = [f"    out[{t}] = {_expr(v)}" for t, v in zip(targets, values, strict=True)]
    return head + _lines(values) + body


def _entries(held: bool) -> list[str]:
    """The compiled entry points of a kernel module, over its ``rhs``, ``voltage`` and
    ``_integrate``: ``loop``, ``batch``, ``summaries`` and ``voltages`` (the factories of
    :mod:`rled.sim.kernels`), and ``sampled`` for the held plant
    (:func:`rled.sim.sampled_kernel.sampled_of`)."""
    sampled = [
        "", "", "_sampled = sampled_of(_integrate, voltage)", "", "",
        '@numba.njit(cache=True, error_model="numpy")',
        f"def sampled({', '.join(sampled_kernel.ARGUMENTS)}):",
        f"    return _sampled({', '.join(sampled_kernel.ARGUMENTS)})",
    ]  # fmt: skip
    return [
        "", "", "_loop, _loops = loop_of(_integrate), loops_of(_integrate)",
        "_summaries = summaries_of(_integrate, voltage)", "", "",
        '@numba.njit(cache=True, error_model="numpy")',
        "def loop(p, ints, y0, times, rtol, atol, h0, max_evaluations, divergence_limit, out,",
        "         record, stats):",
        "    return _loop(p, ints, y0, times, rtol, atol, h0, max_evaluations,",
        "                 divergence_limit, out, record, stats)", "", "",
        '@numba.njit(cache=True, error_model="numpy")',
        "def batch(P, ints, Y0, times, rtol, atol, max_evaluations, divergence_limit, out,",
        "          records, status, stats):",
        "    _loops(P, ints, Y0, times, rtol, atol, max_evaluations, divergence_limit, out,",
        "           records, status, stats)", "", "",
        '@numba.njit(cache=True, error_model="numpy")',
        "def summaries(P, ints, Y0, times, rtol, atol, max_evaluations, divergence_limit,",
        "              q_desired, band, results, records, status, stats):",
        "    _summaries(P, ints, Y0, times, rtol, atol, max_evaluations, divergence_limit,",
        "               q_desired, band, results, records, status, stats)", "", "",
        '@numba.njit(cache=True, error_model="numpy")',
        "def voltages(Y, P, ints, U):",
        "    for s in range(P.shape[0]):",
        "        args = (P[s], ints)",
        "        for k in range(Y.shape[1]):",
        "            voltage(Y[s, k], args, U[s, k])",
        *(sampled if held else []), "",
    ]  # fmt: skip


def _head(law: LawKernel, what: str) -> list[str]:
    """The first lines of a kernel module of ``law``."""
    return [
        f'"""{what} of {law.name}, made by rled.sim.generated; do not edit."""',
        f"# built on {_fingerprint(law)}",
        "import math", "import numba", "import numpy as np",
        "from rled.sim.entries import batch_of, loop_of, loops_of, peaks_of, summaries_of",
        "from rled.sim.kernels import loop_kernels",
        "from rled.sim.rosenbrock import make_integrator",
        "from rled.sim.sampled_kernel import sampled_of",
    ]  # fmt: skip


def source(law: LawKernel, outputs: list[Any], jac: list[list[Any]], voltage: list[Any]) -> str:
    """The generated module of a loop of ``law``: ``rhs``, ``jac``, ``voltage`` as
    straight-line code, the entry points of :func:`_entries` and ``jacobian(y, p, out)``,
    ∂f/∂y at y for the parameter row p.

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
    entries = [(i, k, v) for i, row in enumerate(jac) for k, v in enumerate(row)
               if not (not isinstance(v, trace.Node) and float(v) == 0.0)]  # fmt: skip
    rhs = _function("rhs", outputs, [str(i) for i in range(w)])
    jacobian = _function("jac", [v for _, _, v in entries], [f"{i}, {k}" for i, k, _ in entries],
                         ("    out[:, :] = 0.0",))  # fmt: skip
    applied = _function("voltage", voltage, [str(j) for j in range(len(voltage))])
    tail = [
        "", "", "_integrate = make_integrator(rhs, peaks_of(voltage), jac)",
        *_entries(law is kernels.HELD), "",
        '@numba.njit(cache=True, error_model="numpy")',
        "def jacobian(y, p, out):",
        "    jac(y, (p,), out)", "",
    ]  # fmt: skip
    return "\n".join(_head(law, "Kernels generated for one loop structure") + rhs + jacobian
                     + applied + tail)  # fmt: skip


def generic_source(law: LawKernel) -> str:
    """The generic kernel module of ``law``: its loop (:func:`rled.sim.kernels.
    loop_kernels`) under RODAS with a forward-difference Jacobian (the entry points of
    :func:`_entries`), and ``lsoda_rhs``, ``lsoda_jacobian`` for LSODA
    (:func:`rled.sim.entries.batch_of`).

    Parameters
    ----------
    law : LawKernel
        The law.
    """
    module, attribute = law.name.split(":")
    lsoda = ", ".join(("y", "t", "P", "ints", "status", "limits", "out"))
    body = [
        f"from {module} import {attribute} as _law", "",
        "rhs, voltage = loop_kernels(_law)",
        "_integrate = make_integrator(rhs, peaks_of(voltage))",
        "_batch_rhs, _batch_jacobian = batch_of(rhs)",
        *_entries(law is kernels.HELD), "",
        '@numba.njit(cache=True, error_model="numpy")',
        f"def lsoda_rhs({lsoda}):", f"    return _batch_rhs({lsoda})", "", "",
        '@numba.njit(cache=True, error_model="numpy")',
        f"def lsoda_jacobian({lsoda}):", f"    return _batch_jacobian({lsoda})", "",
    ]  # fmt: skip
    return "\n".join(_head(law, "Generic kernels") + body)


def _fingerprint(law: LawKernel) -> str:
    """SHA-256 of the sources a kernel module of ``law`` compiles in (the model's and
    the law's kernels, the integrator, the observers): part of its text, so an upgraded
    rled never loads a stale compiled copy (numba's cache checks only the file that
    holds the function, not what it calls)."""
    key = id(law)
    if key not in _FINGERPRINTS:
        sources = (kernels, entries, rosenbrock, metrics_kernel, sampled_kernel, control_sampled,
                   rigid_body, plant, friction, linalg, *_law_modules(law))  # fmt: skip
        text = b"".join(Path(m.__file__ or "").read_bytes() for m in sources)
        _FINGERPRINTS[key] = hashlib.sha256(text).hexdigest()[:16]
    return _FINGERPRINTS[key]


_FINGERPRINTS: dict[int, str] = {}


def _load(text: str, folder: Path) -> ModuleType:
    """Write ``text`` to ``folder`` (atomically, named by its hash) and import it."""
    path = _module_path(text, folder)
    digest = path.stem.removeprefix("loop_")
    if digest in _loaded:
        return _loaded[digest]
    folder.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    name = f"rled_generated_{digest}"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    _loaded[digest] = module
    return module


def _module_path(text: str, folder: Path | None = None) -> Path:
    """Where the generated module ``text`` is cached (named by its hash)."""
    folder = cache_dir() / "kernels" if folder is None else folder
    return folder / f"loop_{hashlib.sha256(text.encode()).hexdigest()[:20]}.py"


def _cached(text: str) -> ModuleType:
    """:func:`_load` into the cache directory; where it cannot be written, a warning,
    and a temporary folder for this process (its kernels compile again next time)."""
    try:
        return _load(text, cache_dir() / "kernels")
    except OSError as exc:
        if not _FALLBACK:
            warnings.warn(
                f"cannot write the compiled kernels to {cache_dir() / 'kernels'} "
                f"({exc.strerror or exc}); set RLED_CACHE_DIR to a writable folder. They "
                "are compiled into a temporary folder, again in every process",
                RLEDWarning,
                stacklevel=3,
            )
            _FALLBACK.append(Path(tempfile.mkdtemp(prefix="rled-kernels-")))
        return _load(text, _FALLBACK[0])


_FALLBACK: list[Path] = []


def generic_module(law: LawKernel) -> ModuleType:
    """The generic kernel module of ``law`` (:func:`generic_source`), written and
    imported once per process, compiled once per machine.

    Parameters
    ----------
    law : LawKernel
        The law.
    """
    if id(law) not in _generic:
        _generic[id(law)] = _cached(generic_source(law))
    return _generic[id(law)]


def _trace(
    law: LawKernel, params: FloatArray, ints: IntArray, width: int
) -> tuple[tuple[Any, ...], tuple[Any, int] | None]:
    """The structure's key and its trace with its live node count (None: untraceable),
    traced once per structure."""
    bound = bound_entries(params)
    key = (law.name, ints.tobytes(), params.shape[1], tuple(sorted(bound.items())), width)
    if key not in _traces:
        try:
            traced = traced_loop(law, ints, params.shape[1], bound, width)
        except trace.UntraceableError:
            _traces[key] = None
        else:
            outputs, jac, voltage = traced
            wanted = outputs + [v for row in jac for v in row] + voltage
            _traces[key] = (traced, len(trace.live(wanted)))
    return key, _traces[key]


def traceable(law: LawKernel, params: FloatArray, ints: IntArray, width: int) -> bool:
    """Whether these loops trace (no branch on the state, such as a supply limit).

    Parameters
    ----------
    law : LawKernel
        The loops' law.
    params, ints : ndarray
        The loops' rows and structure.
    width : int
        State size w.
    """
    return _trace(law, params, ints, width)[1] is not None


def loop_module(
    law: LawKernel, params: FloatArray, ints: IntArray, width: int, *, any_size: bool = False
) -> ModuleType | None:
    """The generated module for these loops (:func:`source`), or ``None`` where the loop
    does not trace or (unless ``any_size``) its trace exceeds :data:`MAX_NODES`.

    Parameters
    ----------
    law : LawKernel
        The loops' law.
    params : ndarray, shape (S, p)
        The loops' rows.
    ints : ndarray, int
        Their structure.
    width : int
        State size w.
    any_size : bool
        Generate a trace of any size (a large one compiles for about a minute, once).
    """
    key, found = _trace(law, params, ints, width)
    if found is None or not (any_size or found[1] <= MAX_NODES):
        return None
    if key not in _kernels:
        text = source(law, *found[0])
        path = _module_path(text)
        if found[1] > MAX_NODES and not path.exists():
            warnings.warn(
                f"generating the kernels of a loop of {found[1]:,} trace nodes "
                '(simulation.kernel = "generated"); numba compiles them once, about a '
                f"minute for 20,000 nodes, then later runs load them from {path.parent}",
                RLEDWarning,
                stacklevel=2,
            )
        _kernels[key] = _cached(text)
    return _kernels[key]
