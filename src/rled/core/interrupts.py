"""Ctrl-C that survives native integrators.

An exception raised in a Python callback of ``scipy.integrate.odeint`` (SIGINT's
KeyboardInterrupt included) is dropped by ODEPACK's wrapper: the integration runs on and
the interrupt surfaces later, or never (measured).  :func:`interruptible` installs a
SIGINT handler that also records the request, and :func:`check`, called after every
native integration, raises it where it was lost.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

_requested = [False]


def _handler(signum: int, frame: FrameType | None) -> None:
    _requested[0] = True
    raise KeyboardInterrupt


@contextmanager
def interruptible() -> Iterator[None]:
    """Record Ctrl-C for :func:`check` while the block runs (main thread only)."""
    try:
        previous = signal.signal(signal.SIGINT, _handler)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    _requested[0] = False
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        _requested[0] = False


def check() -> None:
    """Raise KeyboardInterrupt if Ctrl-C came while a native integrator ran."""
    if _requested[0]:
        raise KeyboardInterrupt
