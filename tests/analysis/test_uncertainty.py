"""Per-parameter uncertainty (issue 13, part 1): its forms, its box, and that the
certificate holds on plants drawn from it."""

from __future__ import annotations

import itertools
import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import rled
from rled.analysis.certify.conditions import evaluate
from rled.analysis.certify.remark2 import Gains, derive
from rled.analysis.montecarlo.sampling import draw, sample_plant, uncertain_parameters
from rled.cli import main
from rled.model.uncertainty import MotorBox

#: A datasheet-style box: K_t ±10 %, R ±15 %, L ±30 %, and R of joint 2 measured.
DATASHEET = {
    "torque_constant": 0.1,
    "resistance": [[2.0, 2.4], [1.1, 1.4]],
    "inductance": 0.3,
}


def scenario_with(tmp_path: Path, lines: str, motors_extra: str = "") -> Path:
    """The paper's scenario with its [uncertainty] table replaced by ``lines``."""
    text = rled.embedded_scenarios()["paper"]
    start = text.index("[uncertainty]")
    end = text.index("[", start + 1)
    text = text[:start] + "[uncertainty]\n" + lines + "\n\n" + text[end:]
    if motors_extra:
        text = text.replace("[motors]\n", "[motors]\n" + motors_extra + "\n", 1)
    path = tmp_path / "box.toml"
    path.write_text(text)
    return path


def test_the_three_forms_give_the_ranges_they_say(paper: rled.Scenario) -> None:
    d = paper.plant.drives
    unc = rled.Uncertainty(motors=0.05, resistance=[[2.0, 2.4], [1.1, 1.4]], inductance=[0.3, 0.1])
    ka = unc.interval("torque_constant", d.torque_constant)  # the blanket
    np.testing.assert_allclose(ka.lo, 0.95 * d.torque_constant)
    np.testing.assert_allclose(ka.hi, 1.05 * d.torque_constant)
    r = unc.interval("resistance", d.resistance)
    np.testing.assert_array_equal(r.lo, [2.0, 1.1])
    np.testing.assert_array_equal(r.hi, [2.4, 1.4])
    ind = unc.interval("inductance", d.inductance)
    np.testing.assert_allclose(ind.hi, d.inductance * [1.3, 1.1])
    # L/R, K_m/R and K_b of the box, from the definitions: ranges of quotients of
    # independent positive intervals
    box = MotorBox.around(d, unc)
    np.testing.assert_allclose(box.x.lo, d.inductance * [0.7, 0.9] / [2.4, 1.4], rtol=1e-14)
    np.testing.assert_allclose(box.x.hi, d.inductance * [1.3, 1.1] / [2.0, 1.1], rtol=1e-14)
    n_gear = d.gear_ratio
    np.testing.assert_allclose(
        box.kmr.hi, n_gear * 1.05 * d.torque_constant / [2.0, 1.1], rtol=1e-14
    )
    np.testing.assert_allclose(box.Kb.lo, 0.95 * d.Kb, rtol=1e-14)  # K_e follows K_a


def test_blanket_and_per_kind_forms_agree(paper: rled.Scenario) -> None:
    """``motors = δ`` is the same box as each of K_a, R, L at δ."""
    d = paper.plant.drives
    a = MotorBox.around(d, rled.Uncertainty(motors=0.1))
    b = MotorBox.around(
        d, rled.Uncertainty(torque_constant=0.1, resistance=[0.1, 0.1], inductance=0.1)
    )
    for name in ("x", "Kb", "kmr", "resistance"):
        np.testing.assert_array_equal(getattr(a, name).lo, getattr(b, name).lo)
        np.testing.assert_array_equal(getattr(a, name).hi, getattr(b, name).hi)


def test_check_is_sound_on_plants_of_a_per_kind_box(
    paper: rled.Scenario, rng: np.random.Generator
) -> None:
    """Every condition's worst-case bound over the box is no better than its value on
    each plant drawn from it: corners and random points of a box with different
    widths per kind, an absolute interval, an uncertain rotor inertia and robot kinds."""
    c = paper.controller
    unc = rled.Uncertainty(
        torque_constant=0.08,
        resistance=[[2.0, 2.4], [1.1, 1.4]],
        inductance=0.3,
        rotor_inertia=0.1,
        masses=[0.05, 0.1],
        com=0.04,
    )
    gains = Gains.of(replace(c, epsilon=0.05, A=0.5 * c.A))
    box = MotorBox.around(paper.plant.drives, unc)
    worst = evaluate(
        gains, derive(gains, c.phi_desired, box), box, unc.robot_bounds(paper.plant), 1.0
    )
    params = uncertain_parameters(replace(paper, uncertainty=unc))
    lo = np.array([p.lo for p in params])
    hi = np.array([p.hi for p in params])
    corners = [np.where(s, hi, lo) for s in itertools.islice(
        itertools.product([False, True], repeat=len(params)), 0, None, 97)]  # fmt: skip
    samples = corners + [rng.uniform(lo, hi) for _ in range(30)]
    for values in samples:
        plant = sample_plant(paper.plant, params, values)
        exact = rled.Uncertainty()
        b0 = MotorBox.around(plant.drives, exact)
        one = evaluate(gains, derive(gains, c.phi_desired, b0), b0, exact.robot_bounds(plant), 1.0)
        for cid in worst.lhs:
            assert float(worst.lhs[cid]) <= float(one.lhs[cid]) * (1 + 1e-9) + 1e-12, cid
            assert float(worst.rhs[cid]) >= float(one.rhs[cid]) * (1 - 1e-9) - 1e-12, cid


def test_montecarlo_draws_inside_each_kinds_range(paper: rled.Scenario) -> None:
    unc = rled.Uncertainty(**DATASHEET, rotor_inertia=0.2)  # type: ignore[arg-type]
    sc = replace(paper, uncertainty=unc)
    params = uncertain_parameters(sc)
    names = [p.name for p in params]
    assert "motors.rotor_inertia[2]" in names and "motors.back_emf_constant[1]" not in names
    values = draw(params, 400, seed=3)
    for p, column in zip(params, values.T, strict=True):
        assert p.lo <= column.min() and column.max() <= p.hi
        # uniform: the sample spans most of the range
        assert column.max() - column.min() > 0.9 * (p.hi - p.lo)
    r2 = values[:, names.index("motors.resistance[2]")]
    assert r2.min() >= 1.1 and r2.max() <= 1.4
    plant = sample_plant(paper.plant, params, values[0])
    d = plant.drives
    np.testing.assert_allclose(d.back_emf_constant / d.torque_constant, 1.0)  # tied
    assert d.rotor_inertia[0] == values[0, names.index("motors.rotor_inertia[1]")]


@pytest.mark.parametrize(
    ("lines", "message"),
    [
        ("resistance = 1.0", r"resistance must be a relative half-width in \[0, 1\); got 1\.0"),
        ("inductance = [0.1]", r"inductance must have one entry per joint or link \(2\); got 1"),
        (
            "resistance = [[2.5, 2.6], [1.0, 1.3]]",
            r"resistance\[1\]: the interval \[2\.5, 2\.6\] must hold the nominal value",
        ),
        ("masses = [[1.0, 2.0, 3.0], [1, 2]]", r"masses\[1\] must be an interval \[lo, hi\]"),
        ("com = []", r"com must be a half-width, a list of them or of \[lo, hi\]; got \[\]"),
        (
            "torque_constant = -0.1",
            r"uncertainty\.torque_constant must be a non-negative number; got -0\.1",
        ),
        (
            "back_emf_constant = 0.1",
            r"uncertainty\.back_emf_constant applies when motors\.back_emf_constant is given",
        ),
        ("stiffness = 0.1", r"uncertainty\.stiffness"),
    ],
)
def test_bad_widths_are_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], lines: str, message: str
) -> None:
    assert main(["check", str(scenario_with(tmp_path, lines))]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert re.search(message, err), err


def test_check_reports_and_uses_the_per_kind_box(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], paper: rled.Scenario
) -> None:
    lines = "\n".join(
        [
            "torque_constant = 0.1",
            "resistance = [[2.0, 2.4], [1.1, 1.4]]",
            "inductance = 0.3",
            "back_emf_constant = 0.05",
        ]
    )
    ke = ", ".join(str(v) for v in paper.plant.drives.torque_constant)
    path = scenario_with(tmp_path, lines, motors_extra=f"back_emf_constant = [{ke}]")
    d = paper.plant.drives
    main(["check", str(path)])
    text = capsys.readouterr().out
    assert "resistance in [2, 2.4], [1.1, 1.4]" in text and "inductance ±30 %" in text
    sc = rled.load_scenario(path)
    box = MotorBox.around(sc.plant.drives, sc.uncertainty)
    # K_e given apart from K_a: its own ±5 %, not K_a's ±10 %
    np.testing.assert_allclose(box.Kb.hi, 1.05 * d.Kb, rtol=1e-14)
    np.testing.assert_allclose(box.kmr.lo, d.gear_ratio * 0.9 * d.torque_constant / [2.4, 1.4])


def test_narrowing_keeps_the_form_and_shrinks_towards_the_nominal(paper: rled.Scenario) -> None:
    d = paper.plant.drives  # R = (2.3, 1.2) ohm
    unc = rled.Uncertainty(motors=0.1, resistance=[[2.0, 2.4], [1.1, 1.4]], inductance=[0.3, 0.1])
    r = unc.narrowed("resistance", 0.5, d.resistance).interval("resistance", d.resistance)
    np.testing.assert_allclose(r.lo, [2.15, 1.15])
    np.testing.assert_allclose(r.hi, [2.35, 1.3])
    assert unc.narrowed("inductance", 0.5, d.inductance).inductance == (0.15, 0.05)
    assert unc.narrowed("torque_constant", 0.0, d.torque_constant).width("torque_constant") == 0
    assert unc.relative_half_width("resistance", d.resistance) == pytest.approx(0.2 / 1.2)


def test_sensitivity_slopes_and_ranking(
    paper: rled.Scenario, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With the cap replaced by a known function of the box, 1 − Σ c_k δ_k (δ_k each
    kind's relative half-width, computed here from the intervals), the slopes are the
    c_k and the ranking follows them."""
    import rled.analysis.cap_sensitivity as cs
    from rled.analysis.epsilon_cap import EpsilonCap

    weights = {"torque_constant": 1.0, "resistance": 2.0, "inductance": 0.5}
    d = paper.plant.drives

    def cap(*args: object, uncertainty: rled.Uncertainty, **kwargs: object) -> EpsilonCap:
        total = 0.0
        for k, c in weights.items():
            p = np.asarray(getattr(d, k))
            iv = uncertainty.interval(k, p)
            total += c * float(np.max(np.maximum(p - iv.lo, iv.hi - p) / p))
        return EpsilonCap(max_epsilon=1.0 - total, controller=paper.controller, binding=(),
                          umax=160.0, radius=1.0, candidates=1)  # fmt: skip

    monkeypatch.setattr(cs, "max_epsilon", cap)
    sc = replace(paper, uncertainty=rled.Uncertainty(torque_constant=0.1, resistance=0.04,
                                                     inductance=0.3))  # fmt: skip
    s = cs.cap_sensitivity(sc, umax=160.0)
    assert s.cap == pytest.approx(1 - 0.1 - 0.08 - 0.15)
    assert [k.kind for k in s.kinds] == ["inductance", "torque_constant", "resistance"]
    for k in s.kinds:
        assert k.slope == pytest.approx(weights[k.kind])
        assert k.cap_exact == pytest.approx(s.cap + weights[k.kind] * k.half_width)


def test_the_documented_example_box_loads_and_checks(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    readme = (Path(__file__).parents[2] / "docs" / "howto" / "uncertainty.md").read_text()
    start = readme.index("```toml\n[uncertainty]\ntorque_constant") + len("```toml\n")
    block = readme[start : readme.index("```", start)]
    path = scenario_with(tmp_path, block.removeprefix("[uncertainty]\n"))
    sc = rled.load_scenario(path)
    assert sc.uncertainty.width("resistance") == ((2.1, 2.5), (1.1, 1.3))
    assert sc.uncertainty.width("rotor_inertia") == 0.05
    code = main(["check", str(path), "--json"])  # exit 0 exactly when every condition holds
    doc = json.loads(capsys.readouterr().out)
    assert code == (0 if doc["all_hold"] else 1)


def test_an_interval_without_its_nominal_value_is_refused_on_loading(tmp_path: Path) -> None:
    """run used to accept the box that check refused: the loader refuses it for both."""
    path = scenario_with(tmp_path, "resistance = [[2.5, 2.6], [1.0, 1.3]]")
    with pytest.raises(rled.ScenarioError, match=r"resistance\[1\]: the interval \[2\.5, 2"):
        rled.load_scenario(path)
