"""The smooth point-to-point move (``rled.control.reference``, ``rled compare --move``):
the minimum-jerk path against its closed form, the moved law against the law the
scenario's builder designs for the same set point, and the move against the step."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import rled
from rled.analysis.compare import compare, compare_move
from rled.cli import main
from rled.control.reference import MinimumJerk, Moving

START, GOAL, T = np.array([0.1, -0.2]), np.array([0.8, 0.4]), 0.5


def test_the_path_is_the_minimum_jerk_quintic() -> None:
    """At rest at both ends, through the midpoint at T/2 with the peak speed
    (15/8)|q_d − q₀|/T (s'(½) = 30/4 − 60/8 + 30/16), by central differences."""
    path = MinimumJerk(start=START, goal=GOAL, duration=T)
    np.testing.assert_array_equal(path.position(0.0), START)
    np.testing.assert_array_equal(path.position(T), GOAL)
    np.testing.assert_allclose(path.position(T / 2), (START + GOAL) / 2, rtol=1e-15)
    np.testing.assert_array_equal(path.position(-1.0), START)
    np.testing.assert_array_equal(path.position(2 * T), GOAL)
    h = 1e-6

    def rate(t: float) -> np.ndarray:
        return (path.position(t + h) - path.position(t - h)) / (2 * h)

    np.testing.assert_allclose(rate(T / 2), 1.875 * (GOAL - START) / T, rtol=1e-8)
    for end in (h, T - h):  # velocity and acceleration vanish at the ends
        assert np.abs(rate(end)).max() < 1e-9
    with pytest.raises(rled.ParameterError, match="--move"):
        MinimumJerk(start=START, goal=GOAL, duration=0.0)


@pytest.mark.parametrize("kind", ["proposition1", "pd_gravity"])
def test_the_moved_law_is_the_law_designed_for_that_set_point(kind: str) -> None:
    """At time t the moved law is, voltage and state rate, the law the scenario's builder
    makes for q_d = q_r(t) (Proposition 1: Φ(q_r) with it); after the move, the law."""
    text = rled.embedded_scenarios()["paper"]
    sc = rled.parse_scenario(text)
    path = MinimumJerk(start=np.zeros(2), goal=sc.controller.q_desired, duration=T)
    moving = Moving(sc.regulator(kind), path, sc.plant.regressor)
    t = 0.3 * T
    q_r = path.position(t)
    paper_line = "q_desired = [0.7853981633974483, 0.39269908169872414]"
    there = rled.parse_scenario(
        text.replace(paper_line, f"q_desired = [{float(q_r[0])!r}, {float(q_r[1])!r}]")
    )
    assert np.array_equal(there.controller.q_desired, q_r)
    designed = there.regulator(kind)
    rng = np.random.default_rng(3)
    xc, q, dq = rng.normal(size=designed.n_states), rng.normal(size=2), rng.normal(size=2)
    np.testing.assert_allclose(moving.voltage(t, xc, q, dq), designed.voltage(t, xc, q, dq),
                               rtol=1e-13)  # fmt: skip
    np.testing.assert_allclose(moving.derivative(t, xc, q, dq),
                               designed.derivative(t, xc, q, dq), rtol=1e-13)  # fmt: skip
    assert moving.law_at(T) is moving.law and moving.law_at(2 * T) is moving.law
    with pytest.raises(rled.ParameterError, match="must end at the law's q_desired"):
        Moving(sc.regulator(kind), MinimumJerk(start=START, goal=GOAL, duration=T),
               sc.plant.regressor)  # fmt: skip


def test_the_move_draws_a_fraction_of_the_steps_current() -> None:
    """PD + g on Section 4's arm: stepped, the armature current spikes to tens of amperes
    in the first milliseconds; moved in 1 s it stays at a few, and still settles; the run
    is on the reference path, as the moving set point has no compiled form."""
    text = rled.embedded_scenarios()["paper"].replace("duration = 50.0", "duration = 4.0")
    sc = rled.parse_scenario(text)
    (step,) = compare(sc, ["pd_gravity"])
    (move,) = compare_move(sc, ["pd_gravity"], duration=1.0)
    assert step.metrics is not None and move.metrics is not None and move.trajectory is not None
    assert move.trajectory.stats.solver == "reference"
    assert np.all(move.metrics.peak_current < 0.2 * step.metrics.peak_current)
    assert move.metrics.converged and np.all(move.metrics.settling_time > 1.0)


def test_cli_compare_move(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "short.toml"
    path.write_text(rled.embedded_scenarios()["paper"].replace("duration = 50.0", "duration = 2.0"))
    out = tmp_path / "cmp"
    args = ["compare", str(path), "--controllers", "pd_gravity,pid", "--move", "0.5"]
    assert main([*args, "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "minimum-jerk path of 0.5 s" in text
    doc = json.loads((out / "comparison.json").read_text())
    assert doc["move"]["duration"] == 0.5 and doc["move"]["solver"] == "reference"
    assert set(doc["move"]["laws"]) == {"pd_gravity", "pid"}
    assert json.loads((out / "manifest.json").read_text())["move"] == 0.5
    sampled = tmp_path / "sampled.toml"
    sampled.write_text(
        path.read_text().replace("epsilon = 0.27", "epsilon = 0.27\nsample_time = 0.001")
    )
    assert main(["compare", str(sampled), "--move", "0.5", "--out", str(tmp_path / "s")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--move" in err[0] and "controller.sample_time" in err[0]
    assert not (tmp_path / "s").exists()
