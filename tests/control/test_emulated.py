"""Continuous laws in the sampled loop by emulation (issue 18): they approach the
continuous loop at first order in T (the zero-order hold's half-sample delay), a law that
measures current included, which reads the current sensor."""

from __future__ import annotations

import numpy as np
import pytest

import rled
from rled.control.emulated import Emulated, MultirateCascade


@pytest.mark.parametrize(
    ("kind", "T", "duration"),
    [("pd_gravity", 1e-3, 1.0), ("adaptive_pd", 1e-3, 1.0), ("cascade", 2e-4, 0.3)],
)
def test_it_converges_to_the_continuous_loop_at_first_order(
    paper: rled.Scenario, kind: str, T: float, duration: float
) -> None:
    """The cascade's PI current loop (α = 10 R/L), emulated, with the winding's exact
    hold: its two discrete poles leave the unit circle at T ≈ 0.23 L/R (0.87 ms on the
    paper's joint 2), hence its shorter samples."""
    law = paper.regulator(kind)
    kw = {"duration": duration, "output_interval": 0.01, "solver": paper.solver}
    cont = rled.simulate(paper.plant, law, paper.initial_state, **kw)  # type: ignore[arg-type]
    err = []
    for h in (T, T / 10):
        traj = rled.simulate(paper.plant, Emulated(law, h), paper.initial_state, **kw)  # type: ignore[arg-type]
        assert traj.stats.solver == "sampled"
        err.append(np.abs(traj.q - cont.q).max())
    assert 7.0 < err[0] / err[1] < 13.0, err  # first order: a tenth of T, a tenth of the error
    assert err[1] < 1e-3


def run(paper: rled.Scenario, kind: str, sensors: rled.Sensors) -> rled.Trajectory:
    law = Emulated(paper.regulator(kind), 2e-4)
    return rled.simulate(
        paper.plant, law, paper.initial_state, duration=0.1, output_interval=0.01,
        solver=paper.solver, sensors=sensors,
    )  # fmt: skip


def test_a_law_that_measures_current_reads_the_current_sensor(paper: rled.Scenario) -> None:
    """Current noise moves the cascade's run, reproducibly by seed; it leaves a law that
    measures no current untouched."""
    n = paper.plant.drives.gear_ratio

    def sensors(noise: float, seed: int = 0) -> rled.Sensors:
        return rled.Sensors(n, current_noise=noise, velocity_noise=0.01, seed=seed)

    clean, noisy = run(paper, "cascade", sensors(0.0)), run(paper, "cascade", sensors(0.5))
    assert np.abs(noisy.voltage - clean.voltage).max() > 1.0
    np.testing.assert_array_equal(noisy.q, run(paper, "cascade", sensors(0.5)).q)
    assert np.abs(run(paper, "cascade", sensors(0.5, seed=1)).q - noisy.q).max() > 0
    pd = run(paper, "pd_gravity", sensors(0.0))
    np.testing.assert_array_equal(pd.q, run(paper, "pd_gravity", sensors(0.5)).q)


def test_the_multirate_cascade_converges_as_both_rates_rise(paper: rled.Scenario) -> None:
    """Position loop every T, current loop every T/10: at first order in the rates it
    approaches the continuous cascade, and at T = 1 ms it runs where the single-rate
    emulation at 1 ms, past its stability limit (0.87 ms, module docstring), diverges."""
    law = paper.regulator("cascade")
    kw = {"duration": 0.3, "output_interval": 1e-3, "solver": paper.solver}
    cont = rled.simulate(paper.plant, law, paper.initial_state, **kw)  # type: ignore[arg-type]
    err = []
    for T in (1e-3, 2.5e-4):
        loop = MultirateCascade(law, T / 10, T)  # type: ignore[arg-type]
        traj = rled.simulate(paper.plant, loop, paper.initial_state, **kw)  # type: ignore[arg-type]
        err.append(np.abs(traj.q - cont.q).max())
    assert 2.5 < err[0] / err[1] < 6.0, err  # a quarter of both periods, about a quarter
    with pytest.raises(rled.SimulationError, match="diverged"):
        rled.simulate(paper.plant, Emulated(law, 1e-3), paper.initial_state, **kw)  # type: ignore[arg-type]


def test_the_multirate_cascade_holds_i_star_between_position_samples(
    paper: rled.Scenario,
) -> None:
    """i* changes only every m-th step; with m = 1 the loop is the single-rate emulation
    step for step (the current loop through the law's own voltage and rate)."""
    law = paper.regulator("cascade")
    rng = np.random.default_rng(1)
    samples = [(rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)) for _ in range(9)]
    three = MultirateCascade(law, 1e-4, 3e-4)  # type: ignore[arg-type]
    refs = []
    for q, dq, i in samples:
        three.step(q, dq, i)
        refs.append(three.recorded_states()["current_reference"])
    for k in range(len(samples)):
        expected = law.current_reference(*samples[k - k % 3][:2])  # type: ignore[attr-defined]
        np.testing.assert_array_equal(refs[k], expected)
    one, single = MultirateCascade(law, 1e-4, 1e-4), Emulated(law, 1e-4)  # type: ignore[arg-type]
    for q, dq, i in samples:
        np.testing.assert_allclose(one.step(q, dq, i), single.step(q, dq, i=i), rtol=1e-12)
    states = [x.recorded_states()["current_integral"] for x in (one, single)]
    np.testing.assert_allclose(*states, rtol=1e-12)
    with pytest.raises(rled.ParameterError, match="whole multiple"):
        MultirateCascade(law, 1e-4, 2.5e-4)  # type: ignore[arg-type]
