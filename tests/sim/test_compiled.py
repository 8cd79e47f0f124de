"""The compiled path against the reference path, and its generated rigid-body model."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import rled
from rled.analysis.montecarlo.sampling import draw, sample_scenario, uncertain_parameters
from rled.cli import main
from rled.model.rigid_body import FourierDynamics
from rled.model.robots.urdf import URDFRobot
from rled.sim import generated
from rled.sim.compiled import pack
from rled.sim.options import SolverOptions

DATA = Path(__file__).parent.parent / "data"


def reference(sc: rled.Scenario) -> rled.Scenario:
    return replace(sc, solver=replace(sc.solver, solver="reference"))


@pytest.mark.parametrize(
    "robot",
    [
        rled.PlanarTwoLink.reyes_kelly_2001(),
        URDFRobot(path=Path(rled.__file__).parent / "scenarios" / "reyes_kelly_2001.urdf"),
        URDFRobot(path=DATA / "three_link.urdf"),
        URDFRobot(path=Path(rled.__file__).parent / "scenarios" / "ur5_robot.urdf"),
        URDFRobot(path=Path(rled.__file__).parent / "scenarios" / "puma560.urdf"),
    ],
    ids=["closed-form", "urdf-2", "urdf-3", "ur5", "puma560"],
)
def test_generated_rigid_body_terms_equal_the_robot(
    robot: rled.Robot, rng: np.random.Generator
) -> None:
    fd = FourierDynamics.of([robot])
    for _ in range(20):
        q, dq = rng.uniform(-np.pi, np.pi, robot.n), rng.normal(0.0, 2.0, robot.n)
        mass, h, g = fd.evaluate(q, dq)
        refs = robot.mass_matrix(q), robot.coriolis_matrix(q, dq) @ dq, robot.gravity(q)
        for ours, ref, digits in zip((mass, h, g), refs, (1e-12, 1e-11, 1e-11), strict=True):
            # to rounding, relative to the largest entry (kg m², N m)
            np.testing.assert_allclose(ours, ref, atol=digits * max(1.0, np.abs(ref).max()))


@pytest.mark.parametrize("method", ["RODAS5P", "RODAS", "LSODA"])
def test_nominal_paper_run_matches_the_reference(paper: rled.Scenario, method: str) -> None:
    ours = replace(paper, solver=replace(paper.solver, method=method)).simulate()
    theirs = reference(paper).simulate()
    assert ours.stats.integrator == method and theirs.stats.integrator == "LSODA"
    assert (ours.stats.solver, theirs.stats.solver) == ("compiled", "reference")
    assert np.abs(ours.q - theirs.q).max() < 1e-7
    assert np.abs(ours.current - theirs.current).max() < 1e-5
    assert np.abs(ours.voltage - theirs.voltage).max() < 1e-5
    th = ours.controller_states["theta_hat"] - theirs.controller_states["theta_hat"]
    assert np.abs(th).max() < 1e-5
    # the signal's energy: the RODAS observer's Simpson sums or LSODA's energy states,
    # against Gauss-Legendre on SciPy's dense output
    assert ours.energy is not None and theirs.energy is not None
    np.testing.assert_allclose(ours.energy, theirs.energy, rtol=1e-6)


def test_perturbed_batch_matches_each_reference_run(paper: rled.Scenario) -> None:
    """Four plants of the ±10 % box in one stacked batch, each against its own SciPy run
    at tight tolerance over the 5 s transient (the accuracy is checked off the nominal
    plant, too)."""
    params = uncertain_parameters(paper)
    samples = [sample_scenario(paper, params, v) for v in draw(params, 4, seed=11)]
    short = SolverOptions(rtol=1e-8, atol=1e-10)
    runs = rled.simulate_many(
        [s.plant for s in samples], [paper.controller] * 4, paper.initial_state,
        duration=5.0, output_interval=0.01, solver=short,
    ).outcomes()  # fmt: skip
    tight = SolverOptions(solver="reference", rtol=1e-11, atol=1e-13)
    for s, run in zip(samples, runs, strict=True):
        assert isinstance(run, rled.Trajectory)
        ref = rled.simulate(
            s.plant, paper.controller, paper.initial_state, duration=5.0, solver=tight
        )
        assert np.abs(run.q - ref.q).max() < 1e-7


@pytest.mark.parametrize("method", ["RODAS5P", "LSODA"])
def test_three_joint_robot_matches_the_reference(three: rled.Scenario, method: str) -> None:
    ours = replace(three, solver=replace(three.solver, method=method)).simulate()
    theirs = reference(three).simulate()
    assert ours.n == 3 and ours.stats.integrator == method
    assert np.abs(ours.q - theirs.q).max() < 1e-7
    assert np.abs(ours.voltage - theirs.voltage).max() < 1e-4


def test_limits_friction_and_anti_windup_match_the_reference(paper: rled.Scenario) -> None:
    """The current limit switches the right-hand side on and off (it chatters at the
    limit, so no tight reference exists); the two solvers cross the switches at other
    steps, so currents agree to 1e-2 A (0.05 % of the 20 A limit), positions to 1e-6."""
    extra = (
        "gear_ratio = [15.0, 15.0]\nvoltage_limit = [60.0, 40.0]\n"
        "current_limit = [20.0, 3.0]\n"
        "viscous_friction = [0.002, 0.001]\ncoulomb_friction = [0.01, 0.02]\n"
        'friction_side = "motor"'
    )
    text = (
        rled.embedded_scenarios()["paper"]
        .replace("gear_ratio = [15.0, 15.0]", extra)
        .replace("epsilon = 0.27", "epsilon = 0.27\nanti_windup = true")
        .replace("duration = 50.0", "duration = 8.0")
    )
    sc = rled.parse_scenario(text, name="limited")
    ours, theirs = sc.simulate(), reference(sc).simulate()
    assert np.abs(ours.voltage).max(axis=0) == pytest.approx([60.0, 40.0])
    assert np.abs(ours.current).max(axis=0)[1] == pytest.approx(3.0, abs=1e-2)
    assert np.abs(ours.q - theirs.q).max() < 1e-6
    assert np.abs(ours.current - theirs.current).max() < 1e-2
    # the limited voltage's energy: 1e-2 A of chatter on 3-20 A, so 1e-3 relative
    assert ours.energy is not None and theirs.energy is not None
    np.testing.assert_allclose(ours.energy, theirs.energy, rtol=1e-3)


def test_a_diverging_plant_is_reported_and_spares_its_batch(paper: rled.Scenario) -> None:
    bad = replace(paper.controller, KD=np.array([-5000.0, -5000.0]))
    runs = rled.simulate_many(
        [paper.plant, paper.plant], [bad, paper.controller], paper.initial_state,
        duration=5.0, output_interval=0.01,
    ).outcomes()  # fmt: skip
    assert isinstance(runs[0], rled.SimulationError) and "diverged" in str(runs[0])
    alone = rled.simulate(paper.plant, paper.controller, paper.initial_state, duration=5.0)
    assert isinstance(runs[1], rled.Trajectory) and runs[1].stats.solver == "compiled"
    assert np.abs(runs[1].q - alone.q).max() < 1e-7
    with pytest.raises(rled.SimulationError, match="diverged"):
        rled.simulate(paper.plant, bad, paper.initial_state, duration=5.0)


def test_evaluation_budget_and_wrong_controller(paper: rled.Scenario) -> None:
    with pytest.raises(rled.SimulationError, match=r"max_evaluations = 100 .*compiled path"):
        rled.simulate(
            paper.plant, paper.controller, paper.initial_state, duration=5.0,
            solver=SolverOptions(max_evaluations=100),
        )  # fmt: skip
    source = rled.OpenLoop(paper.plant.n)  # a law with no compiled form
    with pytest.raises(rled.ParameterError, match="compiled_law"):
        pack([paper.plant], [source])
    # a compiled integrator or kernel set named for it cannot be honoured: one line
    for opts, named in (
        (SolverOptions(method="RODAS5P"), "simulation.method = 'RODAS5P'"),
        (SolverOptions(kernel="generic"), "simulation.kernel = 'generic'"),
    ):
        message = rf"^{named} names the compiled path, and OpenLoop has no compiled form; drop"
        with pytest.raises(rled.ParameterError, match=message):
            rled.simulate(paper.plant, source, paper.initial_state, duration=0.1, solver=opts)
    # by default (no integrator named), it runs on the reference path by itself
    ran = rled.simulate(paper.plant, source, paper.initial_state, duration=0.1).stats
    assert (ran.solver, ran.integrator) == ("reference", "LSODA")


def test_an_lsoda_failure_holds_the_last_reached_state(paper: rled.Scenario) -> None:
    from rled.sim.compiled import _integrate
    from rled.sim.generated import generic_module, linear_module
    from rled.sim.packing import CompiledModel
    from rled.sim.rodas import KernelSet

    model = CompiledModel.pack([paper.plant] * 2, [paper.controller.compiled_law()] * 2)
    w = model.width
    y0 = np.zeros((2, w))
    y0[:, : paper.initial_state.size] = paper.initial_state
    limits = np.array([1e6, 1e9, 0.0])  # the evaluation budget is not what stops it
    args = (model.params, model.ints, np.zeros((2, 2)), limits, np.empty(2 * w))
    t = np.linspace(0.0, 1.0, 11)
    found = KernelSet("generic", generic_module(model.kernel), linear_module())
    Y, _, message, t_stop = _integrate(found, y0.ravel(), t, args, w,
                                       SolverOptions(max_evaluations=5))  # fmt: skip
    assert message.startswith("LSODA: ") and Y.shape == (2, 11, w) and 0.0 < t_stop < 1.0
    assert np.all(np.isfinite(Y))
    # odeint leaves the rows it never reached unset; ours repeat the last state reached
    moved = np.flatnonzero(np.any(Y[0, 1:] != Y[0, :-1], axis=1))
    assert moved.size and np.all(Y[:, moved[-1] + 1 :] == Y[:, -1:])
    assert moved[-1] + 1 < 10  # it did stop early


def test_cli_solver_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The path that ran, as the manifest records it: by default (the compiled path
    built) RODAS on the kernels generated for the paper's loop; with --solver reference,
    SciPy's LSODA."""
    monkeypatch.setattr(generated, "shared_compiled", lambda: True)
    assert main(["run", "--no-figure", "--out", str(tmp_path / "c")]) == 0
    assert "compiled path ready in" in capsys.readouterr().out
    ran = json.loads((tmp_path / "c" / "manifest.json").read_text())
    assert (ran["solver"], ran["integrator"], ran["kernel"]) == ("compiled", "RODAS5P", "generated")
    assert main(["run", "--no-figure", "--solver", "reference", "--out", str(tmp_path / "r")]) == 0
    assert "compiled path ready" not in capsys.readouterr().out
    ran = json.loads((tmp_path / "r" / "manifest.json").read_text())
    assert (ran["solver"], ran["integrator"], ran["kernel"]) == ("reference", "LSODA", "")
    ours = np.loadtxt(tmp_path / "c" / "trajectory.csv", delimiter=",", skiprows=1)
    theirs = np.loadtxt(tmp_path / "r" / "trajectory.csv", delimiter=",", skiprows=1)
    assert np.abs(ours[:, 1:3] - theirs[:, 1:3]).max() < 1e-7


def test_bad_solver_name(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = rled.embedded_scenarios()["paper"].replace(
        "duration = 50.0", 'duration = 50.0\nsolver = "fast"'
    )
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert "simulation.solver must be one of compiled, reference; got 'fast'" in err
    assert main(["run", "--solver", "fast"]) == 2


@pytest.mark.parametrize(
    ("method", "tol", "volts"), [("RODAS5P", 1e-9, 1e-5), ("LSODA", 1e-10, 1e-8)]
)
def test_sampled_loop_on_the_compiled_plant_matches_the_reference(
    sampled_paper_text: str, method: str, tol: float, volts: float
) -> None:
    """The zero-order-hold loop: the compiled plant (held_plant) against the plant's Python
    right-hand side under LSODA, same regulator, rtol 1e-8 (RODAS's error norm is the
    root mean square, LSODA's the max: a tenfold looser bound for it)."""
    text = sampled_paper_text.replace("duration = 50.0", "duration = 2.0")
    sc = rled.parse_scenario(text, name="sampled")
    ours = replace(sc, solver=replace(sc.solver, method=method)).simulate()
    theirs = reference(sc).simulate()
    assert (ours.stats.integrator, ours.stats.held) == (
        method,
        "whole" if method == "RODAS5P" else "compiled",
    )
    assert (theirs.stats.integrator, theirs.stats.held) == ("LSODA", "reference")
    assert np.abs(ours.q - theirs.q).max() < tol
    assert np.abs(ours.voltage - theirs.voltage).max() < volts  # 1e-5 V of 157 V
    # ∫ u i dt summed over the holds: the observer's Simpson sums or LSODA's energy
    # states, against the Python plant's odeint with its own energy states
    assert ours.energy is not None and theirs.energy is not None
    np.testing.assert_allclose(ours.energy, theirs.energy, rtol=1e-6)


def test_a_first_run_takes_the_path_that_finishes_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Where the compiled path's shared entries are not built yet (a fresh install: a
    minute of compiling for a run of about a second), ``rled run`` takes the reference
    path and says so, with the same printed digits; a scenario that names its path
    gets the path it named (issue 47)."""
    monkeypatch.setattr(generated, "shared_compiled", lambda: False)
    assert main(["run", "--no-figure", "--out", str(tmp_path / "cold")]) == 0
    out, err = capsys.readouterr()
    assert "reference path" in out and "took the reference path" in err
    ran = json.loads((tmp_path / "cold" / "manifest.json").read_text())
    assert ran["solver"] == "reference"
    monkeypatch.setattr(generated, "shared_compiled", lambda: True)
    assert main(["run", "--no-figure", "--out", str(tmp_path / "warm")]) == 0
    table = [line for line in capsys.readouterr().out.splitlines() if line.startswith("    ")]
    assert table == [line for line in out.splitlines() if line.startswith("    ")]
    monkeypatch.setattr(generated, "shared_compiled", lambda: False)
    named = tmp_path / "named.toml"
    text = rled.embedded_scenarios()["paper"].replace("duration = 50.0", "duration = 1.0")
    named.write_text(text.replace("[simulation]", '[simulation]\nsolver = "compiled"'))
    assert main(["run", str(named), "--no-figure", "--out", str(tmp_path / "named")]) == 0
    assert "took the reference path" not in capsys.readouterr().err
    ran = json.loads((tmp_path / "named" / "manifest.json").read_text())
    assert ran["solver"] == "compiled"
