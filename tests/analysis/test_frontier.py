"""The certified design frontier (``rled frontier``): each point's gains pass rled check
on their own box, respect the ε cap, and the grid's inverse question is answered."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import rled
from rled.analysis.cap_sensitivity import KindSensitivity, Sensitivity, varied_kinds
from rled.analysis.certify.check import check
from rled.analysis.frontier import FrontierPoint, _computed, frontier, largest_uncertainty
from rled.analysis.law_tuning import SearchSettings
from rled.cli import main
from rled.model.uncertainty import Uncertainty


@pytest.fixture(scope="module")
def points(paper: rled.Scenario) -> list[FrontierPoint]:
    return frontier(paper, deltas=(0.1, 0.0), umax=160.0)


def test_points_are_certified_on_their_box_and_within_the_cap(
    paper: rled.Scenario, points: list[FrontierPoint]
) -> None:
    assert [p.delta for p in points] == [0.0, 0.1]  # sorted
    for p in points:
        assert p.gains and math.isfinite(p.settling) and p.settling < paper.duration
        gains = {k: np.array(v) for k, v in p.gains.items()}
        c = replace(paper.controller, **gains, epsilon=p.epsilon)
        rep = check(paper.plant, c, paper.initial_state, uncertainty=Uncertainty(motors=p.delta))
        assert rep.all_hold
        assert p.epsilon <= p.max_epsilon * (1 + 1e-9)  # the cap caps the tuned ε too
    assert points[1].max_epsilon < points[0].max_epsilon
    assert "computed_bound" not in points[0].row()  # not asked, not written


def test_largest_uncertainty_meeting_a_target() -> None:
    def point(delta: float, settling: float, radius: float = 1.0) -> FrontierPoint:
        return FrontierPoint(
            delta=delta, kinds=("motors",), radius=radius, umax=160.0, max_epsilon=1.0,
            binding=(),
            settling=settling, epsilon=0.5, gains={},
        )  # fmt: skip

    pts = [point(0.0, 5.0), point(0.05, 8.0), point(0.1, 13.0), point(0.0, 9.0, radius=2.0)]
    met = largest_uncertainty(pts, 8.5)
    assert met[1.0] == 0.05 and math.isnan(met[2.0])
    assert largest_uncertainty(pts, 20.0) == {1.0: 0.1, 2.0: 0.0}


def test_cli_writes_its_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The files and the report, with the computed certificate's columns; the
    sensitivity's own searches are tested in test_uncertainty and the computed tune in
    test_computed_tune (here stand-ins, to keep the suite short; the second names the
    box and seed it is given, and refuses a narrower box, which the frontier reads as
    nothing certified)."""
    from types import SimpleNamespace

    import rled.analysis.law_tuning.computed as computed
    import rled.cli.frontier as cli
    from rled.core.errors import RLEDError

    asked: list[tuple[str, int]] = []

    def tune(sc: rled.Scenario, *, budget: object, settings: SearchSettings) -> SimpleNamespace:
        asked.append((sc.uncertainty.describe(), settings.seed))
        if sc.uncertainty.motors < 0.1:
            raise RLEDError("nothing certifies")
        return SimpleNamespace(certificate=SimpleNamespace(settling_bound=0.7),
                               verdict=SimpleNamespace(settling=np.array([0.4, 0.2])))  # fmt: skip

    monkeypatch.setattr(computed, "computed_tune", tune)

    def sensitivity(sc: rled.Scenario, **kwargs: object) -> Sensitivity:
        assert set(varied_kinds(sc.uncertainty)) == {"torque_constant", "resistance", "inductance"}
        one = KindSensitivity(kind="resistance", half_width=0.1, cap_halved=0.3, cap_exact=0.4,
                              slope=1.0)  # fmt: skip
        return Sensitivity(cap=0.25, kinds=(one,))

    monkeypatch.setattr(cli, "cap_sensitivity", sensitivity)
    out = tmp_path / "f"
    args = ["frontier", "--uncertainty", "0.1", "--target-settling", "30", "--out", str(out),
            "--certificate", "both", "--seed", "3"]  # fmt: skip
    assert main(args) == 0
    assert asked == [("motors ±10 %, robot ±0 %", 3)]
    data = json.loads((out / "frontier.json").read_text())
    assert len(data["points"]) == 1 and data["largest_uncertainty"] == {"1": 0.1}
    assert data["points"][0]["computed_bound"] == 0.7
    assert data["points"][0]["computed_settling"] == 0.4
    narrow = replace(rled.load_scenario("paper"), uncertainty=Uncertainty(motors=0.05))
    assert _computed(narrow, 160.0, SearchSettings()) == (math.inf, math.inf)
    assert data["sensitivity"]["kinds"][0]["kind"] == "resistance"
    assert (out / "frontier.csv").read_text().startswith("delta,kinds,radius,umax,max_epsilon")
    assert (out / "frontier.png").stat().st_size > 10_000
    text = capsys.readouterr().out
    assert "largest uncertainty of motors certified to settle within 30 s: ±10 %" in text
    assert "measure first: resistance" in text


def test_a_bad_target_is_refused_before_the_search(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import rled.cli.frontier as cli

    def no_search(*args: object, **kwargs: object) -> None:
        raise AssertionError("the search ran")

    monkeypatch.setattr(cli, "frontier", no_search)
    assert main(["frontier", "--target-settling", "-3", "--out", str(tmp_path)]) == 2
    assert "--target-settling: expected a positive number" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("", "--uncertainty must hold at least one number"),
        ("0,abc", "--uncertainty must be comma-separated numbers"),
        ("0,1.0", "--uncertainty entries must lie in [0, 1)"),
        ("-0.1", "--uncertainty must be a non-negative"),
        ("0.1 --kinds stiffness", "--kinds entries must be among motors, robot, torque_constant"),
        ("0.1 --kinds ,", "--kinds has an empty entry"),
    ],
)
def test_bad_grid(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], value: str, message: str
) -> None:
    grid, *more = value.split(" ")
    assert main(["frontier", "--uncertainty", grid, *more, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_the_chosen_kinds_get_each_delta_and_the_others_keep_theirs(
    paper: rled.Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The box each point's searches receive (the searches replaced by recorders)."""
    import rled.analysis.frontier as fr
    from rled.analysis.epsilon_cap import EpsilonCap

    seen: list[Uncertainty] = []

    def cap(*args: object, uncertainty: Uncertainty, **kwargs: object) -> EpsilonCap:
        seen.append(uncertainty)
        return EpsilonCap(max_epsilon=0.3, controller=paper.controller, binding=(), umax=160.0,
                          radius=1.0, candidates=1)  # fmt: skip

    def no_tune(*args: object, **kwargs: object) -> None:
        raise rled.RLEDError("none")

    monkeypatch.setattr(fr, "max_epsilon", cap)
    monkeypatch.setattr(fr, "tune", no_tune)
    sc = replace(paper, uncertainty=Uncertainty(motors=0.1, masses=0.05))
    pts = frontier(sc, deltas=(0.3, 0.2), kinds=("inductance", "com"), umax=160.0)
    assert [p.kinds for p in pts] == [("inductance", "com")] * 2
    d = paper.plant.drives
    for u, delta in zip(seen, (0.2, 0.3), strict=True):
        np.testing.assert_allclose(
            u.interval("inductance", d.inductance).hi, d.inductance * (1 + delta)
        )
        np.testing.assert_allclose(u.interval("resistance", d.resistance).hi, d.resistance * 1.1)
        assert u.width("com") == delta and u.width("masses") == 0.05


def test_kinds_follow_the_loader_s_rule_for_the_back_emf_constant(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Without motors.back_emf_constant, K_e follows K_a: the loader refuses its own
    [uncertainty] width, and --kinds refuses it the same way (it was accepted)."""
    import rled.cli.frontier as cli

    monkeypatch.setattr(cli, "frontier", lambda *a, **k: pytest.fail("the search ran"))
    assert main(["frontier", "--kinds", "back_emf_constant", "--out", str(tmp_path)]) == 2
    assert "applies when motors.back_emf_constant is given" in capsys.readouterr().err
