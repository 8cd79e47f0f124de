"""Proposition 1's sampled loop compiled whole (sensors, Tustin regulator and held plant
in numba, ``rled.sim.sampled_kernel``) against the loop in Python (``rled.sim.zoh``,
the regulator's own ``step`` and the plant under LSODA): the same run to the
integrators' tolerance, on the path asked for, with the same failures."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import rled
from rled.control.playback import Playback
from rled.control.sampled import SampledProposition1

TIGHT = dict(rtol=1e-10, atol=1e-12)


def _both(
    plant: rled.Plant, law: SampledProposition1, x0: np.ndarray, duration: float,
    sensors: rled.Sensors | None = None, method: str | None = None,
) -> tuple[rled.Trajectory, rled.Trajectory]:  # fmt: skip
    runs = []
    for m in (method, "LSODA"):
        opts = rled.SolverOptions(method=m, **TIGHT)  # type: ignore[arg-type]
        runs.append(rled.simulate(plant, law, x0, duration=duration, solver=opts,
                                  sensors=sensors))  # fmt: skip
    return runs[0], runs[1]


@pytest.mark.parametrize("velocity", ["measured", "difference"])
def test_the_compiled_loop_is_the_python_loop(paper: rled.Scenario, velocity: str) -> None:
    """With an encoder, position and velocity noise: the regulator reads the same
    quantized samples (θ̂ is a function of them alone), so θ̂ agrees to rounding and the
    plant to the integrators' tolerance."""
    sensors = rled.Sensors(paper.plant.drives.gear_ratio, counts_per_revolution=4096,
                           noise=1e-4, velocity_noise=0.01, seed=5)  # fmt: skip
    law = SampledProposition1(paper.controller, 2e-4, velocity=velocity)
    whole, python = _both(paper.plant, law, paper.initial_state, 0.4, sensors)
    assert (whole.stats.integrator, whole.stats.held) == ("RODAS5P", "whole")
    assert (python.stats.integrator, python.stats.held) == ("LSODA", "compiled")
    np.testing.assert_allclose(whole.q, python.q, atol=1e-8)
    np.testing.assert_allclose(whole.current, python.current, atol=1e-6)
    np.testing.assert_allclose(whole.voltage, python.voltage, atol=1e-5)
    np.testing.assert_allclose(
        whole.controller_states["theta_hat"], python.controller_states["theta_hat"],
        atol=1e-9,
    )  # fmt: skip
    assert whole.peaks is not None and python.peaks is not None
    np.testing.assert_allclose(whole.peaks.voltage, python.peaks.voltage, rtol=1e-6)
    np.testing.assert_allclose(whole.peaks.current, python.peaks.current, rtol=1e-6)
    assert whole.energy is not None and python.energy is not None
    np.testing.assert_allclose(whole.energy, python.energy, rtol=1e-6)


def test_anti_windup_under_a_voltage_limit(paper: rled.Scenario) -> None:
    """A limited plant (generic kernels, RODAS named) and conditional integration: the
    held z and the clipped voltage as the Python loop has them."""
    limit = np.array([24.0, 12.0])
    plant = rled.Plant(robot=paper.plant.robot, drives=paper.plant.drives, voltage_limit=limit)
    law = SampledProposition1(replace(paper.controller, voltage_limit=limit, anti_windup=True),
                              1e-3)  # fmt: skip
    whole, python = _both(plant, law, paper.initial_state, 1.0, method="RODAS5P")
    assert (whole.stats.kernel, whole.stats.held) == ("generic", "whole")
    assert np.abs(whole.voltage).max() <= 24.0 + 1e-9
    np.testing.assert_allclose(whole.q, python.q, atol=1e-8)
    np.testing.assert_allclose(
        whole.controller_states["theta_hat"], python.controller_states["theta_hat"],
        atol=1e-7,
    )  # fmt: skip


def test_a_divergence_reads_as_in_the_python_loop(paper: rled.Scenario) -> None:
    """The backward-difference velocity at T = 1 ms destabilises the paper's loop."""
    law = SampledProposition1(paper.controller, 1e-3, velocity="difference")
    errors = []
    for method in (None, "LSODA"):
        with pytest.raises(rled.SimulationError) as info:
            rled.simulate(paper.plant, law, paper.initial_state, duration=2.0,
                          solver=rled.SolverOptions(method=method))  # fmt: skip
        errors.append(info.value)
    assert errors[0].kind == errors[1].kind and errors[0].t == pytest.approx(errors[1].t)


def test_the_noise_table_is_what_measure_draws(paper: rled.Scenario) -> None:
    sensors = rled.Sensors(paper.plant.drives.gear_ratio, noise=1e-3, velocity_noise=0.1,
                           seed=9)  # fmt: skip
    q_noise, dq_noise = sensors.noise_table(5, 2)
    sensors.reset()
    q, dq = np.array([0.3, -0.2]), np.array([1.0, 2.0])
    for k in range(5):
        qm, dqm = sensors.measure(q, dq)
        np.testing.assert_array_equal(qm, q + q_noise[k])
        np.testing.assert_array_equal(dqm, dq + dq_noise[k])


def test_a_played_table_runs_whole_as_in_python(paper: rled.Scenario) -> None:
    """A voltage table (an identification experiment) compiled whole: the plant's states
    are those of the Python loop over the same held plant on RODAS, bit for bit (the same
    intervals on the same kernels), current limited; and, voltage limited, those of
    LSODA's loop to the tolerance; zero volts after the table's last row."""
    from rled.sim.plan import SampledPath, plan
    from rled.sim.zoh import simulate_sampled

    volts = np.array([30.0, 30.0])
    clipped = replace(paper.plant, voltage_limit=volts)
    limited = replace(clipped, current_limit=np.array([6.0, 3.0]))
    T, rng = 1e-3, np.random.default_rng(3)
    table = rng.normal(0.0, 20.0, (300, 2))
    law = Playback(voltages=table, sample_time=T)
    x0, rodas = paper.initial_state, rled.SolverOptions(method="RODAS5P", **TIGHT)  # type: ignore[arg-type]
    whole = rled.simulate(limited, law, x0, duration=0.4, output_interval=T, solver=rodas)
    path = plan([limited], [law], rodas)
    assert isinstance(path, SampledPath) and whole.stats.held == "whole"
    python = simulate_sampled(limited, law, x0, duration=0.4, output_interval=T,
                              options=path.options, sensors=None,
                              held=replace(path.holds[0], whole=False))  # fmt: skip
    assert (python.stats.held, python.stats.integrator) == ("compiled", "RODAS5P")
    np.testing.assert_array_equal(whole.q, python.q)
    np.testing.assert_array_equal(whole.current, python.current)
    np.testing.assert_allclose(whole.voltage, python.voltage, rtol=1e-13, atol=1e-13)
    assert np.abs(whole.current).max() >= 6.0 * (1 - 1e-3)  # the limit acts
    for a, b in ((whole, python), _both(clipped, law, x0, 0.4, method="RODAS5P")):  # type: ignore[arg-type]
        assert a.peaks is not None and b.peaks is not None
        assert a.energy is not None and b.energy is not None
        np.testing.assert_allclose(a.q, b.q, atol=1e-8)
        np.testing.assert_allclose(a.peaks.current, b.peaks.current, rtol=1e-6)
        np.testing.assert_allclose(a.peaks.voltage, b.peaks.voltage, rtol=1e-6)
        np.testing.assert_allclose(a.energy, b.energy, rtol=1e-6)
    free = rled.simulate(clipped, law, x0, duration=0.4, output_interval=T, solver=rodas)
    np.testing.assert_array_equal(free.voltage[:300], np.clip(table, -volts, volts))
    np.testing.assert_array_equal(free.voltage[300:], 0.0)  # after the table: u = 0
    assert whole.controller_states == {}
