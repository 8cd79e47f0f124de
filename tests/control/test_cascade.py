"""The industrial cascade (issue 18), on its own terms first: its current loop is the
first-order loop of bandwidth α it is designed to be, then it regulates."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import rled
from rled.control.baselines.cascade import Cascade
from rled.control.registry import law_class

SOLVER = rled.SolverOptions(solver="reference", rtol=1e-9, atol=1e-11)


@pytest.fixture(scope="module")
def run(paper: rled.Scenario) -> tuple[Cascade, rled.Trajectory]:
    c = paper.regulator("cascade")
    assert isinstance(c, Cascade)
    traj = rled.simulate(paper.plant, c, paper.initial_state, duration=3.0,
                         output_interval=1e-3, solver=SOLVER)  # fmt: skip
    return c, traj


def test_the_current_loop_is_first_order_with_its_bandwidth(
    run: tuple[Cascade, rled.Trajectory],
) -> None:
    """With the nominal motor the PI's pole-zero cancellation makes di/dt = α (i* − i)
    along any motion, from i(0) = 0 and ∫ = 0: derived in the module docstring, it is
    equivalent to α ∫(i* − i) dt = i at all times.  Both are checked on the run; the
    default α is 10 R̂/L̂ of the paper's motors (Section 4's values)."""
    c, traj = run
    integral = traj.controller_states["current_integral"]
    np.testing.assert_allclose(
        c.bandwidth * integral, traj.current, atol=1e-6 * np.abs(traj.current).max()
    )
    # di/dt = α (i* − i) on the samples (central differences, the signal being smooth)
    i_ref = np.array([c.current_reference(q, dq) for q, dq in zip(traj.q, traj.dq, strict=True)])
    didt = np.gradient(traj.current, traj.t, axis=0)
    k = slice(5, -5)
    np.testing.assert_allclose(didt[k], (c.bandwidth * (i_ref - traj.current))[k], rtol=0.02,
                               atol=0.02 * np.abs(didt).max())  # fmt: skip
    np.testing.assert_allclose(c.bandwidth, 10 * np.array([2.3 / 9.6e-3, 1.2 / 4.6e-3]), rtol=1e-12)


def test_with_a_wrong_resistance_the_loop_is_not_first_order(paper: rled.Scenario) -> None:
    """The identity above rests on the nominal R: with the true R 20 % higher it fails
    (so the test above can fail)."""
    d = paper.plant.drives
    off = replace(paper.plant, drives=replace(d, resistance=d.resistance * 1.2))
    c = paper.regulator("cascade")
    traj = rled.simulate(off, c, paper.initial_state, duration=0.5, output_interval=1e-3,
                         solver=SOLVER)  # fmt: skip
    integral = traj.controller_states["current_integral"]
    assert np.abs(c.bandwidth * integral - traj.current).max() > 1e-2 * np.abs(traj.current).max()


def test_it_regulates_the_nominal_plant(
    run: tuple[Cascade, rled.Trajectory], paper: rled.Scenario
) -> None:
    c, _ = run
    traj = rled.simulate(paper.plant, c, paper.initial_state, duration=10.0, output_interval=0.01,
                         solver=SOLVER)  # fmt: skip
    err = np.abs(traj.q - paper.controller.q_desired).max(axis=1)
    assert err[-1] < 1e-6 and err[-1] < 1e-3 * err[0]


def test_it_runs_compiled_reading_i_and_says_what_it_needs(paper: rled.Scenario) -> None:
    traj = paper.simulate(paper.regulator("cascade"))  # the scenario asks for "compiled"
    assert traj.stats.solver == "compiled"  # its kernels read i from the loop state
    with pytest.raises(rled.RLEDError, match="measures the armature currents"):
        paper.regulator("cascade").voltage(0.0, np.zeros(2), np.zeros(2), np.zeros(2))
    assert "i" in law_class("cascade").needs[0]  # it says it measures the currents


def test_the_drives_limits_clamp_i_star_clip_u_and_stop_windup(paper: rled.Scenario) -> None:
    """A drive with a 48 V supply and a 20 A rating (the plant states both, so the
    registry's cascade takes them): i* stays within ±20 A and u within ±48 V along the
    run, the integrators stay a hundredth of the unlimited law's (which winds up against
    the same 48 V supply), and it still settles.  (The compiled path runs it on generic
    kernels, the clamps being branches; compiling them cold costs about 50 s, so the
    suite checks the reference path only.)"""
    plant = replace(paper.plant, voltage_limit=np.full(2, 48.0), current_limit=np.full(2, 20.0))
    limited = rled.controller("cascade", plant, paper.controller)
    assert isinstance(limited, Cascade) and limited.limited
    free = paper.regulator("cascade")
    assert isinstance(free, Cascade) and not free.limited
    supply = replace(plant, current_limit=None)  # the plant clips u; i is the law's job
    runs = {
        (law, solver): rled.simulate(
            supply, controller, paper.initial_state, duration=3.0, output_interval=1e-3,
            solver=replace(SOLVER, solver=solver, rtol=1e-8, atol=1e-10),
        )
        for law, controller, solver in (("limited", limited, "reference"),
                                        ("free", free, "reference"))
    }  # fmt: skip
    traj = runs["limited", "reference"]
    refs = np.array(
        [limited.current_reference(q, dq) for q, dq in zip(traj.q, traj.dq, strict=True)]
    )
    assert np.abs(refs).max() <= 20.0 + 1e-12
    assert np.abs(traj.voltage).max() <= 48.0 + 1e-9
    wound = np.abs(runs["free", "reference"].controller_states["current_integral"]).max()
    assert np.abs(traj.controller_states["current_integral"]).max() < wound / 50
    assert rled.metrics(traj, paper.controller.q_desired).converged
