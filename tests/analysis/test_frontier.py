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
from rled.analysis.certify.check import check
from rled.analysis.certify.uncertainty import Uncertainty
from rled.analysis.frontier import FrontierPoint, frontier, largest_uncertainty
from rled.cli import main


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


def test_largest_uncertainty_meeting_a_target() -> None:
    def point(delta: float, settling: float, radius: float = 1.0) -> FrontierPoint:
        return FrontierPoint(
            delta=delta, radius=radius, umax=160.0, max_epsilon=1.0, binding=(),
            settling=settling, epsilon=0.5, gains={},
        )  # fmt: skip

    pts = [point(0.0, 5.0), point(0.05, 8.0), point(0.1, 13.0), point(0.0, 9.0, radius=2.0)]
    met = largest_uncertainty(pts, 8.5)
    assert met[1.0] == 0.05 and math.isnan(met[2.0])
    assert largest_uncertainty(pts, 20.0) == {1.0: 0.1, 2.0: 0.0}


def test_cli_writes_its_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "f"
    args = ["frontier", "--uncertainty", "0.1", "--target-settling", "30", "--out", str(out)]
    assert main(args) == 0
    data = json.loads((out / "frontier.json").read_text())
    assert len(data["points"]) == 1 and data["largest_uncertainty"] == {"1": 0.1}
    assert (out / "frontier.csv").read_text().startswith("delta,radius,umax,max_epsilon")
    assert (out / "frontier.png").stat().st_size > 10_000
    assert "largest motor uncertainty certified to settle within 30 s: ±10 %" in (
        capsys.readouterr().out
    )


def test_a_bad_target_is_refused_before_the_search(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import rled.cli.frontier as cli

    def no_search(*args: object, **kwargs: object) -> None:
        raise AssertionError("the search ran")

    monkeypatch.setattr(cli, "frontier", no_search)
    assert main(["frontier", "--target-settling", "-3", "--out", str(tmp_path)]) == 2
    assert "--target-settling must be a positive number" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("", "--uncertainty must hold at least one number"),
        ("0,abc", "--uncertainty must be comma-separated numbers"),
        ("0,1.0", "--uncertainty entries must lie in [0, 1)"),
        ("-0.1", "--uncertainty must be a non-negative"),
    ],
)
def test_bad_grid(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], value: str, message: str
) -> None:
    assert main(["frontier", "--uncertainty", value, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
