"""`rled tune`: certified, within the voltage limit, deterministic, and a usable scenario."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import rled
from rled.analysis.certify.check import check
from rled.analysis.linearize import decay_rate
from rled.analysis.tune import SEARCH_SOLVER, TuneSettings, tune
from rled.cli import main

SMALL = {"generations": 40, "population": 8, "simulate_best": 4, "refine_steps": 4}


@pytest.fixture(scope="module")
def tuned(paper: rled.Scenario) -> rled.analysis.tune.TuneResult:
    """The default search budget, as ``rled tune`` runs it (about 15-25 s here)."""
    return tune(
        paper.plant,
        paper.controller,
        paper.initial_state,
        duration=30.0,
        uncertainty=paper.uncertainty,
        settings=TuneSettings(umax=160.0, radius=1.0, seed=3),
    )


def test_winner_is_certified_over_the_box(
    paper: rled.Scenario, tuned: rled.analysis.tune.TuneResult
) -> None:
    rep = check(
        paper.plant,
        tuned.controller,
        paper.initial_state,
        uncertainty=paper.uncertainty,
        radius=1.0,
    )
    assert rep.all_hold, [c.id for c in rep.conditions if not c.holds]


def test_winner_respects_umax_and_beats_the_paper(
    paper: rled.Scenario, tuned: rled.analysis.tune.TuneResult
) -> None:
    run = rled.simulate(
        paper.plant, tuned.controller, paper.initial_state, duration=30.0, solver=paper.solver
    )
    m = rled.metrics(run, paper.controller.q_desired)
    assert m.peak_voltage.max() <= 160.0 + 1e-9
    paper_m = rled.metrics(
        rled.simulate(
            paper.plant, paper.controller, paper.initial_state, duration=30.0, solver=paper.solver
        ),
        paper.controller.q_desired,
    )
    assert m.converged and m.settling_time.max() < paper_m.settling_time.max()
    assert decay_rate(paper.plant, tuned.controller) > decay_rate(paper.plant, paper.controller)


def test_same_seed_same_gains(paper: rled.Scenario) -> None:
    def run(seed: int) -> rled.Proposition1:
        return tune(
            paper.plant,
            paper.controller,
            paper.initial_state,
            duration=30.0,
            uncertainty=paper.uncertainty,
            settings=TuneSettings(umax=160.0, radius=1.0, seed=seed, **SMALL),
        ).controller

    first, second, other = run(5), run(5), run(6)
    for key in ("KP", "KD", "KV", "Gamma", "A", "B"):
        np.testing.assert_array_equal(getattr(first, key), getattr(second, key))
    assert first.epsilon == second.epsilon
    assert not np.array_equal(first.Gamma, other.Gamma)


def test_decay_rate_matches_the_run(paper: rled.Scenario) -> None:
    """The linearised slowest rate predicts the late decay of |q̃| in simulation."""
    run = rled.simulate(
        paper.plant,
        paper.controller,
        paper.initial_state,
        duration=120.0,
        output_interval=0.5,
        solver=rled.SolverOptions(rtol=1e-11, atol=1e-14),
    )
    err = np.linalg.norm(run.q - paper.controller.q_desired, axis=1)
    late = (run.t > 90) & (run.t < 115)  # once the slowest mode dominates
    slope = -np.polyfit(run.t[late], np.log(err[late]), 1)[0]
    assert slope == pytest.approx(decay_rate(paper.plant, paper.controller), rel=0.01)


def test_the_exact_linearisation_is_the_differenced_one(paper: rled.Scenario) -> None:
    """The generated kernels' exact Jacobian and central differences of the loop's Python
    right-hand side give the same slowest rate, here and for a far-off gain set."""
    other = replace(paper.controller, epsilon=0.05, KP=paper.controller.KP * 3)
    for c in (paper.controller, other):
        exact, differenced = (decay_rate(paper.plant, c, exact=e) for e in (True, False))
        assert exact == pytest.approx(differenced, rel=1e-6)


def test_the_search_paths_agree(paper: rled.Scenario) -> None:
    """The default search (RODAS on generated kernels, exact linearisation) and the one
    before it (LSODA, differenced linearisation, the certificate in numpy) pick the same
    gains."""

    def run(**kw: object) -> rled.Proposition1:
        return tune(
            paper.plant, paper.controller, paper.initial_state, duration=30.0,
            uncertainty=paper.uncertainty,
            settings=TuneSettings(umax=160.0, radius=1.0, seed=5, **SMALL, **kw),  # type: ignore[arg-type]
        ).controller  # fmt: skip

    before = replace(SEARCH_SOLVER, method="LSODA", kernel="generic")
    new, old = run(), run(solver=before, certificate="numpy")
    for key in ("KP", "KD", "KV", "Gamma", "A", "B"):
        np.testing.assert_allclose(getattr(new, key), getattr(old, key), rtol=1e-9)


def test_impossible_request_is_an_error(paper: rled.Scenario) -> None:
    with pytest.raises(rled.RLEDError, match="no gain set satisfies every condition"):
        tune(
            paper.plant,
            paper.controller,
            paper.initial_state,
            duration=30.0,
            uncertainty=paper.uncertainty,
            settings=TuneSettings(umax=160.0, radius=1e4, seed=0, **SMALL),
        )


def test_cli_tune_writes_a_valid_scenario(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "tuned.toml"
    assert (
        main(["tune", "--umax", "160", "--seed", "1", "--generations", "30", "--out", str(out)])
        == 0
    )
    text = capsys.readouterr().out
    assert "all conditions hold: yes" in text and "2% settling" in text
    sc = rled.load_scenario(out)
    assert "gains from rled tune, seed 1" in sc.title
    assert check(
        sc.plant, sc.controller, sc.initial_state, uncertainty=sc.uncertainty, radius=sc.radius
    ).all_hold
    assert main(["run", str(out), "--no-figure", "--out", str(tmp_path / "run")]) == 0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["tune", "--umax", "0"], "argument --umax: expected a positive number; got '0'"),
        (["tune", "--radius", "-1"], "argument --radius: expected a positive number; got '-1'"),
        (["tune", "--seed", "-3"], "argument --seed: expected an integer from 0"),
        (["tune", "--umax", "abc"], "argument --umax: expected a positive number; got 'abc'"),
        (["tune", "--generations", "0"], "argument --generations: expected an integer from 1"),
    ],
)
def test_cli_tune_bad_input(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_the_scenarios_solver_reaches_the_search(
    paper: rled.Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """tune_settings carries the scenario's path, integrator and kernels to every
    candidate's run (the search's own tolerances aside): the options asked for are the
    options that ran (it used to pass the path name only)."""
    from rled.analysis import tune as tune_module

    sc = replace(paper, solver=replace(paper.solver, method="LSODA", kernel="generic"))
    settings = replace(tune_module.tune_settings(sc, umax=160.0), **SMALL)
    assert (settings.solver.method, settings.solver.kernel) == ("LSODA", "generic")
    assert settings.solver.rtol == SEARCH_SOLVER.rtol
    seen = []
    real = tune_module.simulate

    def spy(*args: object, **kw: object) -> rled.Trajectory:
        seen.append(kw["solver"])
        return real(*args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(tune_module, "simulate", spy)
    tune(sc.plant, sc.controller, sc.initial_state, duration=5.0, uncertainty=sc.uncertainty,
         settings=settings)  # fmt: skip
    assert seen and all(s is settings.solver for s in seen)


def test_hold_box_runs_every_candidate_on_the_corners_too(paper: rled.Scenario) -> None:
    """``--hold-box``: each simulated candidate within umax on the nominal plant also runs
    on every corner of the box (K_a ±10 % here: four), so the search's simulations count
    them, and the winner's peak
    |u| stays within umax on every corner, as an independent run on the reference path
    sees it.  (On this box the winner's peaks sit well inside umax with and without the
    option; the test shows the option ran and holds, not that it changed the winner.)"""
    from rled.analysis.law_tuning import box_plants
    from rled.analysis.tune import tune_scenario

    sc = replace(paper, duration=20.0, uncertainty=rled.Uncertainty(torque_constant=0.1))
    plain = tune_scenario(sc, umax=160.0, generations=20)
    held = tune_scenario(sc, umax=160.0, generations=20, hold_box=True)
    assert len(held.settings.hold_on) == 4 and not plain.settings.hold_on
    # every candidate within umax on the nominal plant ran on the 4 corners too
    extra = held.result.simulations - plain.result.simulations
    assert extra > 0 and extra % 4 == 0
    reference = rled.SolverOptions(solver="reference", rtol=1e-9, atol=1e-11)
    for p in box_plants(sc, corners=None, random_plants=0, seed=0):
        run = rled.simulate(p, held.result.controller, sc.initial_state, duration=20.0,
                            output_interval=1e-3, solver=reference)  # fmt: skip
        assert rled.metrics(run, sc.controller.q_desired).peak_voltage.max() <= 160.0 * (1 + 1e-4)
