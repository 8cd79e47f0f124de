"""Runs reduced to their metrics as they ran (``rled.sim.api.summarise_many``, the Monte
Carlo's path): inside the RODAS kernel the reduction gives what the metrics of the kept
trajectories give, on the path asked for, and failures read as the batch's."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest

import rled
from rled.analysis.metrics import SETTLING_BAND, from_rows
from rled.analysis.montecarlo.sampling import draw, sample_scenario, uncertain_parameters
from rled.sim.api import summarise_many


@pytest.mark.parametrize(
    ("method", "kernel", "ran"),
    [(None, "generated", ("RODAS5P", "generated")), ("RODAS5P", "generic", ("RODAS5P", "generic")),
     ("LSODA", "auto", ("LSODA", ""))],
)  # fmt: skip
def test_summaries_are_the_metrics_of_the_batch(
    paper: rled.Scenario,
    method: str | None,
    kernel: str,
    ran: tuple[str, str],
    by_definition: Callable[..., dict[str, np.ndarray]],
    definition_rtol: dict[str, float],
) -> None:
    params = uncertain_parameters(paper)
    plants = [sample_scenario(paper, params, v).plant for v in draw(params, 3, seed=4)]
    opts = replace(paper.solver, method=method, kernel=kernel, rtol=1e-6, atol=1e-6)
    laws = [paper.controller] * len(plants)
    common = dict(duration=8.0, output_interval=0.01, solver=opts)
    batch = rled.simulate_many(plants, laws, paper.initial_state, **common)  # type: ignore[arg-type]
    found = summarise_many(
        plants, laws, paper.initial_state, q_desired=paper.controller.q_desired,
        band=SETTLING_BAND, **common,  # type: ignore[arg-type]
    )  # fmt: skip
    assert (found.stats.integrator, found.stats.kernel) == ran
    assert (batch.stats.integrator, batch.stats.kernel) == ran
    peak_u, peak_i = batch.peak_arrays()
    got = from_rows(found.rows, (found.peak_voltage, found.peak_current))
    for s, m in enumerate(got):
        q_d = paper.controller.q_desired
        want = by_definition(batch.t, batch.q[s], batch.dq[s], batch.current[s],
                             batch.voltage[s], q_d, peaks=(peak_u[s], peak_i[s]),
                             energy=batch.energy[s])  # fmt: skip
        for key, value in want.items():
            rtol = definition_rtol.get(key, 1e-12)
            np.testing.assert_allclose(getattr(m, key), value, rtol=rtol, err_msg=key)
    assert found.stats.nfev == batch.stats.nfev


def test_a_failure_reads_as_in_the_batch(paper: rled.Scenario) -> None:
    opts = replace(paper.solver, max_evaluations=2_000)
    plants, laws = [paper.plant] * 2, [paper.controller] * 2
    common = dict(duration=5.0, solver=opts)
    batch = rled.simulate_many(plants, laws, paper.initial_state, **common)  # type: ignore[arg-type]
    found = summarise_many(
        plants, laws, paper.initial_state, q_desired=paper.controller.q_desired, band=0.02,
        **common,  # type: ignore[arg-type]
    )  # fmt: skip
    assert all(e is not None for e in found.errors)
    assert [str(e) for e in found.errors] == [str(e) for e in batch.errors]
    assert np.isnan(found.peak_voltage).all() and np.isnan(found.peak_current).all()
