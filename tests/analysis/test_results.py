"""Set-point metrics on hand-made signals whose answers are known by construction."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pytest

import rled
from rled.analysis.metrics import batch_metrics
from rled.sim.trajectory import SolverStats

T = np.linspace(0.0, 10.0, 101)  # 0.1 s grid


def trajectory(
    q: np.ndarray, dq: np.ndarray, current: np.ndarray, voltage: np.ndarray
) -> rled.Trajectory:
    return rled.Trajectory(
        t=T, q=q, dq=dq, current=current, voltage=voltage,
        controller_states={},
        stats=SolverStats(solver="reference", integrator="", kernel="", held="", method="hand-made",
                          rtol=0.0, atol=0.0, nfev=0),
    )  # fmt: skip


def test_settling_time_cases() -> None:
    """Joint 1 has no step, so its band is 2 % of the largest step (10 rad): inside from
    the start.  Joint 2 is at 9 (outside) until t = 3.9 and at 10 from 4.0, at rest at
    both samples: between them the signal is the smooth step 9 + 3s² − 2s³, which leaves
    the band (|e| ≤ 0.2) where 3s² − 2s³ = 0.8, not at the next sample.  Joint 3 is outside
    at the last sample: never settled."""
    q_d = np.full(3, 10.0)
    q = np.full((T.size, 3), 10.0)
    q[0, 1:] = 0.0  # steps of 10 rad for joints 2 and 3
    q[1:, 1] = np.where(T[1:] < 4.0, 9.0, 10.0)
    q[-1, 2] = 11.0
    zeros = np.zeros((1, T.size, 3))
    (m,) = batch_metrics(T, q[None], zeros, zeros, zeros, q_d)
    ts = m.settling_time
    roots = np.roots([-2.0, 3.0, 0.0, -0.8])
    (s,) = [r.real for r in roots if abs(r.imag) < 1e-12 and 0 < r.real < 1]
    assert ts[0] == 0.0 and ts[1] == pytest.approx(3.9 + 0.1 * s, abs=1e-12) and ts[2] == math.inf


def test_metrics_of_a_first_order_step() -> None:
    """q = q_d (1 − e^{−t}): 2 % settling at ln 50 s, between the 0.1 s samples (to the
    Hermite interpolant's h⁴/384 max|q⁗| ≈ 5e-9 rad, about 3e-7 s here), no overshoot;
    with u = 2 V and i = 3 A constant the energy is 6 W · 10 s."""
    q_d = np.array([1.0, -2.0])
    q = q_d * (1.0 - np.exp(-T))[:, None]
    dq = q_d * np.exp(-T)[:, None]
    m = rled.metrics(trajectory(q, dq, np.full_like(q, 3.0), np.full_like(q, 2.0)), q_d)
    np.testing.assert_allclose(m.settling_time, math.log(50.0), atol=1e-6)
    np.testing.assert_allclose(m.final_error, np.abs(q_d) * math.exp(-10.0))
    np.testing.assert_allclose(m.overshoot, 0.0)
    np.testing.assert_allclose(m.electrical_energy, 60.0)
    np.testing.assert_allclose(m.peak_voltage, 2.0)
    assert m.converged


def test_overshoot_between_samples() -> None:
    """A unit step with e = −e^{−t} cos(ωt): ė = e^{−t}(cos ωt + ω sin ωt) vanishes first
    past q_d at ωt* = π − atan(1/ω), between the samples 0.4 and 0.5 s; the overshoot is
    100 e(t*), not the largest sample."""
    w = 7.0
    e = -np.exp(-T) * np.cos(w * T)
    de = np.exp(-T) * (np.cos(w * T) + w * np.sin(w * T))
    t_peak = (math.pi - math.atan(1.0 / w)) / w  # de = 0: tan(ωt) = −1/ω, first past q_d
    peak = -math.exp(-t_peak) * math.cos(w * t_peak)
    q = (1.0 + e)[:, None]
    m = rled.metrics(trajectory(q, de[:, None], np.zeros_like(q), np.zeros_like(q)), [1.0])
    assert 100.0 * peak > 100.0 * e.max() + 1.0  # the samples miss it by over 1 %
    np.testing.assert_allclose(m.overshoot, 100.0 * peak, rtol=2e-3)


def test_batch_metrics_follow_their_definitions(
    rng: np.random.Generator,
    by_definition: Callable[..., dict[str, np.ndarray]],
    definition_rtol: dict[str, float],
) -> None:
    """Three runs in one batch, each against the definitions evaluated in this test, and
    one at a time through :func:`rled.metrics`."""
    q_d = np.array([0.5, 0.2])
    wobble, rate = np.sin(T) * np.exp(-T), (np.cos(T) - np.sin(T)) * np.exp(-T)
    runs = [
        (
            q_d * (1.0 - np.exp(-a * T))[:, None] + 0.05 * wobble[:, None],
            q_d * a * np.exp(-a * T)[:, None] + 0.05 * rate[:, None],
            rng.normal(size=(T.size, 2)),
            rng.normal(size=(T.size, 2)),
        )
        for a in (0.3, 1.0, 3.0)
    ]
    stacked = [np.stack([r[k] for r in runs]) for k in range(4)]
    together = batch_metrics(T, *stacked, q_d)
    for (q, dq, i, u), m in zip(runs, together, strict=True):
        want = by_definition(T, q, dq, i, u, q_d)
        alone = rled.metrics(trajectory(q, dq, i, u), q_d)
        for key, value in want.items():
            rtol = definition_rtol.get(key, 1e-12)
            np.testing.assert_allclose(getattr(m, key), value, rtol=rtol, err_msg=key)
            np.testing.assert_allclose(getattr(alone, key), value, rtol=rtol, err_msg=key)
    assert not np.all(np.isfinite([m.settling_time for m in together]))  # a slow run: inf
