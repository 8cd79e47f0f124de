"""Proposition 1 tuned under the computed certificate (issue 31): the gains it returns are
certified, and the runs on the box's corners settle within the certified bound; the
segment it shrinks along is the one its docstring states; where the fast gains do not
certify, the bisection keeps the last s that does; where nothing certifies it says why."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import rled
import rled.analysis.law_tuning.computed as tuning
from rled.analysis.certify.computed_record import ComputedCertificate
from rled.analysis.law_tuning import Budget, SearchSettings, box_plants
from rled.analysis.law_tuning.computed import computed_tune, segment
from rled.cli import main
from rled.core.errors import RLEDError

#: A tiny search (the test is that what is returned is certified and true, not that the
#: search is good).
SETTINGS = SearchSettings(generations=1, population=1, rounds=1, corners=1, random_plants=1)
TIGHT = rled.SolverOptions(solver="reference", rtol=1e-10, atol=1e-12)


@pytest.fixture(scope="module")
def near() -> rled.Scenario:
    """The ``paper-fast`` gains (a plain search's, inputs here) 0.01 rad short of q_d,
    with joint 1's R ±5 % (two corners), 2 s runs."""
    sc = rled.load_scenario("paper-fast")
    x0 = sc.initial_state.copy()
    x0[2:4] = sc.controller.q_desired - 0.01
    return replace(sc, initial_state=x0, duration=2.0,
                   uncertainty=rled.Uncertainty(resistance=(0.05, 0.0)))  # fmt: skip


def test_the_segment_is_geometric_in_positive_gains_and_linear_in_kd() -> None:
    sc = rled.load_scenario("paper-fast")
    near_c = sc.controller
    far_c = replace(near_c, KP=4 * near_c.KP, KD=-near_c.KD, epsilon=near_c.epsilon / 9)
    half = segment(near_c, far_c, 0.5)
    np.testing.assert_allclose(half.KP, 2 * near_c.KP)  # √(1 · 4)
    np.testing.assert_allclose(half.KD, 0.0, atol=1e-12)  # halfway between K and −K
    assert half.epsilon == pytest.approx(near_c.epsilon / 3)
    np.testing.assert_allclose(half.KV, near_c.KV)
    for s, want in ((0.0, near_c), (1.0, far_c)):  # the ends exactly: what was searched
        got = segment(near_c, far_c, s)
        for key in ("KP", "KD", "KV", "A", "B", "Gamma", "epsilon"):
            np.testing.assert_array_equal(getattr(got, key), getattr(want, key))


def test_the_tuned_gains_are_certified_and_settle_within_the_bound(near: rled.Scenario) -> None:
    """The certificate returned holds within the supply, and each corner plant of the
    box and the nominal, simulated on the reference path (tight), settles within the
    certified bound with peak |u| inside the set's voltage bound."""
    budget = Budget(supply=160.0, current=20.0, horizon=near.duration)
    found = computed_tune(near, budget=budget, settings=SETTINGS, max_cells=600)
    cert = found.certificate
    assert cert.holds and cert.within_limits and found.verdict.certified
    assert 0.0 <= found.blend <= 1.0
    assert isinstance(found.fast.controller, rled.Proposition1)
    want = segment(near.controller, found.fast.controller, found.blend)
    np.testing.assert_allclose(found.controller.KP, want.KP)
    for plant in box_plants(near, corners=None, random_plants=0, seed=0):
        run = rled.simulate(plant, found.controller, near.initial_state, duration=1.5,
                            output_interval=1e-3, solver=TIGHT)  # fmt: skip
        assert run.stats.solver == "reference"
        m = rled.metrics(run, near.controller.q_desired)
        assert np.all(m.settling_time <= cert.settling_bound)
        assert np.all(m.peak_voltage <= cert.voltage_bound)


def fake(accept: float) -> tuple[list[float], object]:
    """A stand-in certificate that holds exactly for s ≤ ``accept`` on the segment (read
    back from the gains' ε, which the segment moves geometrically from 1 to 1024)."""
    asked: list[float] = []

    def certify(sc: rled.Scenario, *, umax: float, max_cells: int) -> ComputedCertificate:
        s = float(np.log2(sc.controller.epsilon) / 10)
        asked.append(s)
        n = sc.plant.n
        return ComputedCertificate(
            holds=s <= accept, alpha=1.0, P=np.eye(5 * n), scale=np.ones(5 * n), level=1.0,
            q_range=np.zeros((n, 2)), settling_bound=1.0, band=np.ones(n),
            voltage_bound=np.zeros(n), supply=np.full(n, umax), current_bound=np.zeros(n),
            current_limit=np.full(n, np.inf), sample_time=None, cells=1, design_alpha=1.0,
            sample_time_bound=1.0, sampling=(1.0, 1.0, 0.0),
            failure="" if s <= accept else f"refused at s = {s:g}",
        )  # fmt: skip

    return asked, certify


@pytest.mark.parametrize("accept", [0.3, 1.0, -1.0])
def test_the_shrink_keeps_the_last_certified_s(
    near: rled.Scenario, monkeypatch: pytest.MonkeyPatch, accept: float
) -> None:
    """With a certificate that holds for s ≤ ``accept``: s = 1 first; where it is refused,
    s = 0, then four halvings, and the s kept is the largest certified one they visit
    (0.25 for 0.3: 0.5 no, 0.25 yes, 0.375 no, 0.3125 no); where even s = 0 is refused,
    an error names both refusals."""
    base = replace(near, controller=replace(near.controller, epsilon=1.0))
    far = replace(base.controller, epsilon=1024.0)
    fast = tuning.verdict(base, "proposition1", "proposition1", far, {},
                                  Budget(supply=160.0, current=20.0, horizon=base.duration),
                                  box_plants(base, corners=1, random_plants=0, seed=0),
                                  certified=False)  # fmt: skip
    monkeypatch.setattr(tuning, "tune_law", lambda *a, **k: fast)
    asked, certify = fake(accept)
    monkeypatch.setattr(tuning, "certify_scenario", certify)
    budget = Budget(supply=160.0, current=20.0, horizon=base.duration)
    settings = replace(SETTINGS, random_plants=1)
    if accept < 0:
        with pytest.raises(RLEDError, match=r"neither .*s = 1.* nor .*s = 0"):
            computed_tune(base, budget=budget, settings=settings)
        assert asked == [1.0, 0.0]
        return
    found = computed_tune(base, budget=budget, settings=settings)
    if accept == 1.0:
        assert asked == [1.0] and found.blend == 1.0 and found.certifications == 1
        assert found.verdict.label == "proposition1 (computed)"
        return
    np.testing.assert_allclose(asked, [1.0, 0.0, 0.5, 0.25, 0.375, 0.3125])
    assert found.blend == 0.25 and found.certifications == 6
    assert found.controller.epsilon == pytest.approx(2.0**2.5)


def test_the_cli_refuses_the_papers_options_with_the_computed_certificate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for extra in (["--radius", "0.5"], ["--hold-box"], ["--solver", "reference"]):
        out = tmp_path / "t.toml"
        code = main(["tune", "--certificate", "computed", *extra, "--out", str(out)])
        assert code == 2
        err = capsys.readouterr().err
        assert f"{extra[0]} " in err and "drop " + extra[0] in err and err.count("\n") == 1
        assert not out.exists()
