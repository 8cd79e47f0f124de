"""Reported peaks are those of the simulated signal, whatever the output interval: checked
against an independent fine-grid solve (SciPy Radau at 1 µs), on every path."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import rled
from rled.sim.peaks import candidate_intervals
from rled.sim.reference import closed_loop

FINE_END = 0.02  # s: the Section 4 spikes are at 2.5 ms and 6.2 ms


def fine_peaks(paper: rled.Scenario) -> tuple[np.ndarray, np.ndarray]:
    """max |u|, |i| over [0, 20 ms] from Radau (rtol 1e-11) sampled every microsecond."""
    c, plant = paper.controller, paper.plant
    y0 = np.concatenate((paper.initial_state, c.initial_state()))
    t = np.linspace(0.0, FINE_END, 20_001)
    sol = solve_ivp(closed_loop(plant, c), (0.0, FINE_END), y0, method="Radau", t_eval=t,
                    rtol=1e-11, atol=1e-12)  # fmt: skip
    y, n = sol.y.T, plant.n
    u = np.array(
        [c.voltage(0.0, s[3 * n :], s[n : 2 * n], s[2 * n : 3 * n]) for s in y]
    )  # no limits in Section 4: applied = commanded
    return np.abs(u).max(axis=0), np.abs(y[:, :n]).max(axis=0)


@pytest.fixture(scope="module")
def fine(paper: rled.Scenario) -> tuple[np.ndarray, np.ndarray]:
    return fine_peaks(paper)


def test_the_fine_solve_sees_what_the_samples_miss(
    fine: tuple[np.ndarray, np.ndarray], paper_run: rled.Trajectory
) -> None:
    """The samples of the default run under-report the current (34.7 A against 44.1 A)."""
    assert np.abs(paper_run.current).max(axis=0)[0] < 0.8 * fine[1][0]


@pytest.mark.parametrize("interval", [0.01, 0.05])
@pytest.mark.parametrize(
    ("solver", "method"), [("compiled", "RODAS5P"), ("compiled", "LSODA"), ("reference", None)]
)
def test_reported_peaks_are_the_signal_s(
    paper: rled.Scenario,
    fine: tuple[np.ndarray, np.ndarray],
    interval: float,
    solver: str,
    method: str | None,
) -> None:
    options = replace(paper.solver, solver=solver, method=method)
    sc = replace(paper, output_interval=interval, solver=options)
    traj = sc.simulate()
    m = rled.metrics(traj, sc.controller.q_desired)
    late = traj.t > FINE_END
    # the rest of the run stays below the early peaks, so they are the run's peaks
    truth_u = np.maximum(fine[0], np.abs(traj.voltage[late]).max(axis=0))
    truth_i = np.maximum(fine[1], np.abs(traj.current[late]).max(axis=0))
    np.testing.assert_allclose(m.peak_voltage, truth_u, rtol=5e-3)
    np.testing.assert_allclose(m.peak_current, truth_i, rtol=5e-3)
    assert traj.peaks is not None and np.all(traj.peaks.current_time < FINE_END)


def test_rodas_peaks_come_from_its_own_steps_to_the_tolerance(
    paper: rled.Scenario, fine: tuple[np.ndarray, np.ndarray]
) -> None:
    """RODAS tracks the peaks on its accepted steps and their dense output: at the
    default rtol 1e-8 they equal the fine Radau solve to 1e-6 relative, with a 0.1 s
    output grid as with a 10 ms one."""
    for interval in (0.01, 0.1):
        options = replace(paper.solver, method="RODAS5P")
        traj = replace(paper, output_interval=interval, solver=options).simulate()
        assert traj.stats.integrator == "RODAS5P" and traj.peaks is not None
        np.testing.assert_allclose(traj.peaks.voltage, fine[0], rtol=1e-6)
        np.testing.assert_allclose(traj.peaks.current, fine[1], rtol=1e-6)


def test_sampled_loop_peaks_between_samples(sampled_paper_text: str) -> None:
    """The held voltage between samples and the current it drives: the refined peaks equal
    an independent Radau solve of each hold interval, at either output interval."""
    text = sampled_paper_text.replace("duration = 50.0", "duration = 0.5")
    found = []
    for interval in (0.01, 0.05):
        sc = rled.parse_scenario(
            text.replace("output_interval = 0.01", f"output_interval = {interval}")
        )
        traj = sc.simulate()
        found.append(rled.metrics(traj, sc.controller.q_desired))
    # independent: every 1 ms hold interval of the first 20 ms, Radau with dense output
    sc = rled.parse_scenario(text.replace("output_interval = 0.01", "output_interval = 0.001"))
    every = sc.simulate()
    x = np.hstack((every.current, every.q, every.dq))
    peak_i = np.zeros(2)
    for k in range(20):
        held = every.voltage[k]
        sol = solve_ivp(lambda t, y, u=held: sc.plant.dynamics(y, u), (0.0, 1e-3), x[k],
                        method="Radau", rtol=1e-11, atol=1e-12, dense_output=True)  # fmt: skip
        s = sol.sol(np.linspace(0.0, 1e-3, 1001)).T
        peak_i = np.maximum(peak_i, np.abs(s[:, :2]).max(axis=0))
    for m in found:
        np.testing.assert_allclose(m.peak_current, peak_i, rtol=5e-3)
        np.testing.assert_allclose(m.peak_voltage, np.abs(every.voltage).max(axis=0), rtol=1e-12)


def test_candidate_intervals_flank_each_local_maximum() -> None:
    values = np.array([[0.0], [3.0], [1.0], [2.0], [5.0], [4.0]])
    assert candidate_intervals(values, count=2) == [0, 1, 3, 4]


def test_a_peak_that_could_not_be_refined_says_so(
    paper: rled.Scenario, fine: tuple[np.ndarray, np.ndarray], tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    """LSODA's re-integrations for the peaks denied all but one step: the samples stand,
    which miss the current's spike (the fine Radau solve's), and the run, its metrics,
    ``summary.json`` and ``rled run``'s stderr name the intervals; resolved, none."""
    from rled.cli import main
    from rled.sim import compiled

    sc = replace(paper, duration=0.5, solver=replace(paper.solver, method="LSODA"))
    resolved = sc.simulate()
    assert resolved.peaks is not None and resolved.peaks.unresolved.size == 0
    monkeypatch.setattr(compiled, "REFINE_STEPS", 1)
    traj = sc.simulate()
    assert traj.peaks is not None and 0.0 in traj.peaks.unresolved  # the first interval
    m = rled.metrics(traj, sc.controller.q_desired)
    np.testing.assert_array_equal(m.peaks_unresolved_at, traj.peaks.unresolved)
    assert m.peak_current[0] < 0.8 * fine[1][0]  # the samples' lower bound, and it says so
    text = rled.embedded_scenarios()["paper"].replace(
        "duration = 50.0", 'duration = 0.5\nmethod = "LSODA"'
    )
    (tmp_path / "s.toml").write_text(text)
    assert main(["run", str(tmp_path / "s.toml"), "--no-figure", "--out", str(tmp_path / "o")]) == 0
    assert "the peaks rest on the output samples" in capsys.readouterr().err
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert 0.0 in summary["peaks_unresolved_at"]
