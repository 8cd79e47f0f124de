"""The chatter detector (issue 28): it fires on a limit cycle of u or i and not on a
settled or slowly drifting run, on hand-made signals and on a real loop whose position
settles while its command jumps between the supply rails."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import rled
from rled.analysis.chatter import REVERSALS, chatter
from rled.analysis.compare import compare, holding_energy, resolving_interval
from rled.core.errors import ParameterError
from rled.sim.trajectory import SolverStats

T = np.linspace(0.0, 10.0, 10_001)  # 1 ms grid


def trajectory(current: np.ndarray, voltage: np.ndarray, t: np.ndarray = T) -> rled.Trajectory:
    zero = np.zeros_like(current)
    return rled.Trajectory(
        t=t, q=zero, dq=zero, current=current, voltage=voltage, controller_states={},
        stats=SolverStats(solver="reference", integrator="", kernel="", held="", method="hand-made",
                          rtol=0.0, atol=0.0, nfev=0),
    )  # fmt: skip


def column(x: np.ndarray) -> np.ndarray:
    return x[:, None]


def test_a_settled_run_and_a_slow_drift_do_not_chatter() -> None:
    """u → 12 V with a decaying oscillation (settled by the tail), and i drifting
    monotonically by 1.5 % of its peak over the tail: a ripple above the threshold but no
    reversal."""
    u = 12.0 + 100.0 * np.exp(-3.0 * T) * np.cos(40.0 * T)
    i = 2.0 + 2.0 * np.exp(-0.2 * T)
    found = chatter(trajectory(column(i), column(u)))
    assert not found.any
    assert found.ripple_current[0] > 0.01 * 4.0  # the drift is above the threshold...
    assert found.reversals_current[0] == 0  # ...but it does not reverse


def test_a_limit_cycle_of_the_current_chatters() -> None:
    """i with a 0.2 A ripple at 50 Hz on 2 A (7 % of its 2.7 A peak): 49 periods in the
    last second, so about 98 reversals; u constant."""
    i = 2.0 + 0.7 * np.exp(-T) + 0.1 * np.sin(2 * np.pi * 50.0 * T)
    found = chatter(trajectory(column(i), column(np.full(T.size, 12.0))))
    assert found.chatters.tolist() == [True]
    np.testing.assert_allclose(found.ripple_current, 0.2, rtol=1e-3)
    assert found.reversals_current[0] == pytest.approx(2 * 50 * found.tail, abs=2)
    assert found.reversals_voltage[0] == 0


def test_a_ripple_below_the_threshold_is_not_chatter() -> None:
    """The same cycle at 0.5 % of the peak: it reverses, but it is below ``relative``."""
    i = 2.0 + 0.7 * np.exp(-T) + 0.007 * np.sin(2 * np.pi * 50.0 * T)
    assert not chatter(trajectory(column(i), column(np.full(T.size, 12.0)))).any


def test_an_alternation_read_too_coarsely_is_invisible() -> None:
    """Why the detector must read a grid that resolves the loop: u alternating ±48 V at
    every 1 ms hold, read every 10 ms, shows a constant; read at every hold, it chatters."""
    k = np.arange(T.size)
    u = column(np.where(k % 2 == 0, 48.0, -48.0))
    i = column(np.full(T.size, 1.0))
    assert chatter(trajectory(i, u)).any
    assert not chatter(trajectory(i[::10], u[::10], T[::10])).any


def test_too_few_tail_samples_are_refused() -> None:
    t = np.linspace(0.0, 1.0, 21)
    with pytest.raises(ParameterError, match="finer output interval"):
        chatter(trajectory(column(np.ones(21)), column(np.ones(21)), t))
    assert REVERSALS >= 2


def test_the_sampled_cascade_chatters_at_the_supply_while_its_position_settles(
    paper: rled.Scenario,
) -> None:
    """The cascade's discrete current loop is unstable beyond T ≈ 0.87 ms on joint 2
    (docs/explanation/comparison.md: its 2 × 2 difference equation); at T = 1 ms with a
    48 V supply the oscillation is clipped into a limit cycle between the rails, while q
    settles within 2 %.  PD + g, sampled the same way, holds a constant voltage.
    ``compare`` runs the scenario's sampled loop (the path that ran is the sampled one), on
    a grid of one sample."""
    sc = replace(paper, duration=2.5, sample_time=1e-3, output_interval=0.01,
                 plant=replace(paper.plant, voltage_limit=np.full(2, 48.0)),
                 solver=rled.SolverOptions(max_evaluations=20_000_000))  # fmt: skip
    assert resolving_interval(sc) == pytest.approx(1e-3)
    cascade, pd_gravity = compare(sc, ["cascade", "pd_gravity"])
    assert cascade.trajectory is not None and pd_gravity.trajectory is not None
    assert cascade.trajectory.stats.solver == "sampled"
    assert np.diff(cascade.trajectory.t)[0] == pytest.approx(1e-3)
    assert cascade.metrics is not None and np.isfinite(cascade.metrics.settling_time).all()
    assert cascade.chatter is not None and cascade.chatter.chatters.all()
    assert cascade.chatter.ripple_voltage.max() == pytest.approx(96.0)  # rail to rail
    assert pd_gravity.chatter is not None and not pd_gravity.chatter.any


def test_a_continuous_loop_is_read_at_a_quarter_of_its_fastest_l_over_r(
    paper: rled.Scenario,
) -> None:
    d = paper.plant.drives
    assert resolving_interval(paper) == pytest.approx(min(d.inductance / d.resistance) / 4)


def test_the_holding_energy_is_the_copper_loss_of_the_gravity_current(
    paper: rled.Scenario, paper_run: rled.Trajectory
) -> None:
    """At rest at q_d the motor holds K_m i = g(q_d) and u = R i (no back-EMF), so the
    holding power is R (g/K_m)²; g of the planar arm written out here, angles from the
    downward vertical (Reyes & Kelly 2001)."""
    robot, d = paper.plant.robot, paper.plant.drives
    m, lc, l1, g0 = robot.masses, robot.com, robot.lengths[0], robot.gravity_acceleration
    q1, q2 = paper.controller.q_desired
    g = np.array([
        (m[0] * lc[0] + m[1] * l1) * g0 * np.sin(q1) + m[1] * lc[1] * g0 * np.sin(q1 + q2),
        m[1] * lc[1] * g0 * np.sin(q1 + q2),
    ])  # fmt: skip
    expected = d.resistance * (g / d.Km) ** 2 * paper.duration
    np.testing.assert_allclose(holding_energy(paper_run), expected, rtol=1e-3)
