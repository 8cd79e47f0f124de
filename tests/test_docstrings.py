"""Every parameter of rled's public API is documented (numpydoc), as python-control checks.

The public API is ``rled.__all__``: its functions, its classes' constructors, and the
public methods those classes define (a method with no docstring of its own is read with
the docstring it inherits).  A parameter counts as documented when the
docstring's ``Parameters`` section (``Attributes`` for a record) names it, alone or in a
group such as ``q, dq : ndarray``.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
from collections.abc import Callable, Iterator
from typing import Any

import pytest

import rled

_SECTION = re.compile(
    r"^\s*(Parameters|Attributes)\s*\n\s*-{3,}\s*\n(.*?)(?=^\s*\S[^\n]*\n\s*-{3,}|\Z)",
    re.M | re.S,
)


def documented(doc: str | None) -> set[str]:
    """Names listed in the Parameters / Attributes sections of a numpydoc docstring."""
    names: set[str] = set()
    for match in _SECTION.finditer(inspect.cleandoc(doc or "")):
        block = match.group(2)
        rows = [row for row in block.splitlines() if row.strip()]
        indent = min((len(row) - len(row.lstrip()) for row in rows), default=0)
        for line in block.splitlines():
            if line.strip() and len(line) - len(line.lstrip()) == indent:
                head = line.split(":", 1)[0]
                names |= {n.strip().lstrip("*") for n in head.split(",") if n.strip()}
    return names


def parameters(fn: Callable[..., Any]) -> list[str]:
    """The parameters a caller can pass (no self/cls, no *args/**kwargs)."""
    out = []
    for p in inspect.signature(fn).parameters.values():
        if p.name in ("self", "cls") or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        out.append(p.name)
    return out


def _public_callables() -> Iterator[tuple[str, Callable[..., Any], str | None]]:
    for name in rled.__all__:
        obj = getattr(rled, name)
        if inspect.isfunction(obj):
            yield name, obj, obj.__doc__
        elif inspect.isclass(obj) and obj.__module__.startswith("rled"):
            if issubclass(obj, Exception) or getattr(obj, "_is_protocol", False):
                continue
            init = obj.__init__
            if dataclasses.is_dataclass(obj) or "__init__" in vars(obj):
                yield f"{name}()", init, obj.__doc__
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                fn = member.__func__ if isinstance(member, classmethod | staticmethod) else member
                if inspect.isfunction(fn):
                    # a method without a docstring of its own inherits its base's (as Sphinx's
                    # autodoc does): inspect.getdoc looks it up along the MRO
                    yield f"{name}.{attr}", fn, inspect.getdoc(getattr(obj, attr))


CASES = sorted(_public_callables(), key=lambda c: c[0])


def test_the_parser_reads_numpydoc() -> None:
    doc = """Summary.

    Parameters
    ----------
    a : float
        First.
    b, c : ndarray, shape (n,)
        Grouped.
    d : int
        Last.

    Returns
    -------
    x : float
        Not a parameter.
    """
    assert documented(doc) == {"a", "b", "c", "d"}


@pytest.mark.parametrize(("name", "fn", "doc"), CASES, ids=[c[0] for c in CASES])
def test_every_parameter_is_documented(name: str, fn: Callable[..., Any], doc: str | None) -> None:
    missing = [p for p in parameters(fn) if p not in documented(doc)]
    assert not missing, f"{name}: undocumented parameter(s) {missing}"
