"""The ε cap of the certificate (``rled check --max-epsilon``), against direct searches
and the certificate itself (``rled check``'s own evaluation of each gain set)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

import rled
from rled.analysis.certify.check import check
from rled.analysis.epsilon_cap import EpsilonCap, max_epsilon
from rled.cli import main
from rled.control.proposition1 import Proposition1
from rled.model.uncertainty import Uncertainty

UMAX = 160.0


def cap_at(paper: rled.Scenario, delta: float) -> EpsilonCap:
    return max_epsilon(
        paper.plant, paper.controller, paper.initial_state,
        uncertainty=Uncertainty(motors=delta), umax=UMAX, generations=100,
    )  # fmt: skip


def certified(paper: rled.Scenario, c: Proposition1, delta: float) -> bool:
    return check(
        paper.plant, c, paper.initial_state, uncertainty=Uncertainty(motors=delta)
    ).all_hold


@pytest.fixture(scope="module")
def caps(paper: rled.Scenario) -> dict[float, EpsilonCap]:
    return {d: cap_at(paper, d) for d in (0.0, 0.1)}


def test_the_cap_is_certified_and_is_the_edge(
    paper: rled.Scenario, caps: dict[float, EpsilonCap]
) -> None:
    """rled check accepts the cap's gains; 1 % more ε with the same gains it refuses."""
    for delta, cap in caps.items():
        c = cap.controller
        assert c.epsilon == pytest.approx(cap.max_epsilon)
        assert certified(paper, c, delta)
        assert not certified(paper, replace(c, epsilon=1.01 * cap.max_epsilon), delta)
        assert cap.binding  # something stops it
        assert abs(c.KP[0] * (paper.initial_state[2] - c.q_desired[0])) <= UMAX * (1 + 1e-9)


def test_the_cap_beats_a_direct_search_along_the_papers_gains(
    paper: rled.Scenario, caps: dict[float, EpsilonCap]
) -> None:
    """Direct search: the paper's own gains with ε scanned by bisection through rled
    check (no uncertainty, where those gains certify).  The cap's space holds them, so
    the cap can only be larger."""
    base = paper.controller
    assert certified(paper, base, 0.0)
    lo, hi = base.epsilon, 10.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if certified(paper, replace(base, epsilon=mid), 0.0) else (lo, mid)
    assert caps[0.0].max_epsilon >= lo
    assert caps[0.0].max_epsilon > 1.2 * lo  # and the other gains buy a good deal more


def test_more_uncertainty_less_epsilon(caps: dict[float, EpsilonCap]) -> None:
    """The box at ±10 % holds the nominal plant, so its cap cannot exceed the nominal."""
    assert caps[0.1].max_epsilon < caps[0.0].max_epsilon


def test_cli_json_and_bad_input(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "--max-epsilon", "--json", "--umax", "160"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["umax"] == 160.0 and out["binding"] and set(out["gains"]) >= {"KP", "KD"}
    # the gains printed certify at the printed ε, by the conditions themselves, and the
    # same gains at an ε 5 % higher do not: the cap is where the proof stops
    paper = rled.load_scenario("paper")
    gains = {k: np.asarray(v) for k, v in out["gains"].items()}
    at_cap = replace(paper.controller, **gains, epsilon=out["max_epsilon"])
    assert check(paper.plant, at_cap, paper.initial_state, uncertainty=paper.uncertainty).all_hold
    above = replace(at_cap, epsilon=1.05 * out["max_epsilon"])
    assert not check(
        paper.plant, above, paper.initial_state, uncertainty=paper.uncertainty
    ).all_hold
    # a larger radius asks more of (30), so it can only lower the cap
    assert main(["check", "--max-epsilon", "--json", "--umax", "160", "--radius", "1.5"]) == 0
    wider = json.loads(capsys.readouterr().out)
    assert wider["radius"] == 1.5 and wider["max_epsilon"] <= out["max_epsilon"] * 1.01
    for args, message in (
        (["check", "--umax", "160"], "--umax goes with --max-epsilon"),
        (["check", "--radius", "2"], "--radius goes with --max-epsilon"),
        (["check", "--max-epsilon", "--radius", "0"], "--radius: expected a positive number"),
        (["check", "--max-epsilon", "--umax", "-5"], "--umax"),
    ):
        assert main(args) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0]
