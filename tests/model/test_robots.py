"""The two-link arm: the paper's bounds and the properties (3)-(6) of the model."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from rled import ParameterError, PlanarTwoLink, Robot

ARM = PlanarTwoLink.reyes_kelly_2001()


def test_kg_matches_paper() -> None:
    # Section 4: "k_g = 80.578 [kg m^2/s^2]".
    assert ARM.gravity_gradient_bound() == pytest.approx(80.578, rel=1e-3)


def test_kc_matches_paper_to_its_rounding() -> None:
    # Section 4: "k_c = 0.336 [kg m^2]".  n^2 m2 l1 lc2 = 4 * 3.880 * 0.45 * 0.048 = 0.33523,
    # 0.23 % below the printed value, which is what 4 * 0.084 (m2 l1 lc2 rounded to two
    # significant figures) gives.  The 0.1 % asked for in the issue does not hold for k_c.
    kc = ARM.coriolis_bound()
    assert kc == pytest.approx(4 * 3.880 * 0.45 * 0.048, rel=1e-12)
    assert kc == pytest.approx(0.336, rel=3e-3)
    assert round(kc / 4, 3) == 0.084


def test_kg_bounds_gravity_jacobian_norm(
    rng: np.random.Generator, gravity_jacobian: Callable[[Robot, np.ndarray], np.ndarray]
) -> None:
    worst = 0.0
    for q in rng.uniform(-np.pi, np.pi, size=(500, 2)):
        worst = max(worst, np.linalg.norm(gravity_jacobian(ARM, q), 2))
    assert worst <= ARM.gravity_gradient_bound()
    # The bound is n * max|entry|, within a factor n of the true spectral-norm maximum.
    assert worst > ARM.gravity_gradient_bound() / 2


def test_kc_bounds_coriolis(rng: np.random.Generator) -> None:
    for _ in range(500):
        q, y, s = rng.normal(size=(3, 2)) * 3
        lhs = np.linalg.norm(ARM.coriolis_matrix(q, y) @ s)
        assert lhs <= ARM.coriolis_bound() * np.linalg.norm(y) * np.linalg.norm(s) + 1e-12


def test_frobenius_bounds_are_sound_and_attained(
    rng: np.random.Generator, gravity_jacobian: Callable[[Robot, np.ndarray], np.ndarray]
) -> None:
    """k_g = ((a + b)² + 3b²)^½ and k_c = 2 m2 l1 lc2: never above the paper's forms,
    sound for ‖∂g/∂q‖₂ and ‖C(q, y)s‖, and equal to the Frobenius norms they bound at
    the configurations where those are largest."""
    b = ARM.bounds(np.zeros(2), norm="frobenius")
    paper = ARM.bounds(np.zeros(2))
    m2, l1, lc2 = 3.880, 0.45, 0.048
    assert b.k_c == pytest.approx(2 * m2 * l1 * lc2, rel=1e-12) == paper.k_c / 2
    assert paper.k_g / 2 < b.k_g < paper.k_g
    jac0 = gravity_jacobian(ARM, np.zeros(2))
    assert np.linalg.norm(jac0, "fro") == pytest.approx(b.k_g, rel=1e-8)
    for q in rng.uniform(-np.pi, np.pi, size=(300, 2)):
        assert np.linalg.norm(gravity_jacobian(ARM, q), 2) <= b.k_g
        y, s = rng.normal(size=(2, 2))
        lhs = np.linalg.norm(ARM.coriolis_matrix(q, y) @ s)
        assert lhs <= b.k_c * np.linalg.norm(y) * np.linalg.norm(s) + 1e-12
    with pytest.raises(ParameterError, match="norm must be one of 'paper', 'frobenius'"):
        ARM.bounds(np.zeros(2), norm="spectral")


def test_gravity_is_gradient_of_potential(rng: np.random.Generator) -> None:
    h = 1e-6
    for q in rng.uniform(-np.pi, np.pi, size=(50, 2)):
        grad = [
            (ARM.potential_energy(q + h * e) - ARM.potential_energy(q - h * e)) / (2 * h)
            for e in np.eye(2)
        ]
        np.testing.assert_allclose(grad, ARM.gravity(q), atol=1e-6)


def test_gravity_as_printed_in_section_4(rng: np.random.Generator) -> None:
    m1, m2, l1, lc1, lc2, g0 = 23.902, 3.880, 0.45, 0.091, 0.048, 9.81
    for q1, q2 in rng.uniform(-np.pi, np.pi, size=(20, 2)):
        expected = [
            (m1 * lc1 + m2 * l1) * g0 * np.sin(q1) + m2 * lc2 * g0 * np.sin(q1 + q2),
            m2 * lc2 * g0 * np.sin(q1 + q2),
        ]
        np.testing.assert_allclose(ARM.gravity(np.array([q1, q2])), expected, rtol=1e-13)


def test_gravity_regressor_reproduces_gravity(rng: np.random.Generator) -> None:
    for q in rng.uniform(-np.pi, np.pi, size=(50, 2)):
        np.testing.assert_allclose(
            ARM.gravity_regressor(q) @ ARM.gravity_parameters,
            ARM.gravity(q),
            rtol=1e-13,
            atol=1e-13,
        )


def test_mass_matrix_symmetric_positive_definite(rng: np.random.Generator) -> None:
    for q in rng.uniform(-np.pi, np.pi, size=(50, 2)):
        m = ARM.mass_matrix(q)
        np.testing.assert_array_equal(m, m.T)
        assert np.linalg.eigvalsh(m).min() > 0


@pytest.mark.parametrize("seed", range(5))
def test_property_3_and_4(seed: int) -> None:
    """q̇ᵀ(½Ḋ − C)q̇ = 0 (3) and Ḋ = C + Cᵀ (4), with Ḋ by central differences along q̇."""
    rng = np.random.default_rng(seed)
    q, dq = rng.uniform(-np.pi, np.pi, 2), rng.normal(size=2) * 2
    h = 1e-6
    d_dot = (ARM.mass_matrix(q + h * dq) - ARM.mass_matrix(q - h * dq)) / (2 * h)
    c = ARM.coriolis_matrix(q, dq)
    np.testing.assert_allclose(d_dot, c + c.T, atol=1e-8)
    assert abs(dq @ (0.5 * d_dot - c) @ dq) < 1e-8


def test_bad_parameters_rejected() -> None:
    with pytest.raises(ParameterError, match=r"robot\.masses must have 2 positive entries"):
        PlanarTwoLink(masses=[1.0, -1.0], lengths=[1, 1], com=[0.5, 0.5], inertias=[1, 1])
    with pytest.raises(ParameterError, match=r"robot\.gravity must be a positive number"):
        PlanarTwoLink(
            masses=[1, 1],
            lengths=[1, 1],
            com=[0.5, 0.5],
            inertias=[1, 1],
            gravity_acceleration=float("nan"),
        )
