"""Continuous laws in the sampled loop by emulation (issue 18): they approach the
continuous loop at first order in T (the zero-order hold's half-sample delay), and a law
that measures current is refused."""

from __future__ import annotations

import numpy as np
import pytest

import rled
from rled.control.emulated import Emulated


@pytest.mark.parametrize("kind", ["pd_gravity", "adaptive_pd"])
def test_it_converges_to_the_continuous_loop_at_first_order(
    paper: rled.Scenario, kind: str
) -> None:
    law = paper.regulator(kind)
    kw = {"duration": 1.0, "output_interval": 0.01, "solver": paper.solver}
    cont = rled.simulate(paper.plant, law, paper.initial_state, **kw)  # type: ignore[arg-type]
    err = []
    for T in (1e-3, 1e-4):
        traj = rled.simulate(paper.plant, Emulated(law, T), paper.initial_state, **kw)  # type: ignore[arg-type]
        assert traj.stats.solver == "sampled"
        err.append(np.abs(traj.q - cont.q).max())
    assert 7.0 < err[0] / err[1] < 13.0, err  # first order: a tenth of T, a tenth of the error
    assert err[1] < 1e-3


def test_a_law_that_measures_current_is_refused(paper: rled.Scenario) -> None:
    with pytest.raises(rled.ParameterError, match="Cascade measures the armature currents"):
        Emulated(paper.regulator("cascade"), 1e-3)
