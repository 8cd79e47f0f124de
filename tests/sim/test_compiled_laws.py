"""Every law with a compiled form runs compiled, and the compiled run is its reference-path
run: the same closed loop integrated by numba's RODAS (or LSODA) on the law's kernels,
against SciPy's LSODA on the law's Python methods at tight tolerances."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import rled
from rled.analysis.montecarlo.sampling import draw, sample_scenario, uncertain_parameters
from rled.control.model_terms import MODEL_TERMS, evaluate, model_offsets, model_size
from rled.control.protocol import CompiledLaw, LawKernel, compiled_law
from rled.control.registry import KINDS
from rled.model.rigid_body import trig_table
from rled.sim import kernels
from rled.sim.kernels import HEADER
from rled.sim.packing import CompiledModel

TIGHT = rled.SolverOptions(solver="reference", rtol=1e-11, atol=1e-12)
#: The compiled path (its default kernels) at a tolerance that leaves PI²D's divergence,
#: which amplifies every error, within the comparison's bound.
CLOSE = rled.SolverOptions(rtol=1e-10, atol=1e-12)
#: Every law of the registry has a compiled form.
COMPILED = KINDS
KW = {"duration": 1.0, "output_interval": 0.01}


@pytest.mark.parametrize("kind", COMPILED)
def test_a_compiled_law_is_its_reference_run(kind: str, paper: rled.Scenario) -> None:
    """On the Section 4 arm, each law compiled (the default kernels) against its reference
    run: positions within 1e-8 rad, currents within 1e-6 of their peak, the voltages
    too, and the run says it was the compiled path (PI²D diverges on this arm with these
    gains, test_baselines; its first 0.25 s are compared, then both paths must report the
    divergence)."""
    law = paper.regulator(kind)
    assert compiled_law(law) is not None
    kw = dict(KW, duration=0.25) if kind == "pi2d" else KW
    ran = rled.simulate(paper.plant, law, paper.initial_state, solver=CLOSE, **kw)  # type: ignore[arg-type]
    ref = rled.simulate(paper.plant, law, paper.initial_state, solver=TIGHT, **kw)  # type: ignore[arg-type]
    assert (ran.stats.solver, ran.stats.integrator) == ("compiled", "RODAS5P")
    assert ref.stats.solver == "reference"
    assert np.abs(ran.q - ref.q).max() < 1e-8
    scale = np.abs(ref.current).max()
    assert np.abs(ran.current - ref.current).max() < 1e-6 * scale
    assert np.abs(ran.voltage - ref.voltage).max() < 1e-6 * np.abs(ref.voltage).max()
    for key, states in ref.controller_states.items():
        np.testing.assert_allclose(ran.controller_states[key], states, rtol=1e-6,
                                   atol=1e-8 * max(1.0, np.abs(states).max()))  # fmt: skip
    if kind == "pi2d":  # a state past 1e3 within 5 s on both paths (at about 0.19 s)
        for solver in ("compiled", "reference"):
            options = rled.SolverOptions(solver=solver, divergence_limit=1e3)
            with pytest.raises(rled.SimulationError, match=f"diverged.*{solver} path"):
                rled.simulate(paper.plant, law, paper.initial_state, duration=5.0, solver=options)


def test_a_law_with_a_model_on_the_generic_kernels(paper: rled.Scenario) -> None:
    """Adaptive PD (its Y(q) from the nominal robot, packed beside the plant's own terms)
    on its generic kernels under RODAS: the path it names, and its reference run (the
    generated kernels are the default, above).  LSODA calls the same generic ``rhs``
    (test_compiled runs it on Proposition 1); compiling its entries too would cost this
    law about 30 s more, cold."""
    opts = rled.SolverOptions(kernel="generic", rtol=1e-10, atol=1e-12)
    law = paper.regulator("adaptive_pd")
    ref = rled.simulate(paper.plant, law, paper.initial_state, solver=TIGHT, **KW)
    ran = rled.simulate(paper.plant, law, paper.initial_state, solver=opts, **KW)
    assert (ran.stats.integrator, ran.stats.kernel) == ("RODAS5P", "generic")
    assert np.abs(ran.q - ref.q).max() < 1e-8


def test_the_gravity_model_is_the_nominal_robot_not_the_plant(paper: rled.Scenario) -> None:
    """A law designed on the nominal robot and run on a heavier arm compensates the
    nominal g(q), on both paths: the compiled loop reads the law's model, not the
    plant's (the two runs agree, and differ from a law whose model is the true arm)."""
    arm = paper.plant.robot
    assert isinstance(arm, rled.PlanarTwoLink)
    heavy = replace(paper.plant, robot=replace(arm, masses=arm.masses * 1.3))
    law = paper.regulator("pd_gravity")
    ran = rled.simulate(heavy, law, paper.initial_state, **KW)
    ref = rled.simulate(heavy, law, paper.initial_state, solver=TIGHT, **KW)
    assert np.abs(ran.q - ref.q).max() < 1e-8
    matched = replace(law, robot=heavy.robot)
    other = rled.simulate(heavy, matched, paper.initial_state, **KW)
    assert np.abs(other.q - ran.q).max() > 1e-4


def test_a_box_of_plants_runs_as_one_compiled_batch(paper: rled.Scenario) -> None:
    """The cascade on four plants of the ±10 % box: one stacked compiled batch, each run
    the one it gives alone."""
    params = uncertain_parameters(paper)
    plants = [sample_scenario(paper, params, v).plant for v in draw(params, 4, seed=5)]
    law = paper.regulator("cascade")
    batch = rled.simulate_many(plants, [law] * 4, paper.initial_state, **KW)
    assert batch.stats.solver == "compiled"
    for plant, run in zip(plants, batch.outcomes(), strict=True):
        alone = rled.simulate(plant, law, paper.initial_state, solver=TIGHT, **KW)
        assert isinstance(run, rled.Trajectory)
        assert np.abs(run.q - alone.q).max() < 1e-8


@pytest.mark.parametrize("name", ["paper", "ur5"])
def test_the_model_terms_are_the_robots_own(name: str, rng: np.random.Generator) -> None:
    """The terms the compiled loop hands a law (ĝ, Y, Ẏ, M̂, Ĉq̇, and the rate of the
    inverse dynamics P q̈ + r), computed exactly from the trigonometric form, against the
    robot's own methods (closed form; Pinocchio for the UR5) and central differences of
    them written here, and against the reference path's terms (model_terms.evaluate)."""
    sc = rled.load_scenario(name)
    robot, n = sc.plant.robot, sc.plant.n
    kernel = LawKernel(voltage=_unused, rate=_unused, name="tests:all-terms", uses=MODEL_TERMS)
    law = CompiledLaw(kernel=kernel, block=np.zeros(0), n_states=0, model=robot, uses=MODEL_TERMS)
    packed = CompiledModel.pack([sc.plant], [law])
    p = robot.gravity_parameters.size
    nf = int(packed.ints[4])

    def tau(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        return np.asarray(robot.mass_matrix(q) @ a + robot.coriolis_matrix(q, v) @ v
                          + robot.gravity(q))  # fmt: skip

    h = 1e-6
    for _ in range(5):
        q, dq, a = rng.uniform(-np.pi, np.pi, n), rng.normal(0, 2, n), rng.normal(0, 5, n)
        freqs = packed.ints[len(HEADER) : len(HEADER) + nf * n].reshape(nf, n)
        table = np.empty(3 * nf + 6 * n)
        trig_table(q, dq, freqs, table)
        model = np.empty(model_size(n, p))
        kernels._model_terms(packed.params[0], packed.ints, table, dq, model)
        _, oy, ody, om, oc, op, orr = model_offsets(n, model.size)
        y_rate = (robot.gravity_regressor(q + h * dq) - robot.gravity_regressor(q - h * dq)) / (
            2 * h
        )
        tau_rate = (tau(q + h * dq, dq + h * a, a) - tau(q - h * dq, dq - h * a, a)) / (2 * h)
        expected = [
            (model[:n], robot.gravity(q), 1e-11),
            (model[oy:ody], np.ravel(robot.gravity_regressor(q)), 1e-11),
            (model[ody:om], np.ravel(y_rate), 1e-7),
            (model[om:oc], np.ravel(robot.mass_matrix(q)), 1e-11),
            (model[oc:op], robot.coriolis_matrix(q, dq) @ dq, 1e-11),
            (model[op:orr].reshape(n, n) @ a + model[orr:], tau_rate, 1e-7),
        ]
        for ours, theirs, rel in expected:
            np.testing.assert_allclose(ours, theirs, atol=rel * max(1.0, np.abs(theirs).max()))
        python = evaluate(robot, MODEL_TERMS, q, dq)
        np.testing.assert_allclose(model, python, atol=1e-7 * np.abs(python).max())


def _unused(*args: object) -> None:
    raise AssertionError("not called")
