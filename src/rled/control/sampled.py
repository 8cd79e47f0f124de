"""Proposition 1 as a sampled-data regulator: ``reset()`` and ``step(q, dq) -> u``.

Discretisation: Tustin (the bilinear transform, trapezoidal integration) for both the
filter (9) and the integral of (8).  Why: it maps the stable filter b p/(p + a) to a
stable one for every sample time T, needs only position samples (the filter's input is
q, not q̇), and its trapezoidal integral is the same rule, so the two stay consistent.

    ϑ_k = α ϑ_{k−1} + β (q_k − q_{k−1}),   α = (2 − aT)/(2 + aT),  β = 2b/(2 + aT)
    z_k = z_{k−1} − (q_k − q_{k−1}) + ε T/2 [(−q̃_k + ϑ_k) + (−q̃_{k−1} + ϑ_{k−1})]
    θ̂_k = Γ Φᵀ(q_d) z_k
    u_k = −K̄_P q̃_k − K̄_D ϑ_k − K̄_V v_k + Φ(q_d) θ̂_k

z_k is the integral ∫(−q̇ + ε(−q̃ + ϑ)) of (8) (its −q̇ part is exact).  The velocity v_k
is the measured q̇ (``"measured"``), the backward difference (q_k − q_{k−1})/T
(``"difference"``), or read off the filter, v = (a/b) ϑ (``"filter"``; ϑ ≈ (b/a) q̇ below
the filter's corner a).  With anti-windup, z_j is held while |u_j| exceeds the voltage
limit (conditional integration, as in the continuous form).

``step`` allocates nothing: every array is preallocated and updated in place
(``benchmarks/bench_sampled.py`` measures its cost per call).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

import numpy as np

from rled.control.proposition1 import Proposition1
from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, scalar

#: Velocity sources of :class:`SampledProposition1`.
VELOCITY_SOURCES = ("measured", "difference", "filter")


class SampledProposition1:
    """Proposition 1 run at sample time T (Tustin), with its state kept inside
    (a :class:`~rled.control.protocol.DiscreteController`).

    Parameters
    ----------
    regulator : Proposition1
        The continuous-time regulator (gains, q_d, Φ(q_d), limits, anti-windup).
    sample_time : float
        T > 0 [s].
    velocity : {"measured", "difference", "filter"}
        Where v_k of (8) comes from.
    """

    def __init__(
        self, regulator: Proposition1, sample_time: float, *, velocity: str = "measured"
    ) -> None:
        self.regulator = regulator
        self.sample_time = scalar("controller.sample_time", sample_time)
        if velocity not in VELOCITY_SOURCES:
            raise ParameterError(
                f"controller.velocity must be one of {', '.join(map(repr, VELOCITY_SOURCES))}; "
                f"got {velocity!r}"
            )
        self.velocity = velocity
        c, T = regulator, self.sample_time
        self._alpha = (2.0 - c.A * T) / (2.0 + c.A * T)
        self._beta = 2.0 * c.B / (2.0 + c.A * T)
        self._gphi_t = np.ascontiguousarray(c.Gamma[:, None] * c.phi_desired.T)  # θ̂ = ΓΦᵀ z
        self._recorded = MappingProxyType({"theta_hat": np.zeros(c.m)})
        n = c.n
        self._q_prev = np.zeros(n)
        self._vartheta = np.zeros(n)
        self._e_prev = np.zeros(n)
        self._z = np.zeros(n)
        self._theta = self._recorded["theta_hat"]
        self._dz = np.zeros(n)
        self._e = np.zeros(n)
        self._v = np.zeros(n)
        self._u = np.zeros(n)
        self._tmp = np.zeros(n)
        self._w = np.zeros(n)
        self._sat = np.zeros(n, dtype=bool)
        self._a_over_b = c.A / c.B
        self._half_eps_t = 0.5 * c.epsilon * T
        self._first = True

    def reset(self) -> None:
        """Back to rest: ϑ = 0, z = 0 (θ̂ = 0); the next sample starts the filter."""
        for arr in (self._q_prev, self._vartheta, self._e_prev, self._z, self._theta):
            arr.fill(0.0)
        self._first = True

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.regulator.n

    def constants(self) -> Mapping[str, FloatArray]:
        """The recursion's constants (module docstring), by name: ``alpha``, ``beta``,
        ``a_over_b`` (n,), ``half_eps_t`` (), and ``gphi_t`` = ΓΦᵀ(q_d) (m, n); the code
        generator (:mod:`rled.export.c_code`) bakes these very numbers in."""
        return MappingProxyType(
            {
                "alpha": self._alpha,
                "beta": self._beta,
                "a_over_b": self._a_over_b,
                "half_eps_t": np.asarray(self._half_eps_t),
                "gphi_t": self._gphi_t,
            }
        )

    def recorded_states(self) -> Mapping[str, FloatArray]:
        """``theta_hat``: θ̂_k, shape (m,) [V] (views of the internal buffers)."""
        return self._recorded

    @property
    def theta_hat(self) -> FloatArray:
        """θ̂_k, shape (m,) [V] (a view; copy it to keep it)."""
        return self._theta

    def step(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """u_k from the samples q_k [rad], q̇_k [rad/s]; returns an internal buffer (n,) [V].

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        dq : ndarray, shape (n,)
            Link rates [rad/s].
        """
        c = self.regulator
        first = self._first
        if first:  # filter at rest with its input at q_0; the integral starts at z_0 = 0
            np.copyto(self._q_prev, q)
            self._first = False
        # ϑ_k = α ϑ_{k−1} + β (q_k − q_{k−1})
        np.subtract(q, self._q_prev, out=self._dz)
        np.multiply(self._alpha, self._vartheta, out=self._vartheta)
        np.multiply(self._beta, self._dz, out=self._tmp)
        np.add(self._vartheta, self._tmp, out=self._vartheta)
        # e_k = −q̃_k + ϑ_k
        np.subtract(c.q_desired, q, out=self._e)
        np.add(self._e, self._vartheta, out=self._e)
        # velocity
        if self.velocity == "measured":
            np.copyto(self._v, dq)
        elif self.velocity == "difference":
            np.divide(self._dz, self.sample_time, out=self._v)
        else:
            np.multiply(self._a_over_b, self._vartheta, out=self._v)
        # candidate z_k (trapezoid), θ̂_k and u_k
        if first:
            np.copyto(self._tmp, self._z)
        else:
            np.add(self._e, self._e_prev, out=self._tmp)
            np.multiply(self._half_eps_t, self._tmp, out=self._tmp)
            np.subtract(self._tmp, self._dz, out=self._tmp)
            np.add(self._z, self._tmp, out=self._tmp)  # tmp = z_k (unconstrained)
        self._output(q, self._tmp)
        if c.anti_windup and c.voltage_limit is not None:
            np.greater(np.abs(self._u, out=self._w), c.voltage_limit, out=self._sat)
            if self._sat.any():
                np.copyto(self._tmp, self._z, where=self._sat)
                self._output(q, self._tmp)
        np.copyto(self._z, self._tmp)
        np.copyto(self._q_prev, q)
        np.copyto(self._e_prev, self._e)
        return self._u

    def _output(self, q: FloatArray, z: FloatArray) -> None:
        """θ̂ = ΓΦᵀz and u of (8) into the buffers."""
        c = self.regulator
        np.dot(self._gphi_t, z, out=self._theta)
        np.dot(c.phi_desired, self._theta, out=self._u)
        np.subtract(q, c.q_desired, out=self._w)
        self._w *= c.KP
        self._u -= self._w
        np.multiply(c.KD, self._vartheta, out=self._w)
        self._u -= self._w
        np.multiply(c.KV, self._v, out=self._w)
        self._u -= self._w
