"""Remark 2, the stability conditions, their soundness under uncertainty, and `rled check`."""

from __future__ import annotations

import itertools
import json
import math
from dataclasses import replace

import numpy as np
import pytest

import rled
from rled.analysis.certify.check import check
from rled.analysis.certify.conditions import CONDITIONS, evaluate
from rled.analysis.certify.remark2 import Gains, derive, implementable_gains
from rled.cli import main
from rled.model.uncertainty import MotorBox

IDS = [cid for cid, _ in CONDITIONS]


def nominal_check(sc: rled.Scenario, **gain_changes: object) -> dict[str, bool]:
    c = replace(sc.controller, **gain_changes)  # type: ignore[arg-type]
    rep = check(sc.plant, c, sc.initial_state, radius=sc.radius)
    return {r.id: r.holds for r in rep.conditions}


def test_paper_gains_nominal_all_hold(paper: rled.Scenario) -> None:
    rep = check(paper.plant, paper.controller, paper.initial_state, radius=1.0)
    assert rep.all_hold, [c.id for c in rep.conditions if not c.holds]
    assert rep.radius >= 1.0  # the paper's claim: its gains certify the ball ‖x‖ < 1
    assert rep.violations == ()


def test_derived_values_by_hand(paper: rled.Scenario) -> None:
    """Remark 2 for joint 1 of Section 4, written out with its arithmetic."""
    x = 9.6e-3 / 2.3  # L1/R1 [s]
    kb = 15 * 0.573  # K_b1 = K_m1
    eps, a, b, kp, kd, kv = 0.27, 110.0, 19.0, 200.0, 250.0, 90.0
    psi = 500 * math.sin(math.pi / 4) ** 2 + 500 * math.sin(3 * math.pi / 8) ** 2  # (33)
    f4 = b / (1 - x * a)
    f3 = kd + eps * kb + eps * x * psi
    f1 = kp - eps * kb - eps * x * psi + f3 * f4 + psi
    f2 = 1 / (1 - eps * x + eps * x * f4)
    kv_ = (kv - x * f1) * f2
    kp_low = kp - eps * kb - eps * kv_ - eps * x * psi
    kd_low = (kd + eps * kb + eps * kv_ + eps * x * psi) / (1 - x * a)
    kmr = 15 * 0.573 / 2.3
    d = derive(
        Gains.of(paper.controller),
        paper.controller.phi_desired,
        MotorBox.around(paper.plant.drives),
    )
    for got, want in [
        (d.Psi, psi),
        (d.F4, f4),
        (d.F3, f3),
        (d.F1, f1),
        (d.F2, f2),
        (d.Kv, kv_),
        (d.KP_low, kp_low),
        (d.KD_low, kd_low),
        (d.KP_prime, kmr * kp_low),
        (d.KD, kmr * kd_low),
    ]:
        assert got.lo[0] == pytest.approx(want, rel=1e-12)
        assert got.hi[0] == pytest.approx(want, rel=1e-12)


def test_round_trip_11_to_16(paper: rled.Scenario, rng: np.random.Generator) -> None:
    drives = paper.plant.drives
    x, kb = drives.inductance / drives.resistance, drives.Kb
    for _ in range(20):
        f = rng.uniform(0.5, 2.0, size=5)
        c = replace(
            paper.controller,
            KP=paper.controller.KP * f[0],
            KD=paper.controller.KD * f[1],
            KV=paper.controller.KV * f[2],
            A=paper.controller.A * f[3] * 0.5,
            epsilon=0.27 * f[4],
        )
        g = Gains.of(c)
        d = derive(g, c.phi_desired, MotorBox.around(drives))
        kp, kd, kv = implementable_gains(d.KP_low.lo, d.KD_low.lo, d.Kv.lo, g, c.phi_desired, x, kb)
        np.testing.assert_allclose(kp, c.KP, rtol=1e-10)
        np.testing.assert_allclose(kd, c.KD, rtol=1e-10)
        np.testing.assert_allclose(kv, c.KV, rtol=1e-10)


# Each gain change breaks the named condition; comments say what else it must break.
BREAKERS = [
    ("10a", {"B": np.array([15.0, 15.0])}),  # (30) needs B > 18.96, so it fails too
    ("10b", {"A": np.array([241.0, 110.0])}),  # L R⁻¹ A > 1: F4 < 0 breaks much more
    ("25", {"KP": np.array([80.0, 200.0])}),
    ("26a", {"epsilon": 8.0}),  # only a large ε breaks (26a); (28b), (29b), (31) fail too
    ("26b", {"epsilon": 6.0}),  # like (26a), only a large ε: most others fail too
    ("28a", {"KP": np.array([30.0, 200.0])}),  # implies (25)
    ("28b", {"KD": np.array([2000.0, 2000.0]), "KV": np.array([400.0, 400.0])}),
    ("29a", {"KD": np.array([-400.0, 250.0])}),  # K̲_D < 0 too
    ("29b", {"epsilon": 0.45}),
    ("30", {"B": np.array([18.0, 18.0])}),
    ("31", {"A": np.array([1.0, 110.0])}),
    # F2 = 1/(1 + εL/R (F4 − 1)) < 0 needs F4 < 1 − R/(εL): with B > 1 and a sane ε
    # only a negative F4, i.e. (10b) broken
    ("32", {"A": np.array([241.0, 110.0])}),
    ("Kv", {"KV": np.array([30.0, 90.0])}),
    ("KP_low", {"KV": np.array([3000.0, 90.0])}),  # ε K_v > K̄_P
    ("KD_low", {"KD": np.array([-400.0, 250.0])}),
]


@pytest.mark.parametrize(("cid", "change"), BREAKERS, ids=[b[0] for b in BREAKERS])
def test_each_condition_can_fail(paper: rled.Scenario, cid: str, change: dict[str, object]) -> None:
    holds = nominal_check(paper, **change)
    assert not holds[cid]


def test_isolated_failures(paper: rled.Scenario) -> None:
    """Where one change can break a single condition, it breaks only that one."""
    for cid, change in [
        ("29b", {"epsilon": 0.45}),
        ("30", {"B": np.array([18.0, 18.0])}),
        ("28b", {"KD": np.array([2000.0, 2000.0]), "KV": np.array([400.0, 400.0])}),
        ("Kv", {"KV": np.array([30.0, 90.0])}),
    ]:
        failing = [k for k, v in nominal_check(paper, **change).items() if not v]
        assert failing == [cid]


def _nominal_lhs(
    paper: rled.Scenario,
    g: Gains,
    ka: np.ndarray,
    r: np.ndarray,
    ell: np.ndarray,
    robot: rled.Robot | None = None,
) -> dict[str, np.ndarray]:
    d0 = paper.plant.drives
    drives = rled.Drives(
        torque_constant=ka,
        resistance=r,
        inductance=ell,
        rotor_inertia=d0.rotor_inertia,
        gear_ratio=d0.gear_ratio,
    )
    arm = robot if robot is not None else paper.plant.robot
    box = MotorBox.around(drives)
    v = evaluate(
        g, derive(g, paper.controller.phi_desired, box), box, arm.bounds(d0.reflected_inertia), 1.0
    )
    return {"lhs": v.lhs, "rhs": v.rhs}  # type: ignore[dict-item]


def test_sound_under_uncertainty(paper: rled.Scenario, rng: np.random.Generator) -> None:
    """No plant in the box (corners included) has a better margin than the reported worst."""
    c = paper.controller
    k = 12
    f = rng.uniform(0.6, 1.6, size=(k, 5))
    g = Gains(
        KP=c.KP * f[:, :1],
        KD=c.KD * f[:, 1:2],
        KV=c.KV * f[:, 2:3],
        Gamma=np.broadcast_to(c.Gamma, (k, 3)),
        A=c.A * f[:, 3:4] * 0.8,
        B=np.broadcast_to(c.B, (k, 2)),
        epsilon=0.27 * f[:, 4],
    )
    unc = rled.Uncertainty(motors=0.1, robot=0.1)
    d0, arm = paper.plant.drives, paper.plant.robot
    box = MotorBox.around(d0, unc)
    worst = evaluate(g, derive(g, c.phi_desired, box), box, unc.robot_bounds(paper.plant), 1.0)
    corners = [np.array(s) for s in itertools.product([0.9, 1.1], repeat=6)]
    samples = corners + [rng.uniform(0.9, 1.1, 6) for _ in range(40)]
    for s in samples:
        fr = rng.uniform(0.9, 1.1, size=6)
        robot = rled.PlanarTwoLink(
            masses=arm.masses * fr[:2],
            lengths=arm.lengths,
            com=arm.com * fr[2:4],
            inertias=arm.inertias * fr[4:],
        )
        got = _nominal_lhs(
            paper,
            g,
            d0.torque_constant * s[:2],
            d0.resistance * s[2:4],
            d0.inductance * s[4:],
            robot,
        )
        for cid in IDS:
            assert np.all(got["lhs"][cid] >= worst.lhs[cid]), cid
            assert np.all(got["rhs"][cid] <= worst.rhs[cid] + 1e-12), cid


def test_paper_gains_fail_28b_under_ten_percent(paper: rled.Scenario) -> None:
    """The paper says its gains pass Remark 2 with 10 % motor uncertainty; they do not.

    A plant at a corner of the box violates (28b), so the failure is not conservatism
    of the method; and the reported bound is below every corner's value.
    """
    rep = check(
        paper.plant,
        paper.controller,
        paper.initial_state,
        uncertainty=paper.uncertainty,
        radius=1.0,
    )
    failing = [c.id for c in rep.conditions if not c.holds]
    assert failing == ["28b"]
    g = Gains.of(paper.controller)
    d0 = paper.plant.drives
    corner_values = [
        float(
            _nominal_lhs(
                paper,
                g,
                d0.torque_constant * np.array(s[:2]),
                d0.resistance * np.array(s[2:4]),
                d0.inductance * np.array(s[4:]),
            )["lhs"]["28b"]
        )
        for s in itertools.product([0.9, 1.1], repeat=6)
    ]
    assert min(corner_values) < paper.controller.epsilon  # a real plant violates (28b)
    assert min(corner_values) >= rep.conditions[IDS.index("28b")].lhs  # and we bound it


def test_batch_equals_one_by_one(paper: rled.Scenario, rng: np.random.Generator) -> None:
    c = paper.controller
    k = 30
    f = rng.uniform(0.5, 2.0, size=(k, 3))
    g = Gains(
        KP=c.KP * f[:, :1],
        KD=c.KD * f[:, 1:2],
        KV=c.KV * f[:, 2:3],
        Gamma=np.broadcast_to(c.Gamma, (k, 3)),
        A=np.broadcast_to(c.A, (k, 2)),
        B=np.broadcast_to(c.B, (k, 2)),
        epsilon=np.full(k, 0.27),
    )
    box = MotorBox.around(paper.plant.drives, rled.Uncertainty(motors=0.1))
    bounds = paper.plant.robot.bounds(paper.plant.drives.reflected_inertia)
    batch = evaluate(g, derive(g, c.phi_desired, box), box, bounds, 1.0)
    for j in range(k):
        cj = replace(c, KP=g.KP[j], KD=g.KD[j], KV=g.KV[j])
        one = check(
            paper.plant,
            cj,
            paper.initial_state,
            uncertainty=rled.Uncertainty(motors=0.1),
            radius=1.0,
        )
        for row in one.conditions:
            assert batch.lhs[row.id][j] == row.lhs
            assert bool(batch.holds(row.id)[j]) == row.holds


def test_initial_state_and_theta_bar(paper: rled.Scenario, paper_long_run: rled.Trajectory) -> None:
    rep = check(paper.plant, paper.controller, paper.initial_state, radius=1.0)
    d = rep.derived
    q_err = -paper.controller.q_desired
    xi = d.KP_low.lo * q_err / paper.plant.drives.resistance  # ξ(0) = −R⁻¹u_c(0), i(0) = 0
    theta_star = paper.plant.theta_star
    expected = math.sqrt(q_err @ q_err + theta_star @ theta_star + xi @ xi / 2)
    assert rep.initial.norm == pytest.approx(expected, rel=1e-12)
    assert rep.initial.norm > 60 > rep.radius and not rep.covered
    # θ̄ is where the simulated θ̂ goes (independent check by simulation, 100 s)
    np.testing.assert_allclose(
        paper_long_run.controller_states["theta_hat"][-1], rep.initial.theta_bar, atol=1e-6
    )


def test_assumption_violation_reported(paper: rled.Scenario) -> None:
    phi = paper.controller.phi_desired.copy()
    phi[1, 0] = 0.3  # column 1 now in two rows: Ψ not diagonal
    c = replace(paper.controller, phi_desired=phi)
    rep = check(paper.plant, c, paper.initial_state)
    assert not rep.all_hold
    assert any("Assumption 3" in v for v in rep.violations)
    assert any("Assumption 1" in v for v in rep.violations)


def radius_30(sc: rled.Scenario) -> float:
    """(30) for the two-link arm, from its masses and lengths: (½ λ_m(B) d_m − d_M)/(2 k_c)
    with k_c = 4 m2 l1 lc2 (Kelly, Santibáñez & Loría 2005, Ch. 4) and d_m, d_M the
    extremes of λ(M(q) + N J N) on a 0.018° grid of q2 (the bound is at cos q2 = ±1)."""
    robot, drives = sc.plant.robot, sc.plant.drives
    m2, l1, lc2 = robot.masses[1], robot.lengths[0], robot.com[1]
    njn = np.diag(drives.gear_ratio**2 * drives.rotor_inertia)
    eig = np.array([np.linalg.eigvalsh(robot.mass_matrix(np.array([0.0, q2])) + njn)
                    for q2 in np.linspace(0.0, 2.0 * np.pi, 20_001)])  # fmt: skip
    b = float(np.min(sc.controller.B))
    return (0.5 * b * eig[:, 0].min() - eig[:, -1].max()) / (2.0 * 4.0 * m2 * l1 * lc2)


def test_cli_check_exit_codes(
    tmp_path: object, capsys: pytest.CaptureFixture[str], paper: rled.Scenario
) -> None:
    assert main(["check"]) == 1  # the paper's scenario has 10 % motor uncertainty: 28b fails
    out = capsys.readouterr().out
    assert "28b" in out and "NOT covered" in out
    radius = radius_30(paper)
    assert f"certified radius (30): {radius:.4f}" in out
    path = tmp_path / "nominal.toml"  # type: ignore[operator]
    path.write_text(rled.embedded_scenarios()["paper"].replace("motors = 0.10", "motors = 0.0"))
    assert main(["check", str(path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["all_hold"] is True and doc["radius"] == pytest.approx(radius, rel=1e-6)
    assert [c["id"] for c in doc["conditions"]] == IDS
    assert set(doc["derived"]) == {"Kv", "KP_low", "KD_low", "KP_prime", "KD", "F2"}
    assert set(doc["bounds"]) == {"k_g", "k_c", "d_m", "d_M"}
    assert {"id", "lhs", "rhs", "holds"} <= set(doc["conditions"][0])
    assert doc["method"].startswith("nominal values")


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("epsilon = 0.27", "epsilon = -0.27", "controller.epsilon must be a positive number"),
        ("radius = 1.0", "radius = -1.0", "design.radius must be a positive number"),
        ("motors = 0.10", "motors = 1.0", "uncertainty.motors must be a relative half-width"),
        ("KV = [90.0, 90.0]", "KV = [90.0, 0.0]", "controller.KV must have 2 positive"),
        ("B = [19.0, 19.0]", "B = [19.0]", "controller.B must have 2 positive"),
    ],
)
def test_cli_check_bad_input(
    tmp_path: object, capsys: pytest.CaptureFixture[str], old: str, new: str, message: str
) -> None:
    path = tmp_path / "bad.toml"  # type: ignore[operator]
    path.write_text(rled.embedded_scenarios()["paper"].replace(old, new))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
