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


def trajectory(q: np.ndarray, current: np.ndarray, voltage: np.ndarray) -> rled.Trajectory:
    return rled.Trajectory(
        t=T, q=q, dq=np.zeros_like(q), current=current, voltage=voltage,
        controller_states={},
        stats=SolverStats(solver="reference", integrator="", kernel="", held="", method="hand-made",
                          rtol=0.0, atol=0.0, nfev=0),
    )  # fmt: skip


def test_settling_time_cases() -> None:
    """Joint 1 has no step, so its band is 2 % of the largest step (10 rad): inside from
    the start.  Joint 2 is outside until t = 3.9 and inside from 4.0.  Joint 3 is outside
    at the last sample: never settled."""
    q_d = np.full(3, 10.0)
    q = np.full((T.size, 3), 10.0)
    q[0, 1:] = 0.0  # steps of 10 rad for joints 2 and 3
    q[1:, 1] = np.where(T[1:] < 4.0, 9.0, 10.0)
    q[-1, 2] = 11.0
    (m,) = batch_metrics(T, q[None], np.zeros((1, T.size, 3)), np.zeros((1, T.size, 3)), q_d)
    ts = m.settling_time
    assert ts[0] == 0.0 and ts[1] == pytest.approx(4.0) and ts[2] == math.inf


def test_metrics_of_a_first_order_step() -> None:
    """q = q_d (1 − e^{−t}): 2 % settling at ln 50 s (next sample), no overshoot; with u = 2 V
    and i = 3 A constant the energy is 6 W · 10 s."""
    q_d = np.array([1.0, -2.0])
    q = q_d * (1.0 - np.exp(-T))[:, None]
    m = rled.metrics(trajectory(q, np.full_like(q, 3.0), np.full_like(q, 2.0)), q_d)
    first = T[np.argmax(np.exp(-T) <= 0.02)]  # first sample inside the 2 % band
    assert m.settling_time == pytest.approx([first, first])
    assert first == pytest.approx(math.ceil(math.log(50.0) * 10) / 10)
    np.testing.assert_allclose(m.final_error, np.abs(q_d) * math.exp(-10.0))
    np.testing.assert_allclose(m.overshoot, 0.0)
    np.testing.assert_allclose(m.electrical_energy, 60.0)
    np.testing.assert_allclose(m.peak_voltage, 2.0)
    assert m.converged


def test_batch_metrics_follow_their_definitions(
    rng: np.random.Generator, by_definition: Callable[..., dict[str, np.ndarray]]
) -> None:
    """Three runs in one batch, each against the definitions evaluated in this test, and
    one at a time through :func:`rled.metrics`."""
    q_d = np.array([0.5, 0.2])
    runs = [
        (
            q_d * (1.0 - np.exp(-a * T))[:, None] + 0.05 * np.sin(T)[:, None] * np.exp(-T)[:, None],
            rng.normal(size=(T.size, 2)),
            rng.normal(size=(T.size, 2)),
        )
        for a in (0.3, 1.0, 3.0)
    ]
    stacked = [np.stack([r[k] for r in runs]) for k in range(3)]
    together = batch_metrics(T, *stacked, q_d)
    for (q, i, u), m in zip(runs, together, strict=True):
        want = by_definition(T, q, i, u, q_d)
        alone = rled.metrics(trajectory(q, i, u), q_d)
        for key, value in want.items():
            np.testing.assert_allclose(getattr(m, key), value, rtol=1e-12, err_msg=key)
            np.testing.assert_allclose(getattr(alone, key), value, rtol=1e-12, err_msg=key)
    assert not np.all(np.isfinite([m.settling_time for m in together]))  # a slow run: inf
