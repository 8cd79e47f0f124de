"""Small validators shared by the parameter dataclasses.

Each check happens once, at the public edge (the dataclass ``__post_init__``); the
numerical kernels trust their inputs.  Messages follow one pattern: the name of the
argument or scenario key, what was expected, and what was found, e.g.
``motors.resistance must have 2 positive entries, one per joint; got [-2.3, 1.2]``.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rled.core.errors import ParameterError, ScenarioError

FloatArray = NDArray[np.float64]
#: Index arrays (column and line numbers).
IntArray = NDArray[np.intp]

#: Largest magnitude accepted for any physical parameter, gain or setting: beyond it the
#: products the model forms (m l², K_m R⁻¹ K̄_P, ...) lose all meaning or overflow.
MAX_MAGNITUDE = 1e12


#: A decimal number as a person writes one in a file or on a command line: no digit
#: separators (Python's float() reads "1_0" as 10), hexadecimal, or words.
NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")


def parse_number(text: str) -> float:
    """The decimal number ``text`` (surrounding blanks allowed) as a float.

    Raises
    ------
    ValueError
        ``text`` is not a decimal number: "nan", "inf", "1_0" and "0x10" are not.
    """
    stripped = text.strip()
    if not NUMBER.fullmatch(stripped):
        raise ValueError(f"not a decimal number: {text!r}")
    return float(stripped)


def _show(value: Any) -> str:
    """Render a user value compactly for an error message."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    return repr(value)


def vector(
    name: str,
    value: Any,
    *,
    length: int | None = None,
    sign: str = "positive",
    per: str = "one per joint",
) -> FloatArray:
    """Return ``value`` as a read-only float vector, or raise :class:`ParameterError`.

    Parameters
    ----------
    name : str
        The argument or scenario key named in the message.
    value : array_like, shape (length,)
        The user's value: a sequence of real numbers (booleans are refused).
    length : int, optional
        Required number of entries; ``None`` accepts any non-zero length.
    sign : {"positive", "nonnegative", "finite"}
        The sign every entry must have.  Every entry must be finite in all cases.
    per : str
        What each entry stands for, used in the message ("one per joint").

    Returns
    -------
    ndarray, shape (length,)
        A new, non-writeable float64 array.
    """
    word = {"positive": "positive", "nonnegative": "non-negative", "finite": "finite"}[sign]

    def refused(note: str = "") -> ParameterError:  # the message, built only when needed
        count = "" if length is None else f"{length} "
        return ParameterError(f"{name} must have {count}{word} entries, {per}; got "
                              f"{_show(value)}{note}")  # fmt: skip

    if isinstance(value, np.ndarray) and value.dtype == np.float64 and value.ndim == 1:
        arr = value.copy()  # already real numbers: the per-entry type check has nothing to do
    else:
        if isinstance(value, str | bytes) or not _is_sequence(value):
            raise refused()
        items = list(value)
        if not items or any(
            isinstance(v, bool) or not isinstance(v, int | float | np.number) for v in items
        ):
            raise refused()
        try:
            arr = np.array(items, dtype=np.float64)
        except OverflowError:  # an integer too large for a float
            raise refused(f" (magnitudes up to {MAX_MAGNITUDE:g})") from None
    if (length is not None and arr.shape != (length,)) or arr.size == 0:
        raise refused()
    lo, hi = float(arr.min()), float(arr.max())  # NaN propagates, and fails every test
    signed = 0.0 < lo if sign == "positive" else (0.0 <= lo if sign == "nonnegative" else True)
    if not (-MAX_MAGNITUDE <= lo and hi <= MAX_MAGNITUDE and signed):
        if not np.isfinite(arr).all():
            raise refused()
        if (np.abs(arr) > MAX_MAGNITUDE).any():
            raise refused(f" (magnitudes up to {MAX_MAGNITUDE:g})")
        raise refused()
    arr.setflags(write=False)
    return arr


#: How a message names each sign a number may be required to have.
SIGN_WORDS = {"positive": "a positive", "nonnegative": "a non-negative", "finite": "a finite"}


def scalar(name: str, value: Any, *, sign: str = "positive") -> float:
    """Return ``value`` as a finite float of the given sign, or raise :class:`ParameterError`.

    Parameters
    ----------
    name : str
        The argument or scenario key named in the message.
    value : float
        The user's value (booleans are refused).
    sign : {"positive", "nonnegative", "finite"}
        The sign the value must have.
    """
    message = f"{name} must be {SIGN_WORDS[sign]} number; got {_show(value)}"
    if isinstance(value, bool) or not isinstance(value, int | float | np.number):
        raise ParameterError(message)
    try:
        out = float(value)
    except OverflowError:  # an integer too large for a float
        raise ParameterError(message + f" (magnitudes up to {MAX_MAGNITUDE:g})") from None
    if not math.isfinite(out):
        raise ParameterError(message)
    if abs(out) > MAX_MAGNITUDE:
        raise ParameterError(message + f" (magnitudes up to {MAX_MAGNITUDE:g})")
    if (sign == "positive" and out <= 0) or (sign == "nonnegative" and out < 0):
        raise ParameterError(message)
    return out


def comma_list(name: str, text: str) -> list[str]:
    """The entries of a comma-separated list given on the command line, each stripped
    (none for a blank text), or :class:`ParameterError`: an empty entry (``0,,0.1``) or
    one given twice (``pd,pd``) is refused, naming the option, rather than dropped or run
    twice.

    Parameters
    ----------
    name : str
        The option, for messages ("--controllers").
    text : str
        The list, for example "proposition1,pid".
    """
    if not text.strip():
        return []  # nothing given: the caller says what at least one entry is
    entries = [e.strip() for e in text.split(",")]
    if "" in entries:
        raise ParameterError(f"{name} has an empty entry; got {text!r}")
    twice = sorted({e for e in entries if entries.count(e) > 1})
    if twice:
        raise ParameterError(f"{name} names {', '.join(map(repr, twice))} more than once")
    return entries


def suggest(word: object, choices: Any) -> str:
    """ " (did you mean 'x'?)" for the closest of ``choices``, or "".

    Parameters
    ----------
    word : object
        What the user wrote.
    choices : iterable of str
        The known words.
    """
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.5)
    return f" (did you mean {close[0]!r}?)" if close else ""


def whole_multiple(longer: float, shorter: float) -> int:
    """``longer / shorter`` where it is a whole number of at least 1 (to 1e-9 of the
    ratio, or of 1 below it), else 0: how many sample periods fit in an interval.

    Parameters
    ----------
    longer, shorter : float
        Two positive durations [s].
    """
    ratio = longer / shorter
    k = round(ratio)
    return k if k >= 1 and abs(ratio - k) <= 1e-9 * max(1.0, ratio) else 0


def integer(name: str, value: Any, *, low: int = 1) -> int:
    """Return ``value`` if it is an integer ≥ ``low`` (booleans refused), else raise.

    Parameters
    ----------
    name : str
        The argument or scenario key named in the message.
    value : int
        The user's value.
    low : int
        Smallest accepted value (1: "a positive integer", 0: "a non-negative integer").
    """
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        word = {1: "a positive", 0: "a non-negative"}.get(low, f"an integer ≥ {low}, i.e. a")
        raise ParameterError(f"{name} must be {word} integer; got {_show(value)}")
    return int(value)


def positive_integer(name: str, value: Any) -> int:
    """:func:`integer` with ``low = 1``.

    Parameters
    ----------
    name : str
        The argument or scenario key named in the message.
    value : int
        The user's value.
    """
    return integer(name, value, low=1)


def choice(name: str, value: Any, choices: Sequence[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise :class:`ParameterError`.

    Parameters
    ----------
    name : str
        The argument or scenario key named in the message.
    value : str
        The user's value.
    choices : sequence of str
        The accepted values, quoted in the message.
    """
    if not isinstance(value, str) or value not in choices:
        raise ParameterError(
            f"{name} must be one of {', '.join(map(repr, choices))}; got {_show(value)}"
        )
    return value


def required(table: Mapping[str, Any], section: str, key: str) -> Any:
    """``table[key]``, or :class:`ScenarioError` "``section.key`` is missing".

    Parameters
    ----------
    table : Mapping
        A scenario table.
    section : str
        Its name ("robot").
    key : str
        The key that must be there.
    """
    if key not in table:
        raise ScenarioError(f"{section}.{key} is missing")
    return table[key]


def frozen(arr: FloatArray) -> FloatArray:
    """Return ``arr`` marked read-only (for fields of frozen dataclasses)."""
    arr.setflags(write=False)
    return arr


def immutable(arr: Any) -> FloatArray:
    """A float copy of ``arr`` over an immutable buffer: read-only, and unlike
    :func:`frozen` not made writable again by ``setflags(write=True)`` (for small
    result arrays).

    Parameters
    ----------
    arr : array_like
        The values.
    """
    values = np.ascontiguousarray(arr, dtype=float)
    return np.frombuffer(values.tobytes(), dtype=float).reshape(values.shape)


def _is_sequence(value: Any) -> bool:
    return isinstance(value, list | tuple | np.ndarray)
