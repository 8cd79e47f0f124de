"""The record identification reads: a uniformly sampled log of a robot (read from a file
by :func:`rled.io.logs.read_log`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rled.core.validation import FloatArray


@dataclass(frozen=True, kw_only=True)
class Log:
    """A uniformly sampled log.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time stamps [s].
    q, u : ndarray, shape (N, n)
        Link positions [rad] and applied voltages [V] (u_k held over [t_k, t_k+1)).
    i : ndarray, shape (N, n), optional
        Armature currents [A].
    dq : ndarray, shape (N, n), optional
        Link rates [rad/s].
    source : str
        The file, for messages.
    """

    t: FloatArray
    q: FloatArray
    u: FloatArray
    i: FloatArray | None
    dq: FloatArray | None
    source: str

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q.shape[1])

    @property
    def sample_time(self) -> float:
        """T [s], the median step."""
        return float(np.median(np.diff(self.t)))
