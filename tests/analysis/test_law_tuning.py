"""Every law tuned to one budget (issue 28): the tuned gains meet it on every plant of
the box, as an independent re-simulation on the reference path sees them; a law that
cannot meet it says so, as a bound derived here shows it must; the certified row is
certified; the search space is the procedure's gains at its origin."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import rled
from rled.analysis.certify.check import check
from rled.analysis.law_tuning import (
    Budget,
    LawSpace,
    SearchSettings,
    box_plants,
    certified_proposition1,
    searched,
    tune_law,
)
from rled.cli import main
from rled.control.registry import KINDS, controller
from rled.core.errors import ParameterError

#: Five-second runs; small searches (the test is that the verdict is true, not that the
#: search is good).
BUDGET = Budget(supply=160.0, current=30.0, tolerance=2e-3, horizon=5.0)
SETTINGS = SearchSettings(generations=6, population=3, rounds=3, corners=2, random_plants=2)
REFERENCE = rled.SolverOptions(solver="reference", rtol=1e-9, atol=1e-11)


@pytest.fixture(scope="module")
def small(paper: rled.Scenario) -> rled.Scenario:
    """The paper's arm with K_a ±10 % only (K_e with it): four corners."""
    return replace(paper, duration=5.0, uncertainty=rled.Uncertainty(torque_constant=0.1))


@pytest.fixture(scope="module")
def plants(small: rled.Scenario) -> list[rled.Plant]:
    return box_plants(small, corners=None, random_plants=2, seed=0)


def test_the_box_plants_are_the_nominal_its_corners_and_random_ones(
    small: rled.Scenario, plants: list[rled.Plant]
) -> None:
    ka = small.plant.drives.torque_constant
    assert len(plants) == 1 + 4 + 2
    np.testing.assert_array_equal(plants[0].drives.torque_constant, ka)
    corners = {tuple(np.round(p.drives.torque_constant / ka, 12)) for p in plants[1:5]}
    assert corners == {(a, b) for a in (0.9, 1.1) for b in (0.9, 1.1)}
    for p in plants[5:]:
        assert np.all(np.abs(p.drives.torque_constant / ka - 1.0) <= 0.1 + 1e-12)
        np.testing.assert_allclose(p.drives.back_emf_constant, p.drives.torque_constant)


def test_the_budget_is_judged_without_the_limiters(small: rled.Scenario) -> None:
    """A limiter would hide the commanded voltage the budget judges: the box plants of a
    scenario with a supply and a current limit come without them."""
    limited = replace(small, plant=replace(small.plant, voltage_limit=np.full(2, 24.0),
                                           current_limit=np.full(2, 5.0)))  # fmt: skip
    for p in box_plants(limited, corners=None, random_plants=1, seed=0):
        assert np.all(np.isinf(p.limits[0])) and np.all(np.isinf(p.limits[1]))


@pytest.mark.parametrize("kind", KINDS)
def test_the_search_starts_from_the_procedures_gains(paper: rled.Scenario, kind: str) -> None:
    base = controller(kind, paper.plant, paper.controller)
    space = LawSpace(base=base, fields=searched(kind), spread=30.0)
    at = space.controller(space.origin)
    for name, _ in searched(kind):
        np.testing.assert_allclose(getattr(at, name), getattr(base, name), rtol=1e-15)
    assert len(space.bounds) == space.origin.size


def test_the_origin_keeps_a_negative_kd_and_any_spread() -> None:
    """paper-fast's K̄_D of joint 2 is negative, and a spread of 1000 makes the log span
    (3) equal to the signed range: the origin is still the scenario's own gains."""
    fast = rled.load_scenario("paper-fast")
    assert fast.controller.KD[1] < 0
    space = LawSpace(base=fast.controller, fields=searched("proposition1"), spread=1000.0)
    at = space.controller(space.origin)
    for name, _ in searched("proposition1"):
        np.testing.assert_allclose(getattr(at, name), getattr(fast.controller, name), rtol=1e-15)


def test_a_joint_multiplier_scales_its_joint_and_a_signed_gain_may_change_sign(
    paper: rled.Scenario,
) -> None:
    space = LawSpace(base=paper.controller, fields=searched("proposition1"), spread=30.0)
    x = space.origin.copy()
    x[0] = 1.0  # K̄_P of joint 1: ×10
    x[3] = -0.5  # K̄_D of joint 2: −0.5 × its value
    c = space.controller(x)
    assert isinstance(c, rled.Proposition1)
    np.testing.assert_allclose(c.KP, [10 * paper.controller.KP[0], paper.controller.KP[1]])
    np.testing.assert_allclose(c.KD, [paper.controller.KD[0], -0.5 * paper.controller.KD[1]])


def test_a_budget_names_the_flag_of_a_bad_value() -> None:
    with pytest.raises(ParameterError, match="--current-rating"):
        Budget(supply=160.0, current=-1.0, horizon=5.0)
    with pytest.raises(ParameterError, match="band"):
        Budget(supply=160.0, current=1.0, horizon=5.0, band=1.5)


def test_tuned_pid_meets_the_budget_on_every_plant_on_the_reference_path(
    small: rled.Scenario, plants: list[rled.Plant]
) -> None:
    """The verdict's claim, re-simulated independently: SciPy's LSODA at rtol 1e-9, its
    true peaks, on each of the seven plants."""
    v = tune_law(small, kind="pid", budget=BUDGET, settings=SETTINGS, verification=plants)
    assert v.meets and v.breaking == 0 and v.plants == 7 and not v.certified
    assert v.controller is not None
    for p in plants:
        traj = rled.simulate(p, v.controller, small.initial_state, duration=BUDGET.horizon,
                             output_interval=1e-3, solver=REFERENCE)  # fmt: skip
        assert traj.stats.solver == "reference"
        m = rled.metrics(traj, small.controller.q_desired)
        assert m.peak_voltage.max() <= BUDGET.supply * (1 + 1e-6)
        assert m.peak_current.max() <= BUDGET.current * (1 + 1e-6)
        assert m.final_error.max() <= BUDGET.tolerance
        # the reported worst settling time holds, to the verdict's output grid
        assert np.all(m.settling_time <= v.settling + BUDGET.horizon / 20_000 + 1e-3)


def test_plain_pd_cannot_meet_a_tight_tolerance_and_says_so(
    small: rled.Scenario, plants: list[rled.Plant]
) -> None:
    """Without gravity compensation PD holds joint 1 where K_p e = g₁(q): to be within
    2e-3 rad it needs K_p,1 ≥ g₁(q_d)/2e-3, and then its first voltage is
    u₁(0) = R̂₁K̂_m1⁻¹K_p,1|q̃₁(0)| (q̇ = 0), far above 160 V.  g₁ of the planar arm is
    written out here, angles from the downward vertical (Reyes & Kelly 2001):
    (m₁l_c1 + m₂l₁) g sin q₁ + m₂l_c2 g sin(q₁ + q₂)."""
    robot = small.plant.robot
    m, lc, l1, grav = robot.masses, robot.com, robot.lengths[0], robot.gravity_acceleration
    q1, q2 = small.controller.q_desired
    g1 = (m[0] * lc[0] + m[1] * l1) * grav * np.sin(q1) + m[1] * lc[1] * grav * np.sin(q1 + q2)
    d = small.plant.drives
    u0 = d.resistance[0] / d.Km[0] * (0.999 * g1 / BUDGET.tolerance) * abs(q1)
    assert u0 > 10 * BUDGET.supply  # no PD gains can meet this budget
    quick = replace(SETTINGS, rounds=1, generations=2)
    v = tune_law(small, kind="pd", budget=BUDGET, settings=quick, verification=plants)
    assert not v.meets and v.breaking > 0 and v.note


def test_the_certified_row_carries_the_papers_certificate(
    small: rled.Scenario, plants: list[rled.Plant]
) -> None:
    """A generous budget, so that the certified search finds gains; the paper's check
    (Remark 2 over the same box) then passes on them, independently of the search."""
    budget = Budget(supply=400.0, current=200.0, tolerance=5e-2, horizon=20.0)
    sc = replace(small, duration=20.0)
    v = certified_proposition1(sc, budget=budget, settings=SETTINGS, verification=plants)
    assert v.certified and v.label == "proposition1 (certified)"
    assert isinstance(v.controller, rled.Proposition1)
    report = check(sc.plant, v.controller, sc.initial_state, uncertainty=sc.uncertainty,
                   radius=sc.radius, bound_norm=sc.bound_norm)  # fmt: skip
    assert report.all_hold


def test_cli_compare_tune_writes_each_rating_and_compares_the_tuned_laws(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = rled.embedded_scenarios()["paper"].replace("duration = 50.0", "duration = 3.0")
    path = tmp_path / "short.toml"
    path.write_text(text.replace("motors = 0.10 ", "torque_constant = 0.1 #"))
    out = tmp_path / "cmp"
    args = ["compare", str(path), "--controllers", "pid", "--tune", "--generations", "1",
            "--current-rating", "20,40", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "tuned to one budget" in printed and "peak |i| <= 40 A" in printed
    doc = json.loads((out / "comparison.json").read_text())
    assert set(doc["tuned"]["ratings"]) == {"20", "40"}
    row = doc["tuned"]["ratings"]["20"]["pid"]
    assert row["plants"] == 1 + 4 + 36 and row["certified"] is False
    assert (out / "law_frontier.png").read_bytes()[:4] == b"\x89PNG"


def test_cli_compare_refuses_a_bad_rating_in_one_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["compare", "--tune", "--current-rating", "20,-5"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--current-rating" in err[0]
