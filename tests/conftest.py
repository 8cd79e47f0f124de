"""Shared fixtures: the paper's scenario and its simulated run (computed once)."""

from __future__ import annotations

import importlib.util
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson
from scipy.interpolate import CubicHermiteSpline

import rled


@pytest.fixture(scope="session", autouse=True)
def _skip_without_pinocchio() -> Iterator[None]:
    """Pinocchio is optional (the ``urdf`` extra): without it, a test that builds a URDF
    robot, through the library or the command line, is skipped at that point, with the
    package it needs, instead of failing (a skip is no RLEDError, so main() lets it by)."""
    if importlib.util.find_spec("pinocchio") is not None:
        yield
        return
    from rled.model.robots import pinocchio_model

    def missing() -> None:
        pytest.skip("needs Pinocchio: pip install pin (the test extra has it)")

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(pinocchio_model, "pinocchio", missing)
        yield


@pytest.fixture(scope="session")
def paper() -> rled.Scenario:
    return rled.load_scenario("paper")


@pytest.fixture(scope="session")
def paper_run(paper: rled.Scenario) -> rled.Trajectory:
    return paper.simulate()


@pytest.fixture(scope="session")
def paper_long_run(paper: rled.Scenario) -> rled.Trajectory:
    """100 s at 1 s sampling: long enough for the slowest mode (about −0.2 1/s) to die out."""
    return rled.simulate(
        paper.plant,
        paper.controller,
        paper.initial_state,
        duration=100.0,
        output_interval=1.0,
        solver=paper.solver,
    )


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


@pytest.fixture(scope="session")
def sampled_paper_text() -> str:
    """The embedded paper scenario with a 1 ms sampled-data regulator."""
    return rled.embedded_scenarios()["paper"].replace(
        "epsilon = 0.27 ", "epsilon = 0.27\nsample_time = 0.001\n#"
    )


def _gravity_jacobian(robot: rled.Robot, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """∂g/∂q at q, shape (n, n), by central differences of step h."""
    return np.column_stack(
        [(robot.gravity(q + h * e) - robot.gravity(q - h * e)) / (2 * h) for e in np.eye(q.size)]
    )


@pytest.fixture()
def gravity_jacobian() -> Callable[[rled.Robot, np.ndarray], np.ndarray]:
    return _gravity_jacobian


@dataclass(frozen=True)
class Balance:
    """Energy bookkeeping of an unforced run: residual of E(t) − E(0) + losses, and shares."""

    residual: float
    initial_energy: float
    joule: float
    friction: float


def _power_balance(plant: rled.Plant, x0: np.ndarray, rtol: float) -> Balance:
    """u = 0 for 3 s from x0: dE/dt = −iᵀRi − q̇ᵀτ_f, checked with 0.2 ms Simpson quadrature."""
    tr = rled.simulate(
        plant,
        rled.OpenLoop(plant.n),
        x0,
        duration=3.0,
        output_interval=2e-4,
        solver=rled.SolverOptions(method="Radau", rtol=rtol, atol=rtol * 1e-2),
    )
    energy = np.array([plant.stored_energy(x) for x in np.hstack([tr.current, tr.q, tr.dq])])
    joule = cumulative_simpson(
        np.sum(plant.drives.resistance * tr.current**2, axis=1), x=tr.t, initial=0.0
    )
    fric_power = np.einsum("ij,ij->i", tr.dq, np.array([plant.friction_torque(v) for v in tr.dq]))
    friction = cumulative_simpson(fric_power, x=tr.t, initial=0.0)
    residual = energy - energy[0] + joule + friction
    return Balance(
        float(np.abs(residual).max()), float(energy[0]), float(joule[-1]), float(friction[-1])
    )


@pytest.fixture()
def power_balance() -> Callable[[rled.Plant, np.ndarray, float], Balance]:
    return _power_balance


def _by_definition(
    t: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    i: np.ndarray,
    u: np.ndarray,
    q_d: np.ndarray,
    peaks: tuple[np.ndarray, np.ndarray] | None = None,
    energy: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """rled.analysis.metrics' definitions (its module docstring), written out here for
    one run (q, dq, i, u of shape (T, n)) with SciPy's cubic Hermite spline of q and q̇
    for the signal between the samples: the settling time its last crossing of the band's
    edges (PPoly.solve), the overshoot its largest value past q_d (at the roots of its
    derivative); ``peaks`` (|u|, |i|) where the run has true peaks, else the samples'
    maxima; ``energy`` where the run has the signal's own, else the samples' trapezoid
    (the signal's energy is checked against the power balance and a fine grid by
    tests/sim/test_energy.py)."""
    e = q - q_d
    step = np.abs(q_d - q[0])
    band = 0.02 * np.where(step > 0, step, step.max())
    direction = np.sign(q_d - q[0])
    settle, past = [], []
    for j in range(q.shape[1]):
        spline = CubicHermiteSpline(t, e[:, j], dq[:, j])
        if abs(e[-1, j]) > band[j]:
            settle.append(math.inf)
        else:
            edges = [spline.solve(w, extrapolate=False) for w in (band[j], -band[j])]
            crossings = np.concatenate(edges)
            settle.append(float(crossings.max()) if crossings.size else float(t[0]))
        turns = spline.derivative().roots(extrapolate=False)
        at = np.concatenate([t, turns[np.isfinite(turns)]])
        past.append(float((spline(at) * direction[j]).max()))
    overshoot = np.where(step > 0, 100.0 * np.array(past) / np.where(step > 0, step, 1.0), 0.0)
    return {
        "final_error": np.abs(e[-1]), "settling_time": np.array(settle),
        "peak_voltage": np.abs(u).max(axis=0) if peaks is None else peaks[0],
        "peak_current": np.abs(i).max(axis=0) if peaks is None else peaks[1],
        "overshoot": np.maximum(overshoot, 0.0),
        "electrical_energy": np.trapezoid(u * i, t, axis=0) if energy is None else energy,
    }  # fmt: skip


#: How closely the definitions above agree with rled's: to rounding, but for the band
#: crossings and the turning points, which SciPy finds as eigenvalues and rled by
#: bisection and the quadratic formula.
DEFINITION_RTOL = {"settling_time": 1e-9, "overshoot": 1e-9}


@pytest.fixture()
def by_definition() -> Callable[..., dict[str, np.ndarray]]:
    return _by_definition


@pytest.fixture()
def definition_rtol() -> dict[str, float]:
    """Per metric, the relative tolerance of :func:`_by_definition` against rled."""
    return DEFINITION_RTOL


#: A synthetic three-joint URDF arm under Proposition 1 (tests/data/three_link.urdf).
THREE_LINK = """
title = "synthetic three-joint arm"
[robot]
model = "urdf"
path = "three_link.urdf"
[motors]
torque_constant = [0.573, 0.382, 0.382]
resistance = [2.3, 1.2, 1.2]
inductance = [9.6e-3, 4.6e-3, 4.6e-3]
rotor_inertia = [12.43e-4, 12.43e-4, 12.43e-4]
gear_ratio = [15.0, 15.0, 15.0]
[controller]
KP = [200.0, 200.0, 200.0]
KD = [250.0, 250.0, 250.0]
KV = [90.0, 90.0, 90.0]
Gamma = 500.0
A = [110.0, 110.0, 110.0]
B = [19.0, 19.0, 19.0]
epsilon = 0.27
q_desired = [0.5, 0.7, 0.3]
[simulation]
duration = 5.0
initial = { q = [0.1, -0.2, 0.3] }
"""


@pytest.fixture(scope="session")
def three() -> rled.Scenario:
    return rled.parse_scenario(THREE_LINK, name="three", base_dir=Path(__file__).parent / "data")
