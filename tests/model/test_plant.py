"""The motor-robot plant: Assumption 1 (7), the regressor (33), and the power balance."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from rled import Drives, ParameterError, PlanarTwoLink, Plant, RLEDWarning

ARM = PlanarTwoLink.reyes_kelly_2001()
PLANT = Plant(robot=ARM, drives=Drives.baldor_mt4060())


def test_drive_constants_of_section_4() -> None:
    d = PLANT.drives
    np.testing.assert_allclose(d.Km, [15 * 0.573, 15 * 0.382])
    np.testing.assert_array_equal(d.Kb, d.Km)  # K_e = K_a, so K_b = K_m
    np.testing.assert_allclose(d.reflected_inertia, [225 * 12.43e-4] * 2)
    q = np.array([0.3, -0.7])
    np.testing.assert_allclose(PLANT.inertia(q) - ARM.mass_matrix(q), np.diag([0.279675] * 2))


def test_regressor_is_33(rng: np.random.Generator) -> None:
    for q1, q2 in rng.uniform(-np.pi, np.pi, size=(20, 2)):
        s1, s12 = np.sin(q1), np.sin(q1 + q2)
        np.testing.assert_allclose(
            PLANT.regressor(np.array([q1, q2])), [[s1, s12, 0.0], [0.0, 0.0, s12]], atol=1e-15
        )
    m1, m2, l1, lc1, lc2, g0 = 23.902, 3.880, 0.45, 0.091, 0.048, 9.81
    r1, r2, km1, km2 = 2.3, 1.2, 15 * 0.573, 15 * 0.382
    np.testing.assert_allclose(
        PLANT.theta_star,
        [r1 / km1 * (m1 * lc1 + m2 * l1) * g0, r1 / km1 * m2 * lc2 * g0, r2 / km2 * m2 * lc2 * g0],
        rtol=1e-13,
    )
    assert PLANT.columns == ((0, 0), (0, 1), (1, 1))  # m1 = 2, m2 = 1: Assumption 3's blocks


def test_assumption_1(rng: np.random.Generator) -> None:
    d = PLANT.drives
    for q in rng.uniform(-np.pi, np.pi, size=(100, 2)):
        np.testing.assert_allclose(
            PLANT.regressor(q) @ PLANT.theta_star,
            d.resistance / d.Km * ARM.gravity(q),
            rtol=1e-12,
            atol=1e-14,
        )


def test_dynamics_checks_shapes() -> None:
    with pytest.raises(ValueError, match=r"x must have shape \(6,\)"):
        PLANT.dynamics(np.zeros(5), np.zeros(2))


def test_drives_reject_bad_values() -> None:
    with pytest.raises(ParameterError, match=r"motors\.resistance must have 2 positive entries"):
        Drives(
            torque_constant=[1, 1],
            resistance=[-2.3, 1.2],
            inductance=[1, 1],
            rotor_inertia=[1, 1],
            gear_ratio=[1, 1],
        )
    with pytest.raises(ParameterError, match=r"motors\.torque_constant must have 2"):
        Plant(
            robot=ARM,
            drives=Drives(
                torque_constant=[1.0],
                resistance=[1],
                inductance=[1],
                rotor_inertia=[1],
                gear_ratio=[1],
            ),
        )


def test_an_electrical_time_constant_too_short_to_integrate_is_refused() -> None:
    """L = 1e-15 H gave a peak |i| of 133 A on the compiled path and 68 A on the
    reference path (the fuzzing issue): L/R below 1e-7 s is refused by name."""
    with pytest.raises(ParameterError, match=r"motors\.inductance: L/R of joint 1 is 4\.35e-16 s"):
        Drives(
            torque_constant=[0.573, 0.382],
            resistance=[2.3, 1.2],
            inductance=[1e-15, 4.6e-3],
            rotor_inertia=[12.43e-4, 12.43e-4],
            gear_ratio=[15, 15],
        )


def test_back_emf_mismatch_warns() -> None:
    with pytest.warns(RLEDWarning, match="back_emf_constant differs"):
        Drives(
            torque_constant=[1.0],
            resistance=[1],
            inductance=[1],
            rotor_inertia=[1],
            gear_ratio=[1],
            back_emf_constant=[1.05],
        )


X0 = np.array([1.0, -0.5, 1.0, -0.5, 0.0, 0.0])  # i(0) [A], q(0) [rad], dq(0) = 0


def test_power_balance_with_shorted_armatures(power_balance: Callable[..., Any]) -> None:
    """d/dt(½q̇ᵀDq̇ + U_g + ½iᵀLi) = −iᵀRi when u = 0: K_b = K_m makes the rest cancel."""
    tight = power_balance(PLANT, X0, 1e-9)
    loose = power_balance(PLANT, X0, 1e-5)
    assert tight.residual < 1e-8 * tight.initial_energy  # Simpson floor near 1e-9 E(0)
    assert loose.residual > 5 * tight.residual  # the residual follows the solver's tolerance


def test_power_balance_breaks_when_kb_differs_from_km(power_balance: Callable[..., Any]) -> None:
    d = PLANT.drives
    with pytest.warns(RLEDWarning):
        bad = Drives(
            torque_constant=d.torque_constant,
            resistance=d.resistance,
            inductance=d.inductance,
            rotor_inertia=d.rotor_inertia,
            gear_ratio=d.gear_ratio,
            back_emf_constant=1.2 * d.torque_constant,
        )
    off = power_balance(Plant(robot=ARM, drives=bad), X0, 1e-9)
    assert off.residual > 1e-3 * off.initial_energy
