"""The electrical energy ∫ u_j i_j dt of a run is a property of the simulated signal, not
of the output grid (promise 6): checked against the power balance of eq. (1)-(2), which
the energy code does not use, and against a change of the output grid."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import simpson

import rled

#: Section 4's first half second: the armature current's spike at 6 ms and the swing.
DURATION = 0.5
TIGHT = rled.SolverOptions(rtol=1e-10, atol=1e-12)


@pytest.fixture(scope="module")
def fine(paper: rled.Scenario) -> rled.Trajectory:
    """The run sampled every 10 µs, fine enough for Simpson's rule on the samples."""
    return rled.simulate(paper.plant, paper.controller, paper.initial_state,
                         duration=DURATION, output_interval=1e-5, solver=TIGHT)  # fmt: skip


def test_the_energy_is_the_power_balance_of_the_run(
    paper: rled.Scenario, fine: rled.Trajectory
) -> None:
    """Σ_j ∫ u_j i_j dt = ΔH + ∫ iᵀR i dt + ∫ q̇ᵀτ_f dt, H the stored energy (magnetic,
    kinetic of links and rotors, potential: :meth:`rled.Plant.stored_energy`), the two
    losses by Simpson's rule on the 10 µs samples."""
    plant, tr = paper.plant, fine
    x = np.hstack([tr.current, tr.q, tr.dq])
    stored = plant.stored_energy(x[-1]) - plant.stored_energy(x[0])
    joule = simpson(np.sum(plant.drives.resistance * tr.current**2, axis=1), x=tr.t)
    friction = simpson(
        np.einsum("ij,ij->i", tr.dq, np.array([plant.friction_torque(v) for v in tr.dq])), x=tr.t
    )
    assert tr.energy is not None
    assert tr.energy.sum() == pytest.approx(stored + joule + friction, rel=1e-7)
    assert stored > 0.01 * tr.energy.sum()  # the arm took 2.5 %, the rest is copper loss


def test_the_energy_does_not_depend_on_the_output_grid(
    paper: rled.Scenario, fine: rled.Trajectory
) -> None:
    """Sampled every 10 ms the run has the same energy (RODAS writes its outputs from its
    dense output, so the steps are the same), which the samples' trapezoid misses by far
    (the current's spike lies between the first two samples); the metrics report the
    signal's."""
    coarse = rled.simulate(paper.plant, paper.controller, paper.initial_state,
                           duration=DURATION, output_interval=1e-2, solver=TIGHT)  # fmt: skip
    assert coarse.energy is not None and fine.energy is not None
    np.testing.assert_allclose(coarse.energy, fine.energy, rtol=1e-12)
    trapezoid = np.trapezoid(coarse.voltage * coarse.current, coarse.t, axis=0)
    assert np.all(np.abs(trapezoid - coarse.energy) > 0.05 * np.abs(coarse.energy))
    m = rled.metrics(coarse, paper.controller.q_desired)
    np.testing.assert_array_equal(m.electrical_energy, coarse.energy)
