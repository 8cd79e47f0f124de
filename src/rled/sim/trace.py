"""Straight-line code from the model's own loop-form kernels, and its exact Jacobian.

The compiled closed loop (:func:`rled.sim.kernels.loop_kernels`) is written once, in loop
form over arrays.  Run in Python on arrays of :class:`Node` values, the same function
records every scalar operation it performs: loops over joints and over the robot's
Fourier terms unroll, and what is known when tracing (the robot's term structure, and
any parameter entry that is zero or infinite in every loop: absent friction, absent
limits) folds away, so that only the non-zero terms remain.  Equal subexpressions are
shared (hash-consing).  The Jacobian follows from the recorded graph by forward-mode
differentiation (each operation's derivative rule), so it is derived from the same
definition, not written by hand.

A comparison that the trace cannot decide (a finite driver limit, say) raises
:class:`UntraceableError`; the caller then keeps the generic kernel.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np


class UntraceableError(Exception):
    """The kernel branches on a value the trace does not know."""


class Graph:
    """The recorded operations: nodes by their (op, arguments) key, in creation order."""

    def __init__(self) -> None:
        self.nodes: dict[tuple[Any, ...], Node] = {}

    def node(self, op: str, *args: Any) -> Node | float:
        """The node of ``op`` on ``args`` (Nodes or floats), folded or shared if it can be."""
        if all(not isinstance(a, Node) for a in args) and op in FOLD:
            return float(FOLD[op](*args))
        simple = _simplify(op, args)
        if simple is not None:
            return simple
        key = (op, *(("n", a.index) if isinstance(a, Node) else ("c", a) for a in args))
        found = self.nodes.get(key)
        if found is None:
            found = Node(self, op, args, len(self.nodes))
            self.nodes[key] = found
        return found

    def inputs(self, op: str, count: int) -> np.ndarray:
        """An object array of ``count`` input nodes ``op``[k] (``"y"`` or ``"p"``)."""
        out = np.empty(count, dtype=object)
        for k in range(count):
            out[k] = self.node(op, k)
        return out


FOLD: dict[str, Callable[..., float]] = {
    "add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
    "div": lambda a, b: a / b, "neg": lambda a: -a, "cos": math.cos, "sin": math.sin,
    "sqrt": math.sqrt, "tanh": math.tanh, "abs": abs,
}  # fmt: skip


def _simplify(op: str, args: tuple[Any, ...]) -> Node | float | None:
    """x + 0, x − 0, 0 − x, x · 0, x · 1, x / 1, 0 / x (values are finite)."""
    a = args[0]
    b = args[1] if len(args) > 1 else None
    if op == "add":
        return b if _is(a, 0.0) else a if _is(b, 0.0) else None
    if op == "sub":
        if _is(b, 0.0):
            return a  # type: ignore[no-any-return]
        return b.graph.node("neg", b) if _is(a, 0.0) and isinstance(b, Node) else None
    if op == "mul":
        if _is(a, 0.0) or _is(b, 0.0):
            return 0.0
        return b if _is(a, 1.0) else a if _is(b, 1.0) else None
    if op == "div":
        return 0.0 if _is(a, 0.0) else a if _is(b, 1.0) else None
    return None


def _is(x: Any, value: float) -> bool:
    return not isinstance(x, Node) and float(x) == value


class Node:
    """One recorded scalar: an input (``y``[k], ``p``[k]) or an operation on others."""

    __slots__ = ("args", "graph", "index", "op")
    __array_ufunc__ = None  # numpy scalars defer to the reflected operators below

    def __init__(self, graph: Graph, op: str, args: tuple[Any, ...], index: int) -> None:
        self.graph, self.op, self.args, self.index = graph, op, args, index

    def _op(self, op: str, *args: Any) -> Node | float:
        return self.graph.node(op, *(a if isinstance(a, Node) else float(a) for a in args))

    def __add__(self, o: Any) -> Node | float:
        return self._op("add", self, o)

    def __radd__(self, o: Any) -> Node | float:
        return self._op("add", o, self)

    def __sub__(self, o: Any) -> Node | float:
        return self._op("sub", self, o)

    def __rsub__(self, o: Any) -> Node | float:
        return self._op("sub", o, self)

    def __mul__(self, o: Any) -> Node | float:
        return self._op("mul", self, o)

    def __rmul__(self, o: Any) -> Node | float:
        return self._op("mul", o, self)

    def __truediv__(self, o: Any) -> Node | float:
        return self._op("div", self, o)

    def __rtruediv__(self, o: Any) -> Node | float:
        return self._op("div", o, self)

    def __neg__(self) -> Node | float:
        return self._op("neg", self)

    def __pos__(self) -> Node:
        return self

    def __abs__(self) -> Node | float:
        return self._op("abs", self)

    # A comparison is decided only against ±inf (a finite value against an absent limit).
    def _against(self, o: Any, below: bool, strict: bool) -> bool:
        if isinstance(o, Node) or not math.isinf(float(o)):
            raise UntraceableError("a comparison of a traced value")
        return below == (float(o) > 0)

    def __lt__(self, o: Any) -> bool:
        return self._against(o, True, True)

    def __le__(self, o: Any) -> bool:
        return self._against(o, True, False)

    def __gt__(self, o: Any) -> bool:
        return self._against(o, False, True)

    def __ge__(self, o: Any) -> bool:
        return self._against(o, False, False)

    def __bool__(self) -> bool:
        raise UntraceableError("a branch on a traced value")

    def __float__(self) -> float:
        raise UntraceableError("a traced value used as a number")

    __hash__ = object.__hash__


#: The ``math`` functions the kernels call that a trace records (each has a rule in
#: :func:`_partials`).
RECORDED = ("cos", "sin", "sqrt", "tanh")


class _Math:
    """``math`` for the kernels while tracing: the :data:`RECORDED` functions record a
    node on a traced value; everything else is ``math``'s own."""

    def __getattr__(self, name: str) -> Any:
        if name not in RECORDED:
            return getattr(math, name)

        def record(x: Any) -> Any:
            return x.graph.node(name, x) if isinstance(x, Node) else FOLD[name](x)

        return record


@contextmanager
def tracing(modules: Sequence[Any]) -> Iterator[None]:
    """Within: each module's ``math`` records nodes, so the kernels run on :class:`Node`
    values.

    Parameters
    ----------
    modules : sequence of modules
        Modules whose kernels call ``math`` (others are left alone).
    """
    saved_math = [(m, m.math) for m in modules if hasattr(m, "math")]
    try:
        for m, _ in saved_math:
            m.math = _Math()
        yield
    finally:
        for m, f in saved_math:
            m.math = f


#: Derivative rules: op -> (args, d op / d arg_k) as a function of the node's arguments.
def _partials(node: Node) -> list[Any]:
    g, a = node.graph, node.args
    x = a[0]
    if node.op == "add":
        return [1.0, 1.0]
    if node.op == "sub":
        return [1.0, -1.0]
    if node.op == "mul":
        return [a[1], x]
    if node.op == "div":
        return [g.node("div", 1.0, a[1]), g.node("neg", g.node("div", node, a[1]))]
    if node.op == "neg":
        return [-1.0]
    if node.op == "cos":
        return [g.node("neg", g.node("sin", x))]
    if node.op == "sin":
        return [g.node("cos", x)]
    if node.op == "sqrt":
        return [g.node("div", 0.5, node)]
    if node.op == "tanh":
        return [g.node("sub", 1.0, g.node("mul", node, node))]
    raise UntraceableError(f"no derivative rule for {node.op}")


def jacobian(outputs: Sequence[Any], width: int) -> list[list[Any]]:
    """∂outputs/∂y (len(outputs) × width) by forward-mode differentiation of the graph;
    entries are Nodes or floats (exact zeros where an output does not depend on y_k).

    Parameters
    ----------
    outputs : sequence of Node or float
        The traced outputs.
    width : int
        Number of inputs ``y``.
    """
    graph: Graph | None = next((o.graph for o in outputs if isinstance(o, Node)), None)
    grads: dict[int, dict[int, Any]] = {}
    for node in live(outputs):
        if node.op == "y":
            grads[node.index] = {node.args[0]: 1.0}
            continue
        if node.op == "p":
            grads[node.index] = {}
            continue
        assert graph is not None
        acc: dict[int, Any] = {}
        for arg, partial in zip(node.args, _partials(node), strict=True):
            if not isinstance(arg, Node):
                continue
            for k, d in grads[arg.index].items():
                term = graph.node("mul", partial, d)
                acc[k] = graph.node("add", acc[k], term) if k in acc else term
        grads[node.index] = acc
    return [
        [grads[o.index].get(k, 0.0) if isinstance(o, Node) else 0.0 for k in range(width)]
        for o in outputs
    ]


def nonzero_entries(jac: list[list[Any]]) -> list[tuple[int, int, Any]]:
    """The entries of a traced Jacobian (:func:`jacobian`) that are not exact zeros, as
    (row, column, value): where it may be nonzero for some y.

    Parameters
    ----------
    jac : list of list of Node or float
        ∂outputs/∂y.
    """
    return [(i, k, v) for i, row in enumerate(jac) for k, v in enumerate(row)
            if isinstance(v, Node) or float(v) != 0.0]  # fmt: skip


def live(outputs: Sequence[Any]) -> list[Node]:
    """The nodes the outputs depend on, in a topological order (by creation).

    Parameters
    ----------
    outputs : sequence of Node or float
        The values wanted.
    """
    seen: dict[int, Node] = {}
    stack = [o for o in outputs if isinstance(o, Node)]
    while stack:
        node = stack.pop()
        if node.index in seen:
            continue
        seen[node.index] = node
        stack.extend(a for a in node.args if isinstance(a, Node))
    return [seen[k] for k in sorted(seen)]
