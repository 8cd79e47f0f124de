"""The reference solver: accuracy by convergence, and clear failures."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import pytest

import rled
from rled import ParameterError, SimulationError, SolverOptions


def _run(
    sc: rled.Scenario, rtol: float, method: str = "LSODA", solver: str = "reference"
) -> rled.Trajectory:
    return rled.simulate(
        sc.plant,
        sc.controller,
        sc.initial_state,
        duration=5.0,  # the transient, where the error is made
        output_interval=0.05,
        solver=SolverOptions(solver=solver, method=method, rtol=rtol, atol=rtol * 1e-2),
    )


@pytest.fixture(scope="module")
def reference(paper: rled.Scenario) -> rled.Trajectory:
    """A solution none of SciPy's three methods produced: the compiled RODAS at 1e-12 (a
    Rosenbrock method on numba kernels, about 1 s; SciPy's Radau at 1e-12 takes 45 s for
    the first second alone)."""
    return _run(paper, 1e-12, "RODAS5P", solver="compiled")


@pytest.mark.parametrize("method", ["LSODA", "Radau", "BDF"])
def test_error_falls_with_tolerance(
    paper: rled.Scenario, reference: rled.Trajectory, method: str
) -> None:
    errors = [np.abs(_run(paper, tol, method).q - reference.q).max() for tol in (1e-4, 1e-6, 1e-8)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-6


@dataclass(frozen=True)
class _PositiveFeedback:
    """A deliberately destabilising law u = +k q̇, to provoke divergence."""

    n: int = 2
    n_states: int = 0

    def initial_state(self) -> np.ndarray:
        return np.zeros(0)

    def derivative(self, t: float, xc: np.ndarray, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return np.zeros(0)

    def voltage(self, t: float, xc: np.ndarray, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return 1e4 * (dq + 1.0)

    def named_states(self, xc: np.ndarray) -> Mapping[str, np.ndarray]:
        return MappingProxyType({})


def test_divergence_raises(paper: rled.Scenario) -> None:
    assert isinstance(_PositiveFeedback(), rled.Controller)
    with pytest.raises(SimulationError, match="diverged at t ="):
        rled.simulate(
            paper.plant,
            _PositiveFeedback(),
            np.zeros(6),
            duration=10.0,
            solver=SolverOptions(divergence_limit=1e3),
        )


def test_evaluation_budget_raises(paper: rled.Scenario) -> None:
    with pytest.raises(SimulationError, match="max_evaluations = 50"):
        rled.simulate(
            paper.plant,
            paper.controller,
            paper.initial_state,
            duration=50.0,
            solver=SolverOptions(max_evaluations=50),
        )


def test_samples_on_uniform_grid(paper_run: rled.Trajectory) -> None:
    np.testing.assert_allclose(np.diff(paper_run.t), 0.01, rtol=1e-9)
    assert paper_run.t[0] == 0.0 and paper_run.t[-1] == pytest.approx(50.0)
    assert paper_run.q.shape == (5001, 2)
    assert paper_run.controller_states["theta_hat"].shape == (5001, 3)


def test_trajectory_is_immutable(paper_run: rled.Trajectory) -> None:
    with pytest.raises(AttributeError):
        paper_run.t = np.zeros(3)  # type: ignore[misc]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"method": "RK45"},
            r"method must be one of RODAS5P, RODAS, LSODA, Radau, BDF; got 'RK45'",
        ),
        ({"rtol": 0.0}, r"simulation\.rtol must be a positive number; got 0\.0"),
        ({"rtol": 2.0}, r"simulation\.rtol must be at most 0\.01 .*; got 2\.0"),
        ({"rtol": 0.9}, r"simulation\.rtol must be at most 0\.01"),
        ({"atol": -1.0}, r"simulation\.atol must be a positive number"),
        ({"max_evaluations": 0}, r"simulation\.max_evaluations must be a positive integer"),
    ],
)
def test_bad_solver_options(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ParameterError, match=message):
        SolverOptions(**kwargs)  # type: ignore[arg-type]


def test_bad_simulate_arguments(paper: rled.Scenario) -> None:
    with pytest.raises(ParameterError, match=r"initial state must have 6 finite entries"):
        rled.simulate(paper.plant, paper.controller, np.zeros(5), duration=1.0)
    with pytest.raises(ParameterError, match=r"simulation\.duration must be a positive number"):
        rled.simulate(paper.plant, paper.controller, np.zeros(6), duration=-1.0)
    with pytest.raises(ParameterError, match=r"output_interval must not exceed"):
        rled.simulate(paper.plant, paper.controller, np.zeros(6), duration=1.0, output_interval=2.0)
    with pytest.raises(ParameterError, match="controller drives 3 joints but the plant has 2"):
        rled.simulate(paper.plant, rled.OpenLoop(3), np.zeros(6), duration=1.0)
