"""Whether a run's command and current still move at its end: a limit-cycle (chatter)
detector on u and i, not on position only.

A regulator that has settled holds a constant voltage and current (those that balance
gravity); position can sit inside its band while u jumps between the supply rails and
i ripples by amperes.  Over the tail of the run, the last ``tail`` fraction of its time,
per joint and for u and for i:

* the ripple, the peak-to-peak range of the samples [V, A];
* the reversals, the sign changes of the sample-to-sample difference (steps below 1e-9
  of the range are ignored).

A joint chatters when, for u or for i, the ripple is above ``relative`` × the run's
peak |·| and the signal reverses at least :data:`REVERSALS` times: a settled loop's u and
i tend to constants, a slow monotone drift (an adaptive law's last decay) does not
reverse, and a limit cycle does both.  The samples must resolve the loop: a period-2T
chatter of a loop sampled at T, read every 10 T, shows a constant.  So the tail is read
from a run on a grid of at most the sample time (continuous loops: a quarter of the
fastest L/R), which ``rled compare`` uses for every law.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, scalar
from rled.sim.trajectory import Trajectory

#: Reversals of u or i in the tail that make a ripple a chatter.
REVERSALS = 4


@dataclass(frozen=True, kw_only=True)
class Chatter:
    """The tail of a run, per joint (module docstring).

    Parameters
    ----------
    ripple_voltage, ripple_current : ndarray, shape (n,)
        Peak-to-peak u [V] and i [A] over the tail.
    reversals_voltage, reversals_current : ndarray of int, shape (n,)
        Sign changes of their sample-to-sample differences.
    chatters : ndarray of bool, shape (n,)
        The verdict per joint.
    tail : float
        The tail's length [s].
    """

    ripple_voltage: FloatArray
    ripple_current: FloatArray
    reversals_voltage: np.ndarray
    reversals_current: np.ndarray
    chatters: np.ndarray
    tail: float

    @property
    def any(self) -> bool:
        """Whether some joint chatters."""
        return bool(self.chatters.any())


def _reversals(x: FloatArray, scale: FloatArray) -> np.ndarray:
    """Sign changes of the differences of x (T, n), ignoring steps below 1e-9·scale."""
    d = np.diff(x, axis=0)
    d = np.where(np.abs(d) > 1e-9 * np.maximum(scale, 1e-300), d, 0.0)
    out = np.zeros(x.shape[1], dtype=int)
    for j in range(x.shape[1]):
        signs = np.sign(d[:, j][d[:, j] != 0.0])
        out[j] = int(np.count_nonzero(signs[1:] != signs[:-1]))
    return out


def chatter(traj: Trajectory, *, tail: float = 0.1, relative: float = 0.01) -> Chatter:
    """The chatter of ``traj``'s last ``tail`` fraction (module docstring).

    Parameters
    ----------
    traj : Trajectory
        A run whose samples resolve the loop (module docstring).
    tail : float
        Fraction of the run's time read, in (0, 1).
    relative : float
        Ripple, relative to the run's peak |u| (|i|), above which a reversing signal
        chatters.
    """
    if not 0.0 < scalar("tail", tail) < 1.0:
        raise ParameterError(f"tail must be a fraction in (0, 1); got {tail!r}")
    scalar("relative", relative)
    t = traj.t
    start = t[-1] - tail * (t[-1] - t[0])
    late = t >= start
    if np.count_nonzero(late) < 2 * REVERSALS + 2:
        raise ParameterError(
            f"the run's last {tail:g} has {np.count_nonzero(late)} samples; the chatter "
            f"detector needs at least {2 * REVERSALS + 2} (a finer output interval)"
        )
    u, i = traj.voltage[late], traj.current[late]
    ru, ri = np.ptp(u, axis=0), np.ptp(i, axis=0)
    nu, ni = _reversals(u, ru), _reversals(i, ri)
    peak_u = np.max(np.abs(traj.voltage), axis=0)
    peak_i = np.max(np.abs(traj.current), axis=0)
    if traj.peaks is not None:
        peak_u, peak_i = traj.peaks.voltage, traj.peaks.current
    chatters = ((ru > relative * peak_u) & (nu >= REVERSALS)) | (
        (ri > relative * peak_i) & (ni >= REVERSALS)
    )
    return Chatter(ripple_voltage=ru, ripple_current=ri, reversals_voltage=nu,
                   reversals_current=ni, chatters=chatters, tail=float(t[-1] - start))  # fmt: skip
