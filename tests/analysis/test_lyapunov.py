"""The inequality the proof rests on: dW/dt ≤ right side of (27), along runs and at states."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
import pytest

import rled
from rled.analysis.certify.lyapunov import Lyapunov, with_proof_states
from rled.cli import main


def run_with_w(
    sc: rled.Scenario,
    plant: rled.Plant,
    controller: rled.Proposition1,
    x0: np.ndarray,
    duration: float = 20.0,
) -> tuple[rled.Trajectory, object]:
    ctrl = with_proof_states(plant, controller, x0)
    traj = rled.simulate(plant, ctrl, x0, duration=duration, output_interval=0.01, solver=sc.solver)
    return traj, Lyapunov.of(plant, controller).along(traj)


def corner_plant(sc: rled.Scenario, f: list[float]) -> rled.Plant:
    d = sc.plant.drives
    return rled.Plant(
        robot=sc.plant.robot,
        drives=rled.Drives(
            torque_constant=d.torque_constant * f[:2],
            resistance=d.resistance * f[2:4],
            inductance=d.inductance * f[4:],
            rotor_inertia=d.rotor_inertia,
            gear_ratio=d.gear_ratio,
        ),
    )


CASES = {
    "paper": (None, [0, 0, 0, 0, 0, 0], None),
    "moving start": (None, [1.0, -2.0, -0.3, 0.2, 0.5, -0.4], None),
    "other target": (None, [0, 0, 0, 0, 0, 0], [-np.pi / 3, np.pi / 2]),
    "box corner": ([1.1, 0.9, 0.9, 1.1, 1.1, 0.9], [0, 0, 0.1, 0, 0, 0], None),
}


@pytest.mark.parametrize("case", CASES)
def test_dw_below_bound27_along_runs(paper: rled.Scenario, case: str) -> None:
    factors, x0, q_d = CASES[case]
    plant = paper.plant if factors is None else corner_plant(paper, factors)
    c = paper.controller
    if q_d is not None:
        c = replace(c, q_desired=np.array(q_d), phi_desired=plant.regressor(np.array(q_d)))
    traj, v = run_with_w(paper, plant, c, np.array(x0, dtype=float))
    bad = np.flatnonzero(v.dW > v.bound27)
    assert bad.size == 0, (
        f"dW > bound27 at t = {traj.t[bad[0]]}: q = {traj.q[bad[0]]}, dq = {traj.dq[bad[0]]}, "
        f"i = {traj.current[bad[0]]}, dW = {v.dW[bad[0]]}, bound27 = {v.bound27[bad[0]]}"
    )
    assert v.W[0] > v.W[-1] > 0  # W decreases but stays positive (θ̂ → θ̄ ≠ θ*)


def test_dw_is_the_derivative_of_w(paper: rled.Scenario) -> None:
    traj, v = run_with_w(paper, paper.plant, paper.controller, paper.initial_state, 10.0)
    fd = np.gradient(v.W, traj.t)
    late = traj.t > 1.0  # after the millisecond electrical transient
    scale = np.abs(v.dW[late]).max()
    assert np.abs(fd[late][1:-1] - v.dW[late][1:-1]).max() < 1e-3 * scale


def _random_states(
    plant: rled.Plant, c: rled.Proposition1, scale: float, rng: np.random.Generator, count: int
) -> list[tuple[np.ndarray, ...]]:
    out = []
    for _ in range(count):
        v = rng.normal(size=13) * scale
        out.append(
            (v[:2], c.q_desired + v[2:4], v[4:6], v[6:8], plant.theta_star + v[8:11], v[11:13])
        )
    return out


@pytest.mark.parametrize("scale", [1e-3, 0.1, 1.0, 10.0])
def test_dw_below_bound27_at_random_states(
    paper: rled.Scenario, scale: float, rng: np.random.Generator
) -> None:
    for plant in (paper.plant, corner_plant(paper, [0.9, 1.1, 1.1, 0.9, 0.9, 1.1])):
        lyap = Lyapunov.of(plant, paper.controller)
        for state in _random_states(plant, paper.controller, scale, rng, 300):
            _, dw, bound = lyap.at(*state)
            assert dw <= bound, f"dW = {dw} > bound27 = {bound} at (i, q, dq, ϑ, θ̂, ρ) = {state}"


def _electrical_probe(plant: rled.Plant, c: rled.Proposition1, rng: np.random.Generator) -> int:
    """States with q̃ = ϑ = θ̃ = σ = 0, where only ρ and q̇ act: count dW > bound27."""
    lyap = Lyapunov.of(plant, c)
    bad = 0
    for _ in range(300):
        dq, rho = rng.normal(size=2), 3 * rng.normal(size=2)
        theta = plant.theta_star.copy()
        i = rho + (c.phi_desired @ theta) / plant.drives.resistance  # ξ = ρ, σ = 0
        _, dw, bound = lyap.at(i, c.q_desired.copy(), dq, np.zeros(2), theta, rho)
        bad += dw > bound
    return bad


def test_the_check_sees_kb_differing_from_km(
    paper: rled.Scenario, rng: np.random.Generator
) -> None:
    """With K_b ≠ K_m the cancellation of Remark 1 fails and (27) is violated."""
    assert _electrical_probe(paper.plant, paper.controller, rng) == 0
    d = paper.plant.drives
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rled.RLEDWarning)
        off = rled.Drives(
            torque_constant=d.torque_constant,
            resistance=d.resistance,
            inductance=d.inductance,
            rotor_inertia=d.rotor_inertia,
            gear_ratio=d.gear_ratio,
            back_emf_constant=1.5 * d.torque_constant,
        )
    assert (
        _electrical_probe(rled.Plant(robot=paper.plant.robot, drives=off), paper.controller, rng)
        > 10
    )


def test_cli_lyapunov_columns(tmp_path: object, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "short.toml"  # type: ignore[operator]
    path.write_text(rled.embedded_scenarios()["paper"].replace("duration = 50.0", "duration = 3.0"))
    out = tmp_path / "o"  # type: ignore[operator]
    assert main(["run", str(path), "--lyapunov", "--no-figure", "--out", str(out)]) == 0
    assert "dW <= bound27 (27) at all 301 samples" in capsys.readouterr().out
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert header.endswith("theta_hat1,theta_hat2,theta_hat3,W,dW,bound27")
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert np.all(data[:, -2] <= data[:, -1])


def test_cli_lyapunov_refuses_a_sampled_scenario(
    tmp_path: object, capsys: pytest.CaptureFixture[str], sampled_paper_text: str
) -> None:
    path = tmp_path / "sampled.toml"  # type: ignore[operator]
    path.write_text(sampled_paper_text)
    assert main(["run", str(path), "--lyapunov", "--no-figure", "--out", str(tmp_path / "o")]) == 2  # type: ignore[operator]
    assert "--lyapunov needs the continuous-time regulator" in capsys.readouterr().err
