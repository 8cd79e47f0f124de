"""Tarn et al.'s law (issue 18), on its own terms: it linearises the nominal plant
exactly, so each joint's error is the closed-form solution of e⃛ + 3λë + 3λ²ė + λ³e = 0."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import rled
from rled.control.baselines.tarn import Tarn

SOLVER = rled.SolverOptions(solver="reference", rtol=1e-10, atol=1e-12)


def closed_form(c: Tarn, plant: rled.Plant, traj: rled.Trajectory) -> np.ndarray:
    """e(t) = (c₀ + c₁t + c₂t²) e^(−λt), the triple pole's solution from e(0), ė(0) and
    ë(0) (the nominal plant's own q̈(0) at i(0), eq. (2)): c₀ = e(0), c₁ = ė(0) + λe(0),
    c₂ = (ë(0) + 2λė(0) + λ²e(0))/2."""
    lam, t = c.poles, traj.t[:, None]
    e0 = traj.q[0] - c.q_desired
    de0 = traj.dq[0]
    q, dq, r = traj.q[0], traj.dq[0], plant.robot
    torque = plant.drives.Km * traj.current[0] - r.coriolis_matrix(q, dq) @ dq - r.gravity(q)
    dde0 = np.linalg.solve(plant.inertia(q), torque)
    c0, c1, c2 = e0, de0 + lam * e0, 0.5 * (dde0 + 2 * lam * de0 + lam**2 * e0)
    return np.asarray((c0 + c1 * t + c2 * t**2) * np.exp(-lam * t))


def run(plant: rled.Plant, c: Tarn, x0: np.ndarray) -> rled.Trajectory:
    return rled.simulate(plant, c, x0, duration=3.0, output_interval=0.005, solver=SOLVER)


def test_it_linearises_the_nominal_plant_exactly(paper: rled.Scenario) -> None:
    c = paper.regulator("tarn")
    assert isinstance(c, Tarn)
    traj = run(paper.plant, c, paper.initial_state)
    e = traj.q - c.q_desired
    np.testing.assert_allclose(e, closed_form(c, paper.plant, traj), atol=1e-8)
    # from a state with motion and current too
    x0 = np.array([1.0, -0.5, 0.3, -0.2, 0.4, 0.1])
    traj = run(paper.plant, c, x0)
    np.testing.assert_allclose(traj.q - c.q_desired, closed_form(c, paper.plant, traj), atol=1e-8)


def test_with_a_wrong_inductance_it_does_not(paper: rled.Scenario) -> None:
    """It needs the exact model: the plant's L 30 % off breaks the identity (so the test
    above can fail)."""
    c = paper.regulator("tarn")
    d = paper.plant.drives
    off = replace(paper.plant, drives=replace(d, inductance=d.inductance * 1.3))
    traj = run(off, c, paper.initial_state)
    assert np.abs(traj.q - c.q_desired - closed_form(c, paper.plant, traj)).max() > 1e-4


def test_its_poles_follow_the_stated_procedure(paper: rled.Scenario) -> None:
    """λ_j² D_jj(q_d) = K_p,j = K_m/R K̄_P (the torque gain of the static-motor procedure)."""
    c = paper.regulator("tarn")
    d = paper.plant.drives
    dq = paper.plant.robot.mass_matrix(c.q_desired) + np.diag(d.reflected_inertia)
    np.testing.assert_allclose(
        c.poles**2 * np.diag(dq), d.Km / d.resistance * paper.controller.KP, rtol=1e-12
    )
    with pytest.raises(rled.RLEDError, match="measures the armature currents"):
        c.voltage(0.0, np.zeros(0), np.zeros(2), np.zeros(2))
