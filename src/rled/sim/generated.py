"""The closed loop's right-hand side and Jacobian as generated straight-line code, per
loop structure (issue 16).

Every law's loop (:func:`rled.sim.kernels.loop_kernels`) gets a module of compiled
kernels, its *generic* kernels (:func:`generic_module`).  Its right-hand side costs about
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

RODAS (:mod:`rled.sim.rosenbrock`) then runs on them through one more module, the
entry points every loop shares (:func:`shared_module`, :mod:`rled.sim.entries`), to
which a module hands its kernels as callbacks (``callbacks()``): RODAS, its observers and
the metrics compile once per machine, and a new structure compiles only its own
kernels (measured: the first run of PID on the paper's arm 3.1 s, of PD + g 2.0 s,
against 27.6 s and 19.8 s when each module compiled the integrator with its kernels;
the runs are about 10 % slower, 2.2 against 2.0 ms a plant at rtol 1e-6, the price of
calls that cannot be inlined).  A loop the trace cannot
specialise (a finite driver limit, conditional integration, Coulomb friction that
varies between loops) keeps the generic kernels, and the run's
:class:`~rled.sim.trajectory.SolverStats` says which ran.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
import warnings
from pathlib import Path
from types import ModuleType, SimpleNamespace
from typing import Any

import numpy as np
from numba.core.errors import NumbaExperimentalFeatureWarning

from rled.control.protocol import LawKernel
from rled.core import linalg
from rled.core.errors import RLEDWarning
from rled.core.validation import FloatArray, IntArray
from rled.model import friction, rigid_body
from rled.sim import kernels, trace
from rled.sim.kernel_source import (
    SHARED,
    generic_source,
    law_modules,
    linear_source,
    shared_source,
    source,
)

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
    with trace.tracing([rigid_body, linalg, friction, *law_modules(law)]):
        rhs(y, (p, ints, work, mass), out)
    outputs = list(out)
    return outputs, trace.jacobian(outputs, width), list(work[n : 2 * n])


def shared_module() -> SimpleNamespace:
    """The shared entry points (:func:`rled.sim.kernel_source.shared_source`), written
    and imported once per process, compiled once per machine.  Each is called through
    :class:`_Quiet`."""
    if not _SHARED_MODULE:
        module = _cached(shared_source())
        names = {name: _Quiet(getattr(module, name)) for name in SHARED}
        _SHARED_MODULE.append(SimpleNamespace(**names))
    return _SHARED_MODULE[0]


def shared_compiled() -> bool:
    """Whether numba's cache on disk holds the shared entries (:func:`shared_module`),
    the build that makes the compiled path's first run slow (30-73 s measured on a fresh
    install, against seconds for a loop structure's own kernels): their module's index
    files are in the cache folder.  A cache numba cannot use (another numba, another
    CPU) reads as held; the path then compiles, as it does without this test."""
    path = _module_path(shared_source())
    return any((path.parent / "__pycache__").glob(f"{path.stem}.*.nbi"))


class _Quiet:
    """A numba dispatcher of the shared entries, called without
    numba's note that first-class functions are experimental (the CLI prints every
    warning; rled's tests run every entry point on every path against the reference
    path, which is what that note asks of a user).  Callers pass writable arrays: numba
    compiles an entry again for a read-only one (``test_generated`` checks one signature
    each)."""

    def __init__(self, entry: Any) -> None:
        self.entry = entry

    @property
    def signatures(self) -> list[Any]:
        """The signatures the dispatcher has compiled or loaded."""
        return list(self.entry.signatures)

    def __call__(self, *args: Any) -> Any:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", _NOTE, NumbaExperimentalFeatureWarning)
            return self.entry(*args)


_NOTE = "First-class function type feature is experimental"


_SHARED_MODULE: list[SimpleNamespace] = []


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


def linear_module(
    law: LawKernel | None = None, params: FloatArray | None = None, ints: IntArray | None = None,
    width: int = 0,
) -> ModuleType:  # fmt: skip
    """The module of RODAS's iteration-matrix LU (:func:`rled.sim.kernel_source.
    linear_source`) for the structure of these loops' traced Jacobian, or, called with
    no loops (the generic kernels, whose Jacobian is differenced), the one that
    declines; written and imported once per process, compiled once per machine, and
    shared by every loop structure with the same Jacobian structure.

    Parameters
    ----------
    law : LawKernel, optional
        The loops' law (they trace: :func:`loop_module` gave their kernels).
    params, ints : ndarray, optional
        Their rows and structure.
    width : int
        State size w.
    """
    key: tuple[Any, ...] | None = None
    found: tuple[Any, int] | None = None
    if law is not None and params is not None and ints is not None:
        key, found = _trace(law, params, ints, width)
        assert found is not None  # loop_module gave this structure's kernels
    if key not in _linear:  # the structure's plan is made once, not per batch
        nonzeros = None
        if found is not None:
            nonzeros = [(i, k) for i, k, _ in trace.nonzero_entries(found[0][1])]
        _linear[key] = _cached(linear_source(nonzeros, width))
    return _linear[key]


#: The LU modules by loop structure (``None``: the one that declines).
_linear: dict[tuple[Any, ...] | None, ModuleType] = {}
