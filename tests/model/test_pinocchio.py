"""The closed-form two-link arm against Pinocchio, a rigid-body library nobody here wrote.

The URDF in tests/data describes the same Reyes & Kelly (2001) arm; Pinocchio computes
D without rotors (crba), C(q, q̇)q̇, g(q) and U_g(q) from it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rled
from rled import PlanarTwoLink

pin = pytest.importorskip("pinocchio")

URDF = Path(rled.__file__).parent / "scenarios" / "reyes_kelly_2001.urdf"
ARM = PlanarTwoLink.reyes_kelly_2001()


@pytest.fixture(scope="module")
def model() -> tuple[pin.Model, pin.Data]:
    m = pin.buildModelFromUrdf(str(URDF))
    return m, m.createData()


def test_same_dynamics_at_random_states(
    model: tuple[pin.Model, pin.Data], rng: np.random.Generator
) -> None:
    m, d = model
    assert m.nq == 2 and np.allclose(m.gravity.linear, [0, 0, -9.81])
    u0 = pin.computePotentialEnergy(m, d, np.zeros(2))
    for _ in range(100):
        q, dq = rng.uniform(-np.pi, np.pi, 2), rng.normal(size=2) * 3
        mass = pin.crba(m, d, q)
        mass = np.triu(mass) + np.triu(mass, 1).T  # crba fills the upper triangle
        np.testing.assert_allclose(ARM.mass_matrix(q), mass, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(
            ARM.gravity(q), pin.computeGeneralizedGravity(m, d, q), rtol=1e-12, atol=1e-12
        )
        c = pin.computeCoriolisMatrix(m, d, q, dq)
        np.testing.assert_allclose(ARM.coriolis_matrix(q, dq) @ dq, c @ dq, rtol=1e-11, atol=1e-12)
        assert ARM.potential_energy(q) == pytest.approx(
            pin.computePotentialEnergy(m, d, q) - u0, rel=1e-12, abs=1e-12
        )


def test_kg_bounds_pinocchios_gravity_jacobian(
    model: tuple[pin.Model, pin.Data], rng: np.random.Generator
) -> None:
    m, d = model
    worst = 0.0
    for q in rng.uniform(-np.pi, np.pi, size=(300, 2)):
        jac = pin.computeGeneralizedGravityDerivatives(m, d, q)
        worst = max(worst, np.linalg.norm(jac, 2))
    assert worst <= ARM.gravity_gradient_bound()
