"""plan() resolves the path once, and the path it returns is the path that runs: for each
combination of options, the path object's integrator and kernel set are the ones the
run's stats record, and an option the loops cannot honour is refused in one line."""

from __future__ import annotations

import numpy as np
import pytest

import rled
from rled.control.emulated import Emulated
from rled.control.sampled import SampledProposition1
from rled.sim import generated
from rled.sim.plan import CompiledPath, ReferencePath, SampledPath, plan

KW = {"duration": 0.2, "output_interval": 0.01}


@pytest.mark.parametrize(
    ("options", "kind", "integrator", "kernel"),
    [
        (rled.SolverOptions(), CompiledPath, "RODAS5P", "generated"),
        (rled.SolverOptions(kernel="generic"), CompiledPath, "RODAS5P", "generic"),
        (rled.SolverOptions(method="RODAS"), CompiledPath, "RODAS", "generated"),
        (rled.SolverOptions(method="LSODA"), CompiledPath, "LSODA", ""),
        (rled.SolverOptions(solver="reference"), ReferencePath, "LSODA", ""),
        (rled.SolverOptions(method="Radau"), ReferencePath, "Radau", ""),
    ],
)
def test_a_continuous_law_runs_on_the_path_planned(
    options: rled.SolverOptions, kind: type, integrator: str, kernel: str,
    paper: rled.Scenario,
) -> None:  # fmt: skip
    path = plan([paper.plant], [paper.controller], options)
    assert isinstance(path, kind)
    assert (path.integrator, path.kernel) == (integrator, kernel)
    assert integrator in path.describe()
    ran = rled.simulate(paper.plant, paper.controller, paper.initial_state, solver=options, **KW)
    assert (ran.stats.solver, ran.stats.integrator, ran.stats.kernel) == (
        path.kind, integrator, kernel,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("options", "held", "integrator"),
    [
        (rled.SolverOptions(), "whole", "RODAS5P"),
        (rled.SolverOptions(method="LSODA"), "compiled", "LSODA"),
        (rled.SolverOptions(solver="reference"), "reference", "LSODA"),
    ],
)
def test_a_sampled_regulator_runs_on_the_held_path_planned(
    options: rled.SolverOptions, held: str, integrator: str, paper: rled.Scenario
) -> None:
    law = SampledProposition1(paper.controller, 1e-3)
    path = plan([paper.plant], [law], options)
    assert isinstance(path, SampledPath)
    assert (path.held, path.integrator) == (held, integrator)
    ran = rled.simulate(paper.plant, law, paper.initial_state, solver=options, **KW)
    assert (ran.stats.solver, ran.stats.held, ran.stats.integrator) == ("sampled", held, integrator)


def test_another_sampled_regulator_holds_the_compiled_plant(paper: rled.Scenario) -> None:
    """Only Proposition 1's recursion and a voltage table are compiled whole; any other
    regulator steps in Python over the compiled held plant, and its run says so."""
    law = Emulated(law=paper.regulator("pid"), sample_time=1e-3)
    path = plan([paper.plant], [law], rled.SolverOptions())
    assert isinstance(path, SampledPath) and path.held == "compiled"
    ran = rled.simulate(paper.plant, law, paper.initial_state, **KW)
    assert ran.stats.held == "compiled"


def test_what_cannot_be_honoured_is_refused(paper: rled.Scenario) -> None:
    source = rled.OpenLoop(paper.plant.n)  # no compiled form
    with pytest.raises(rled.ParameterError, match=r"simulation\.kernel = 'generated' names"):
        plan([paper.plant], [source], rled.SolverOptions(kernel="generated"))
    with pytest.raises(rled.ParameterError, match="sensors are modelled in the sampled loop"):
        plan([paper.plant], [paper.controller], rled.SolverOptions(),
             sensors=rled.Sensors(gear_ratio=[15.0, 15.0]))  # fmt: skip
    law = SampledProposition1(paper.controller, 1e-3)
    with pytest.raises(rled.ParameterError, match="cannot mix sampled regulators"):
        plan([paper.plant] * 2, [law, paper.controller], rled.SolverOptions())
    with pytest.raises(rled.ParameterError, match="integrates each interval with LSODA only"):
        plan([paper.plant], [law], rled.SolverOptions(method="BDF"))


def test_a_warm_path_has_compiled_what_it_runs(paper: rled.Scenario) -> None:
    """warm() runs the path's own entry points; a reference path has nothing to compile."""
    assert plan([paper.plant], [rled.OpenLoop(2)], rled.SolverOptions()).warm() == 0.0
    path = plan([paper.plant], [paper.controller], rled.SolverOptions())
    path.warm(summaries=True)
    # the entry points a run and a summary call are compiled (or loaded) by then
    shared = generated.shared_module()
    assert shared.loops.signatures and shared.summaries.signatures
    found = path.summarise(paper.initial_state, q_desired=paper.controller.q_desired, band=0.02,
                           **KW)  # fmt: skip
    assert found.stats.kernel == "generated" and np.all(np.isfinite(found.peak_voltage))


def test_each_plant_of_a_sampled_batch_gets_its_own_held_kernels(paper: rled.Scenario) -> None:
    """A batch whose plants differ in structure (one with viscous friction, which the
    first lacks and the generated kernels of the first fold away): each loop runs on
    kernels resolved for its own plant, so each run is the one it gives alone."""
    from dataclasses import replace

    from rled.model.friction import Friction

    rough = replace(paper.plant, friction=Friction(viscous=np.array([2.0, 1.0]),
                                                   coulomb=np.zeros(2)))  # fmt: skip
    law = SampledProposition1(paper.controller, 1e-3)
    plants = [paper.plant, rough]
    path = plan(plants, [law, law], rled.SolverOptions())
    assert isinstance(path, SampledPath)
    assert path.holds[0].kernels is not path.holds[1].kernels
    batch = rled.simulate_many(plants, [law, law], paper.initial_state, **KW)
    for plant, run in zip(plants, batch.outcomes(), strict=True):
        alone = rled.simulate(plant, law, paper.initial_state, **KW)
        assert isinstance(run, rled.Trajectory)
        np.testing.assert_array_equal(run.q, alone.q)
