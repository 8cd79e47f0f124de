"""The PID cascade (issue 47's first law in the new form): its kernels are the formulas of
its module docstring, its integral removes the gravity offset the PD cascade keeps, and
its anti-windup drives the position integral back by the torque the clamp removed."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import rled
from rled.control.baselines.cascade_pid import CascadePID

SOLVER = rled.SolverOptions(solver="reference", rtol=1e-9, atol=1e-11)
TIGHT = rled.SolverOptions(rtol=1e-9, atol=1e-11)


def law(paper: rled.Scenario, **changes: object) -> CascadePID:
    c = paper.regulator("cascade_pid")
    assert isinstance(c, CascadePID)
    return replace(c, **changes)  # type: ignore[arg-type]


def test_its_voltage_and_rates_are_the_stated_formulas(
    paper: rled.Scenario, rng: np.random.Generator
) -> None:
    """u = α L̂ (i* − i) + α R̂ ∫ + K̂_b q̇ with i* = K̂_m⁻¹(−K_p q̃ − K_d q̇ − K_i z + ĝ(q)),
    d/dt ∫ = i* − i and ż = q̃, written out here from the plant's own nominal terms."""
    c = law(paper)
    d, n = paper.plant.drives, 2
    for _ in range(20):
        q, dq, i = rng.uniform(-1, 1, n), rng.normal(0, 1, n), rng.normal(0, 3, n)
        xc = rng.normal(0, 0.1, 2 * n)
        g = paper.plant.robot.gravity(q)
        tau = -c.Kp * (q - c.q_desired) - c.Kd * dq - c.Ki * xc[n:] + g
        i_ref = tau / d.Km
        a = c.bandwidth
        u = a * d.inductance * (i_ref - i) + a * d.resistance * xc[:n] + d.Kb * dq
        np.testing.assert_allclose(c.voltage(0.0, xc, q, dq, i=i), u, rtol=1e-12, atol=1e-9)
        rate = c.derivative(0.0, xc, q, dq, i=i)
        np.testing.assert_allclose(rate[:n], i_ref - i, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(rate[n:], q - c.q_desired, rtol=1e-12, atol=1e-15)


def test_the_clamp_drives_the_position_integral_back(paper: rled.Scenario) -> None:
    """Where i* exceeds the rating I, ż = q̃ − K̂_m (clamp(i*) − i*) / (K_i T_t), T_t =
    (K_d/K_i)^½ (Åström & Hägglund's (T_i T_d)^½), and the current loop runs on the
    clamped i*: at q = 0 the paper's step asks far more than 1 A of joint 1."""
    c = law(paper, current_limit=np.array([1.0, 1.0]))
    d, n = paper.plant.drives, 2
    q, dq, i, xc = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(2 * n)
    g = paper.plant.robot.gravity(q)
    i_ref = (-c.Kp * (q - c.q_desired) + g) / d.Km
    assert i_ref[0] > 1.0
    clamped = np.clip(i_ref, -1.0, 1.0)
    rate = c.derivative(0.0, xc, q, dq, i=i)
    want = (q - c.q_desired) - d.Km * (clamped - i_ref) / (c.Ki * np.sqrt(c.Kd / c.Ki))
    np.testing.assert_allclose(rate[n:], want, rtol=1e-12)
    np.testing.assert_allclose(rate[:n], clamped - i, rtol=1e-12)
    u = c.voltage(0.0, xc, q, dq, i=i)
    np.testing.assert_allclose(u, c.bandwidth * d.inductance * clamped, rtol=1e-12)


@pytest.fixture(scope="module")
def weak_motor(paper: rled.Scenario) -> rled.Plant:
    """The ±10 % box's corner with K_a 10 % low: the nominal K̂_m overstates the torque,
    so gravity compensation through it falls short."""
    d = paper.plant.drives
    return replace(
        paper.plant,
        drives=replace(
            d, torque_constant=0.9 * d.torque_constant, back_emf_constant=0.9 * d.back_emf_constant
        ),
    )


def test_its_integral_removes_the_offset_the_pd_cascade_keeps(
    paper: rled.Scenario, weak_motor: rled.Plant
) -> None:
    """On the weak motor the PD cascade settles short of q_d (its ĝ through K̂_m supplies
    0.9 of the holding torque, and K_p closes the rest only with an error); the PID
    cascade's integral takes the error to zero.  Both on the compiled path, tight (the
    test below checks it against the reference path)."""
    runs = {
        kind: rled.simulate(
            weak_motor,
            paper.regulator(kind),
            paper.initial_state,
            duration=50.0,
            output_interval=0.05,
            solver=TIGHT,
        )
        for kind in ("cascade", "cascade_pid")
    }
    q_d = paper.controller.q_desired
    offset = np.abs(runs["cascade"].q[-1] - q_d)
    left = np.abs(runs["cascade_pid"].q[-1] - q_d)
    assert offset[0] > 1e-3  # the PD cascade's offset, joint 1
    assert np.all(left < 1e-5), left


def test_the_compiled_path_runs_the_same_law(paper: rled.Scenario, weak_motor: rled.Plant) -> None:
    c = paper.regulator("cascade_pid")
    compiled = rled.simulate(weak_motor, c, paper.initial_state, duration=3.0, output_interval=1e-3)
    reference = rled.simulate(
        weak_motor, c, paper.initial_state, duration=3.0, output_interval=1e-3, solver=SOLVER
    )
    assert compiled.stats.solver == "compiled"
    np.testing.assert_allclose(compiled.q, reference.q, atol=1e-6)
    limited = replace(weak_motor, current_limit=np.array([20.0, 20.0]))
    c = law(paper, current_limit=np.array([20.0, 20.0]))
    compiled = rled.simulate(limited, c, paper.initial_state, duration=3.0, output_interval=1e-3)
    reference = rled.simulate(
        limited, c, paper.initial_state, duration=3.0, output_interval=1e-3, solver=SOLVER
    )
    np.testing.assert_allclose(compiled.q, reference.q, atol=1e-5)
