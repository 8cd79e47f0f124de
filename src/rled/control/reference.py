"""A smooth point-to-point move: every set-point law run along a moving set point.

Every law in the registry is a set-point regulator: its q_d is a constant of its design
(Φ(q_d), ĝ(q_d), its gains' conditions).  A smooth start is what an engineer gives such
a law in practice: the set point moves from the initial position to q_d along a
minimum-jerk path, and the law, at each time t, is the one designed for the set point
q_r(t) (:class:`Moving`), on the measured state and its own state x_c.  No velocity or
acceleration feed-forward is added, since none of these laws has one; so the loop lags
the path during the move (``rled compare --move`` reports the step's metrics of the
signal; a tracking error read on the output grid would not be one).

A step to q_d and a smooth move to it are two tasks: their peak currents and voltages
are not comparable, which is why the comparison shows both.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from rled.control.proposition1 import Proposition1
from rled.control.protocol import Controller, measures_current
from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, scalar, vector


@dataclass(frozen=True, kw_only=True)
class MinimumJerk:
    """The minimum-jerk move from ``start`` to ``goal`` in ``duration`` seconds.

    q_r(t) = q₀ + (q_d − q₀) s(t/T), s(σ) = 10σ³ − 15σ⁴ + 6σ⁵ for 0 ≤ σ ≤ 1, and q_d
    after: the path that minimises ∫ ‖q⃛‖² dt between rest at q₀ and rest at q_d
    (Flash & Hogan, "The coordination of arm movements", J. Neurosci. 5(7), 1985), so
    its velocity and acceleration are zero at both ends; peak speed 1.875 |q_d − q₀|/T
    at t = T/2.

    Parameters
    ----------
    start, goal : array_like, shape (n,)
        q₀ and q_d [rad].
    duration : float
        T [s], > 0.
    """

    start: FloatArray
    goal: FloatArray
    duration: float

    def __post_init__(self) -> None:
        start = vector("move start", self.start, sign="finite")
        goal = vector("q_desired", self.goal, length=start.size, sign="finite")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", goal)
        object.__setattr__(self, "duration", scalar("--move", self.duration))

    def position(self, t: float) -> FloatArray:
        """q_r(t), shape (n,) [rad].

        Parameters
        ----------
        t : float
            Time [s] (before 0: the start; after T: the goal).
        """
        sigma = max(t / self.duration, 0.0)
        if sigma >= 1.0:
            return self.goal.copy()
        s = sigma**3 * (10.0 - 15.0 * sigma + 6.0 * sigma**2)
        return np.asarray(self.start + (self.goal - self.start) * s)


def relocated(law: Controller, q_r: FloatArray,
              regressor: Callable[[FloatArray], FloatArray]) -> Controller:  # fmt: skip
    """``law`` designed for the set point ``q_r``, its gains kept: ``q_desired`` replaced
    (every baseline derives all else from it in its kernels) and, for Proposition 1, Φ(q_r)
    from ``regressor`` (eq. (7); it is a field of the law, computed by its designer).

    Parameters
    ----------
    law : Controller
        A set-point law with a ``q_desired`` field.
    q_r : ndarray, shape (n,)
        The set point [rad].
    regressor : callable
        Φ(q), shape (n, m), Proposition 1's gravity regressor (the scenario's plant's).
    """
    if isinstance(law, Proposition1):
        return replace(law, q_desired=q_r, phi_desired=regressor(q_r))
    return replace(law, q_desired=q_r)  # type: ignore[type-var]


@dataclass(eq=False)
class Moving:
    """``law`` with its set point moved along ``path``: at time t the law designed for
    q_d = q_r(t) (:func:`relocated`), on the same state x_c; after the move, ``law``
    itself (module docstring).

    A :class:`rled.control.protocol.Controller` without a compiled form: it runs on the
    reference path.

    Parameters
    ----------
    law : Controller
        A set-point law with a ``q_desired`` field, designed for the goal.
    path : MinimumJerk
        The set point's path, ending at the law's q_d.
    regressor : callable
        Φ(q) for :func:`relocated`.
    """

    law: Controller
    path: MinimumJerk
    regressor: Callable[[FloatArray], FloatArray]
    _at: tuple[float, Controller] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        goal = getattr(self.law, "q_desired", None)
        if goal is None or not np.array_equal(np.asarray(goal), self.path.goal):
            raise ParameterError(
                f"a moving set point must end at the law's q_desired; got a path to "
                f"{self.path.goal.tolist()} for a law at {goal!r}"
            )
        self._at = (self.path.duration, self.law)

    def law_at(self, t: float) -> Controller:
        """The law designed for q_r(t) (cached for the last t asked).

        Parameters
        ----------
        t : float
            Time [s].
        """
        if t >= self.path.duration:
            return self.law
        if self._at[0] != t:
            self._at = (t, relocated(self.law, self.path.position(t), self.regressor))
        return self._at[1]

    @property
    def n(self) -> int:
        """Number of joints it drives."""
        return self.law.n

    @property
    def n_states(self) -> int:
        """The law's state size."""
        return self.law.n_states

    @property
    def measures_current(self) -> bool:
        """Whether the law reads the armature currents."""
        return measures_current(self.law)

    def initial_state(self) -> FloatArray:
        """The law's x_c(0)."""
        return self.law.initial_state()

    def derivative(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray,
                   **i: Any) -> FloatArray:  # fmt: skip
        """ẋ_c of the law designed for q_r(t) (``i``: the currents, for a law that reads
        them)."""
        return self.law_at(t).derivative(t, xc, q, dq, **i)

    def voltage(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray,
                **i: Any) -> FloatArray:  # fmt: skip
        """u of the law designed for q_r(t)."""
        return self.law_at(t).voltage(t, xc, q, dq, **i)

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        """The law's named states."""
        return self.law.named_states(xc)
