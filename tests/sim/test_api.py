"""rled.simulate is the one place a path is chosen: the path asked for is the path that ran."""

from __future__ import annotations

import numpy as np
import pytest

import rled
from rled.sim.failures import Failure

SHORT = 2.0


def _run(paper: rled.Scenario, controller: object, **kw: object) -> rled.Trajectory:
    return rled.simulate(
        paper.plant,
        controller,
        paper.initial_state,
        duration=SHORT,
        **kw,  # type: ignore[arg-type]
    )


def test_each_path_asked_for_is_the_path_that_ran(paper: rled.Scenario) -> None:
    assert _run(paper, paper.controller).stats.solver == "compiled"  # the default
    assert _run(paper, paper.controller, solver="compiled").stats.solver == "compiled"
    assert _run(paper, paper.controller, solver="reference").stats.solver == "reference"
    options = rled.SolverOptions(solver="reference", method="Radau", rtol=1e-6, atol=1e-8)
    ran = _run(paper, paper.controller, solver=options)
    assert (ran.stats.solver, ran.stats.integrator, ran.stats.rtol) == ("reference", "Radau", 1e-6)
    sampled = _run(paper, rled.SampledProposition1(paper.controller, 1e-3))
    assert (sampled.stats.solver, sampled.stats.held) == ("sampled", "whole")
    sampled = _run(paper, rled.SampledProposition1(paper.controller, 1e-3), solver="reference")
    assert (sampled.stats.solver, sampled.stats.held) == ("sampled", "reference")


def test_the_paths_agree(paper: rled.Scenario) -> None:
    compiled = _run(paper, paper.controller, solver="compiled")
    reference = _run(paper, paper.controller, solver="reference")
    assert np.abs(compiled.q - reference.q).max() < 1e-7


def test_a_law_without_a_compiled_form_runs_on_the_reference_path(paper: rled.Scenario) -> None:
    assert _run(paper, rled.OpenLoop(paper.plant.n), solver="compiled").stats.solver == "reference"


def test_options_that_cannot_be_honoured_are_refused(paper: rled.Scenario) -> None:
    with pytest.raises(rled.ParameterError, match=r"'Radau' is not a method of the compiled path"):
        rled.SolverOptions(solver="compiled", method="Radau")
    assert rled.SolverOptions(method="BDF").solver == "reference"
    with pytest.raises(rled.ParameterError, match="sensors are modelled in the sampled loop"):
        _run(paper, paper.controller, sensors=rled.Sensors(gear_ratio=[15.0, 15.0]))
    with pytest.raises(rled.ParameterError, match="solver must be one of"):
        _run(paper, paper.controller, solver="fast")


def test_results_are_read_only(paper: rled.Scenario) -> None:
    traj = _run(paper, paper.controller)
    for arr in (traj.t, traj.q, traj.dq, traj.current, traj.voltage,
                *traj.controller_states.values()):  # fmt: skip
        assert not arr.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 0.0
    with pytest.raises(TypeError):
        traj.controller_states["theta_hat"] = traj.q  # type: ignore[index]


def test_frozen_records_of_many_fields_take_keywords_only(paper: rled.Scenario) -> None:
    with pytest.raises(TypeError):
        rled.Plant(paper.plant.robot, paper.plant.drives)  # type: ignore[misc]


@pytest.mark.parametrize("path", ["compiled", "reference", "sampled"])
def test_every_path_reports_divergence_from_the_one_table(paper: rled.Scenario, path: str) -> None:
    from dataclasses import replace

    bad = replace(paper.controller, KD=np.array([-5000.0, -5000.0]))
    law = rled.SampledProposition1(bad, 1e-3) if path == "sampled" else bad
    solver = "compiled" if path == "sampled" else path
    with pytest.raises(rled.SimulationError, match=f"diverged at t = .*{path} path") as exc:
        _run(paper, law, solver=solver)
    assert exc.value.kind is Failure.DIVERGED and 0.0 < exc.value.t <= SHORT


def test_simulate_many_records_failures_on_every_path(paper: rled.Scenario) -> None:
    from dataclasses import replace

    bad = replace(paper.controller, KD=np.array([-5000.0, -5000.0]))
    for solver in ("compiled", "reference"):
        batch = rled.simulate_many(
            [paper.plant] * 2, [bad, paper.controller], paper.initial_state,
            duration=SHORT, solver=solver,
        )  # fmt: skip
        assert batch.stats.solver == solver
        assert batch.errors[0] is not None and batch.errors[0].kind is Failure.DIVERGED
        assert batch.errors[1] is None
        alone = _run(paper, paper.controller, solver=solver)
        assert np.abs(batch.trajectory(1).q - alone.q).max() < 1e-7


def test_a_scenario_name_for_a_plant_is_refused_by_name(paper: rled.Scenario) -> None:
    with pytest.raises(rled.ParameterError, match=r"plant must be an rled\.Plant; got str"):
        rled.simulate("paper", paper.controller, paper.initial_state, duration=1.0)  # type: ignore[arg-type]
    with pytest.raises(rled.ParameterError, match=r"controller must be an rled controller"):
        rled.simulate(paper.plant, object(), paper.initial_state, duration=1.0)  # type: ignore[arg-type]


def test_metrics_refuse_a_target_of_the_wrong_size_or_nan(paper_run: rled.Trajectory) -> None:
    with pytest.raises(rled.ParameterError, match=r"q_desired must have 2 finite entries"):
        rled.metrics(paper_run, np.zeros(5))
    with pytest.raises(rled.ParameterError, match=r"q_desired must have 2 finite entries"):
        rled.metrics(paper_run, np.array([np.nan, 0.0]))


def test_true_peaks_cannot_be_made_writable(paper_run: rled.Trajectory) -> None:
    peaks = paper_run.peaks
    assert peaks is not None
    for arr in (peaks.voltage, peaks.current, peaks.voltage_time, peaks.current_time):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 0.0
        with pytest.raises(ValueError):
            arr.setflags(write=True)


@pytest.mark.parametrize("spec", [42, {}, b"paper", ["paper"]])
def test_load_scenario_refuses_what_is_not_a_name_or_path(spec: object) -> None:
    """Issue 48: these raised TypeError from pathlib."""
    with pytest.raises(rled.ScenarioError, match=r"a path to a \.toml file or an embedded"):
        rled.load_scenario(spec)  # type: ignore[arg-type]


def test_a_controller_for_another_robot_is_refused_by_joint_count(paper: rled.Scenario) -> None:
    """The paper's 2-joint regulator on the 6-joint UR5 (issue 48: an IndexError)."""
    ur5 = rled.load_scenario("ur5")
    with pytest.raises(rled.ParameterError, match="controller drives 2 joints but the plant has 6"):
        rled.simulate(ur5.plant, paper.controller, ur5.initial_state, duration=0.1)


def test_check_refuses_an_uncertainty_that_is_not_one(paper: rled.Scenario) -> None:
    with pytest.raises(rled.ParameterError, match=r"uncertainty must be an rled\.Uncertainty"):
        rled.check(paper.plant, paper.controller, paper.initial_state, uncertainty="x")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("paper",), "takes a Scenario"),
        ((None,), "takes a Scenario"),
        (("sc", "160"), "umax must be a positive number"),
        (("sc", None, "x"), "max_cells must be"),
    ],
)
def test_certify_scenario_refuses_bad_arguments_before_any_work(
    paper: rled.Scenario, args: tuple[object, ...], message: str
) -> None:
    """Issue 48: a TypeError or AttributeError, one only after the whole computation."""
    sc = paper if args[0] == "sc" else args[0]
    umax = args[1] if len(args) > 1 else None
    cells = args[2] if len(args) > 2 else 2000
    with pytest.raises(rled.ParameterError, match=message):
        rled.certify_scenario(sc, umax=umax, max_cells=cells)  # type: ignore[arg-type]


def test_the_api_names_a_wrong_argument_instead_of_failing_inside(
    paper: rled.Scenario, paper_run: rled.Trajectory
) -> None:
    """A fresh hostile pass over the Python API (issue 48): each of these raised a
    ValueError from numpy's broadcasting or an AttributeError deep inside."""
    with pytest.raises(
        rled.ParameterError, match=r"x0 must be one finite state .* got shape \(3, 2\)"
    ):
        rled.simulate_many([paper.plant], [paper.controller], np.zeros((3, 2)), duration=0.1)
    with pytest.raises(rled.ParameterError, match="metrics takes a Trajectory"):
        rled.metrics("run", paper.controller.q_desired)  # type: ignore[arg-type]
    with pytest.raises(rled.ScenarioError, match=r"a scenario is TOML text \(a str\); got int"):
        rled.parse_scenario(42)  # type: ignore[arg-type]
    with pytest.raises(rled.ParameterError, match=r"check takes an rled\.Plant"):
        rled.check("paper", paper.controller, paper.initial_state)  # type: ignore[arg-type]
    with pytest.raises(rled.ParameterError, match="computed_tune takes a Budget"):
        rled.computed_tune(paper, budget=None, settings=None)  # type: ignore[arg-type]
    with pytest.raises(rled.ParameterError, match="q_desired must have 2 finite entries"):
        rled.summarise_many([paper.plant], [paper.controller], paper.initial_state,
                            q_desired=np.zeros(3), band=0.02, duration=0.1)  # fmt: skip
