"""Voltage saturation, the driver current limit, anti-windup and friction."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

import rled
from rled import Plant
from rled.cli import main
from rled.control.sampled import SampledProposition1
from rled.model.friction import Friction

PAPER = rled.embedded_scenarios()["paper"]


def limited(paper: rled.Scenario, **limits: object) -> Plant:
    return Plant(robot=paper.plant.robot, drives=paper.plant.drives, **limits)  # type: ignore[arg-type]


def test_voltage_limit_respected_at_every_sample(paper: rled.Scenario) -> None:
    plant = limited(paper, voltage_limit=np.array([24.0, 12.0]))
    for traj in (
        rled.simulate(
            plant, paper.controller, paper.initial_state, duration=3.0, solver=paper.solver
        ),
        rled.simulate(
            plant,
            SampledProposition1(paper.controller, 1e-3),
            paper.initial_state,
            duration=3.0,
            solver=paper.solver,
        ),
    ):
        assert np.all(np.abs(traj.voltage) <= np.array([24.0, 12.0]) + 1e-12)
        assert np.any(np.isclose(np.abs(traj.voltage[:, 0]), 24.0))  # it did saturate


def test_saturation_changes_the_run_only_when_reached(paper: rled.Scenario) -> None:
    free = rled.simulate(
        paper.plant, paper.controller, paper.initial_state, duration=2.0, solver=paper.solver
    )
    wide = rled.simulate(
        limited(paper, voltage_limit=np.array([1e3, 1e3])),
        paper.controller,
        paper.initial_state,
        duration=2.0,
        solver=paper.solver,
    )
    tight = rled.simulate(
        limited(paper, voltage_limit=np.array([24.0, 24.0])),
        paper.controller,
        paper.initial_state,
        duration=2.0,
        solver=paper.solver,
    )
    np.testing.assert_allclose(wide.q, free.q, atol=1e-9)
    assert np.abs(tight.q - free.q).max() > 1e-2


def test_current_limit_holds(paper: rled.Scenario) -> None:
    plant = limited(paper, current_limit=np.array([10.0, 3.0]))
    traj = rled.simulate(
        plant, paper.controller, paper.initial_state, duration=2.0, solver=paper.solver
    )
    assert np.all(np.abs(traj.current) <= np.array([10.0, 3.0]) * (1 + 1e-6))
    assert np.abs(traj.current[:, 0]).max() > 9.99  # the limit was reached


def test_anti_windup_freezes_the_saturated_block(paper: rled.Scenario) -> None:
    c = replace(paper.controller, voltage_limit=np.array([24.0, 24.0]), anti_windup=True)
    q, dq = np.zeros(2), np.zeros(2)
    xc = c.initial_state()
    assert c.saturated(xc, q, dq).all()  # 200 · π/4 V and 200 · π/8 V exceed 24 V
    np.testing.assert_array_equal(c.derivative(0.0, xc, q, dq)[2:], 0.0)
    plain = replace(c, anti_windup=False)
    assert np.all(plain.derivative(0.0, xc, q, dq)[2:] != 0.0)
    # only the saturated joint's block is frozen
    one = replace(c, voltage_limit=np.array([24.0, 100.0]))
    d = one.derivative(0.0, xc, q, dq)[2:]
    assert d[0] == d[1] == 0.0 and d[2] != 0.0


def test_anti_windup_shortens_settling_under_a_tight_limit(paper: rled.Scenario) -> None:
    """At 9 V (gravity alone needs 7.7 V on joint 1) conditional integration helps joint 1."""
    plant = limited(paper, voltage_limit=np.array([9.0, 9.0]))
    settle = {}
    for aw in (False, True):
        c = replace(paper.controller, voltage_limit=plant.voltage_limit, anti_windup=aw)
        traj = rled.simulate(plant, c, paper.initial_state, duration=40.0, solver=paper.solver)
        settle[aw] = rled.metrics(traj, c.q_desired).settling_time
    assert settle[True][0] < settle[False][0] - 0.3
    assert np.all(np.isfinite(settle[True]))


@pytest.mark.parametrize("side", ["link", "motor"])
def test_friction_dissipates(
    paper: rled.Scenario, side: str, rng: np.random.Generator, power_balance: Callable[..., Any]
) -> None:
    fr = Friction(
        viscous=np.array([0.5, 0.2]) / (225 if side == "motor" else 1),
        coulomb=np.array([2.0, 1.0]) / (15 if side == "motor" else 1),
        side=side,
    )
    for dq in rng.normal(size=(200, 2)) * 2:
        assert dq @ fr.link_torque(dq, paper.plant.drives.gear_ratio) >= 0
    plant = Plant(robot=paper.plant.robot, drives=paper.plant.drives, friction=fr)
    balance = power_balance(plant, np.array([0.0, 0.0, 1.0, -0.5, 0.0, 0.0]), 1e-9)
    assert balance.residual < 1e-7 * balance.initial_energy
    assert balance.friction > 1e-3 * balance.initial_energy  # friction took a real share


def test_motor_side_friction_reflects_through_the_gear() -> None:
    fr = Friction(viscous=np.array([0.01]), coulomb=np.array([0.1]), width=0.05, side="motor")
    n = np.array([15.0])
    dq = np.array([0.2])
    expected = 15 * (0.01 * 15 * 0.2 + 0.1 * np.tanh(15 * 0.2 / 0.05))
    np.testing.assert_allclose(fr.link_torque(dq, n), [expected], rtol=1e-14)


def test_check_warns_when_the_run_saturates(
    tmp_path: object, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "sat.toml"  # type: ignore[operator]
    path.write_text(
        PAPER.replace(
            "gear_ratio = [15.0, 15.0]", "gear_ratio = [15.0, 15.0]\nvoltage_limit = [24.0, 24.0]"
        ).replace("duration = 50.0", "duration = 5.0")
    )
    main(["check", str(path)])
    err = capsys.readouterr().err
    assert "saturates motors.voltage_limit on joint 1" in err
    assert "does not cover saturation" in err


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ("voltage_limit = [24.0, -1.0]", r"motors\.voltage_limit must have 2 positive entries"),
        ("current_limit = [0.0, 3.0]", r"motors\.current_limit must have 2 positive entries"),
        ("voltage_limit = [24.0]", r"motors\.voltage_limit must have 2 positive"),
        ("viscous_friction = [-0.1, 0.0]", r"motors\.viscous_friction must have 2 non-negative"),
        (
            'coulomb_friction = [0.1, 0.1]\nfriction_side = "rotor"',
            r"motors\.friction_side must be one of 'link', 'motor'; got 'rotor'",
        ),
        (
            "coulomb_friction = [0.1, 0.1]\nfriction_width = 0.0",
            r"motors\.friction_width must be a positive number",
        ),
        ("friction_width = 0.1", r"friction_width and motors\.friction_side need"),
    ],
)
def test_bad_limit_and_friction_values(line: str, message: str) -> None:
    text = PAPER.replace("gear_ratio = [15.0, 15.0]", f"gear_ratio = [15.0, 15.0]\n{line}")
    with pytest.raises(rled.ScenarioError, match=message):
        rled.parse_scenario(text)


def test_anti_windup_needs_a_limit() -> None:
    text = PAPER.replace("epsilon = 0.27 ", "epsilon = 0.27\nanti_windup = true\n#")
    with pytest.raises(rled.ScenarioError, match=r"anti_windup needs motors\.voltage_limit"):
        rled.parse_scenario(text)
