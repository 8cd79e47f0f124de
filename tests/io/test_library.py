"""The library of named robots: each embedded scenario loads, is certified, and converges."""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import rled
from rled.analysis.certify.check import check, reachable_parameters
from rled.cli import main


def test_pelican_scenario_is_the_cited_arm() -> None:
    sc = rled.load_scenario("pelican")
    robot = sc.plant.robot
    assert isinstance(robot, rled.PlanarTwoLink)
    ref = rled.PlanarTwoLink.pelican()
    for key in ("masses", "lengths", "com", "inertias"):
        np.testing.assert_array_equal(getattr(robot, key), getattr(ref, key))
    # the gravity load the motors carry: a + b of the closed form, held by K_m i
    a, b = robot.gravity_parameters
    assert a + b == pytest.approx((6.5225 * 0.0983 + 2.0458 * 0.26 + 2.0458 * 0.0229) * 9.81)
    assert (a + b) / sc.plant.drives.Km[0] < 1.5  # amperes to hold it, joint 1


def test_pelican_gains_are_certified_and_converge() -> None:
    sc = rled.load_scenario("pelican")
    rep = check(sc.plant, sc.controller, sc.initial_state, uncertainty=sc.uncertainty, radius=1.0)
    assert rep.all_hold
    m = rled.metrics(sc.simulate(), sc.controller.q_desired)
    assert m.converged and m.final_error.max() < 1e-6
    assert m.settling_time.max() < 5.0  # 2.6 s measured, against 17.8 s with the paper's gains


@pytest.mark.parametrize("name", ["paper", "paper-fast", "paper-urdf", "pelican", "ur5", "puma560"])
def test_every_embedded_scenario_prints_and_runs(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["scenario", name]) == 0
    printed = tomllib.loads(capsys.readouterr().out)
    embedded = tomllib.loads(rled.embedded_scenarios()[name])
    if "path" in embedded["robot"]:  # printed absolute, so that a copy runs anywhere
        path = Path(printed["robot"].pop("path"))
        assert path.is_absolute() and path.is_file()
        assert path.name == Path(embedded["robot"].pop("path")).name
    assert printed == embedded
    assert main(["run", name, "--no-figure", "--out", str(tmp_path)]) == 0
    assert "converged: yes" in capsys.readouterr().out


@pytest.fixture(scope="module")
def ur5() -> rled.Scenario:
    return rled.load_scenario("ur5")


def test_ur5_gains_are_certified_and_converge(ur5: rled.Scenario) -> None:
    assert ur5.plant.n == 6
    rep = check(ur5.plant, ur5.controller, ur5.initial_state, uncertainty=ur5.uncertainty)
    assert rep.all_hold
    m = rled.metrics(ur5.simulate(), ur5.controller.q_desired)
    assert m.converged and m.peak_voltage.max() < 180.0


def test_ur5_motors_carry_its_gravity(ur5: rled.Scenario, rng: np.random.Generator) -> None:
    """The scenario's claim: joint 2 holds its worst gravity torque with about 1 A."""
    worst = np.zeros(6)
    for q in rng.uniform(-np.pi, np.pi, size=(2000, 6)):
        worst = np.maximum(worst, np.abs(ur5.plant.robot.gravity(q)))
    amps = worst / ur5.plant.drives.Km
    assert amps.max() < 1.05 and amps[1] > 0.9  # 59.3 N m / 57.3 N m/A bound, sampled


def test_ur5_compiled_path_matches_the_reference(ur5: rled.Scenario) -> None:
    """Six joints on both paths (the generated model against Pinocchio itself is checked
    in tests/test_compiled.py)."""
    short = replace(ur5, duration=2.0)
    ours = short.simulate()
    theirs = replace(short, solver=replace(short.solver, solver="reference")).simulate()
    assert np.abs(ours.q - theirs.q).max() < 1e-7


def test_theta_bar_with_joints_gravity_does_not_load(ur5: rled.Scenario) -> None:
    """Joints 1, 5 and 6 carry no gravity, so Ψ = ΦΓΦᵀ is singular; θ̄ is still exact."""
    c, theta_star = ur5.controller, ur5.plant.theta_star
    psi = c.phi_desired @ np.diag(c.Gamma) @ c.phi_desired.T
    assert np.linalg.matrix_rank(psi) < 6
    theta_bar = reachable_parameters(c, theta_star)
    np.testing.assert_allclose(c.phi_desired @ theta_bar, c.phi_desired @ theta_star, atol=1e-9)


def test_ur5_bound_d_m_uses_weyl(ur5: rled.Scenario) -> None:
    """M(q) ⪰ 0, so λ_m(D) ≥ min N J N: a sound bound that beats the coarse n = 6 grid."""
    b = ur5.plant.robot.bounds(ur5.plant.drives.reflected_inertia)
    assert b.d_m == pytest.approx(float(ur5.plant.drives.reflected_inertia.min()))
    assert "Weyl" in b.method
    rng = np.random.default_rng(5)
    for q in rng.uniform(-np.pi, np.pi, size=(200, 6)):
        eig = np.linalg.eigvalsh(ur5.plant.inertia(q))
        assert b.d_m <= eig[0] and eig[-1] <= b.d_M


def test_ur5_bound_d_m_is_sound_and_refined(ur5: rled.Scenario) -> None:
    """The largest eigenvalue of D, maximised from the best of 500 random configurations,
    stays below d_M, and the branch and bound brings d_M within 10 % of it (the 8-point
    grid with its Lipschitz margin alone gave 20.14 kg m², 17 % above)."""
    from scipy.optimize import minimize

    b = ur5.plant.robot.bounds(ur5.plant.drives.reflected_inertia)

    def top(q: np.ndarray) -> float:
        return float(np.linalg.eigvalsh(ur5.plant.inertia(q))[-1])

    rng = np.random.default_rng(6)
    start = max(rng.uniform(-np.pi, np.pi, size=(500, 6)), key=top)
    peak = -minimize(lambda q: -top(q), start, method="Nelder-Mead").fun
    assert peak <= b.d_M < 1.1 * peak


def test_paper_urdf_scenario_gives_the_closed_form_trajectory(
    paper: rled.Scenario, paper_run: rled.Trajectory
) -> None:
    """The Reyes & Kelly arm as a URDF (Pinocchio) against its closed form: same run."""
    urdf = rled.load_scenario("paper-urdf")
    assert urdf.plant.robot.name != paper.plant.robot.name
    assert np.abs(urdf.simulate().q - paper_run.q).max() < 1e-6


#: The standard-DH PUMA 560 of Corke's Robotics Toolbox (Corke & Armstrong-Helouvry 1994),
#: typed again from the source, independently of puma560.urdf: d [m], a [m], alpha
#: [rad], m [kg], centre of mass r [m] and inertia (Ixx, Iyy, Izz) about it [kg m^2],
#: both in DH frame i.
PUMA_DH = (
    (0.672, 0.0, np.pi / 2, 0.0, (0.0, 0.0, 0.0), (0.0, 0.35, 0.0)),
    (0.0, 0.4318, 0.0, 17.4, (-0.3638, 0.006, 0.2275), (0.13, 0.524, 0.539)),
    (0.15005, 0.0203, -np.pi / 2, 4.8, (-0.0203, -0.0141, 0.070), (0.066, 0.086, 0.0125)),
    (0.4318, 0.0, np.pi / 2, 0.82, (0.0, 0.019, 0.0), (1.8e-3, 1.3e-3, 1.8e-3)),
    (0.0, 0.0, -np.pi / 2, 0.34, (0.0, 0.0, 0.0), (0.3e-3, 0.4e-3, 0.3e-3)),
    (0.0, 0.0, 0.0, 0.09, (0.0, 0.0, 0.032), (0.15e-3, 0.15e-3, 0.04e-3)),
)


def _dh_links(q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(R_i, centre of mass, z axis of joint i) in the base frame, from the DH table."""
    T = np.eye(4)
    out = []
    for qi, (d, a, alpha, _, r, _) in zip(q, PUMA_DH, strict=True):
        z = T[:3, 2].copy()
        c, s, ca, sa = np.cos(qi), np.sin(qi), np.cos(alpha), np.sin(alpha)
        T = T @ np.array(
            [[c, -s * ca, s * sa, a * c], [s, c * ca, -c * sa, a * s], [0, sa, ca, d], [0, 0, 0, 1]]
        )
        out.append((T[:3, :3].copy(), T[:3, :3] @ np.array(r) + T[:3, 3], z))
    return out


def test_puma560_urdf_is_the_cited_dh_model(rng: np.random.Generator) -> None:
    """Pinocchio's M(q) and g(q) of puma560.urdf equal those of the DH table itself:
    g = ∂U/∂q with U = Σ m_i g0 z_i, M = Σ m_i J_vᵀJ_v + J_ωᵀ R I Rᵀ J_ω (Jacobians of
    the centres of mass by central differences, J_ω from the joint axes)."""
    robot = rled.load_scenario("puma560").plant.robot
    masses = np.array([row[3] for row in PUMA_DH])
    for q in rng.uniform(-np.pi, np.pi, size=(5, 6)):
        h = 1e-6
        grad, jv = np.zeros(6), np.zeros((6, 6, 3))  # jv[i, k]: ∂ com_i / ∂q_k
        for k in range(6):
            e = np.zeros(6)
            e[k] = h
            up, down = _dh_links(q + e), _dh_links(q - e)
            pu = np.array([c for _, c, _ in up])
            pd = np.array([c for _, c, _ in down])
            grad[k] = 9.81 * masses @ (pu[:, 2] - pd[:, 2]) / (2 * h)
            jv[:, k] = (pu - pd) / (2 * h)
        links = _dh_links(q)
        M = np.zeros((6, 6))
        for i, (R, _, _) in enumerate(links):
            jw = np.zeros((3, 6))
            for k in range(i + 1):
                jw[:, k] = links[k][2]
            inertia = R @ np.diag(PUMA_DH[i][5]) @ R.T
            M += masses[i] * jv[i] @ jv[i].T + jw.T @ inertia @ jw
        np.testing.assert_allclose(robot.gravity(q), grad, atol=1e-6)
        np.testing.assert_allclose(robot.mass_matrix(q), M, atol=1e-7)


@pytest.fixture(scope="module")
def puma() -> rled.Scenario:
    return rled.load_scenario("puma560")


def test_puma560_motors_carry_its_gravity(puma: rled.Scenario, rng: np.random.Generator) -> None:
    """The scenario's claim: joint 2 holds its worst gravity torque (46.0 N m) with
    at most 0.75 A."""
    worst = np.zeros(6)
    for q in rng.uniform(-np.pi, np.pi, size=(2000, 6)):
        worst = np.maximum(worst, np.abs(puma.plant.robot.gravity(q)))
    amps = worst / puma.plant.drives.Km
    assert amps.max() < 0.75 and amps[1] > 0.7


def test_puma560_gains_are_certified_and_converge(puma: rled.Scenario) -> None:
    """Certified at the paper's radius 1 with the Frobenius forms of k_g, k_c, which the
    scenario asks for; the paper's forms leave (30) far from it."""
    assert puma.bound_norm == "frobenius" and puma.radius == 1.0
    kwargs = {"uncertainty": puma.uncertainty, "radius": 1.0}
    rep = check(puma.plant, puma.controller, puma.initial_state, bound_norm="frobenius", **kwargs)
    assert rep.all_hold and rep.radius > 1.0
    paper = check(puma.plant, puma.controller, puma.initial_state, **kwargs)
    assert paper.radius < 0.1 and not paper.all_hold
    m = rled.metrics(puma.simulate(), puma.controller.q_desired)
    assert m.converged and m.peak_voltage.max() < 180.0


@pytest.mark.parametrize("name", ["ur5", "puma560"])
def test_frobenius_bounds_hold_on_six_joints(
    name: str,
    rng: np.random.Generator,
    gravity_jacobian: Callable[[rled.Robot, np.ndarray], np.ndarray],
    request: pytest.FixtureRequest,
) -> None:
    """‖∂g/∂q‖₂ ≤ k_g and ‖C(q, y)s‖ ≤ k_c ‖y‖ ‖s‖ at random states (Pinocchio's g and C),
    with k_g, k_c in their Frobenius forms, each a fraction of the paper's forms (the
    module's scenario: its robot keeps the eigenvalue bounds, 20-30 s a six-joint arm)."""
    sc: rled.Scenario = request.getfixturevalue({"ur5": "ur5", "puma560": "puma"}[name])
    robot, rotors = sc.plant.robot, sc.plant.drives.reflected_inertia
    b, paper = robot.bounds(rotors, norm="frobenius"), robot.bounds(rotors)
    assert b.k_c < paper.k_c / 10 and b.k_g < paper.k_g / 2
    worst_g = worst_c = 0.0
    for q in rng.uniform(-np.pi, np.pi, size=(200, 6)):
        worst_g = max(worst_g, float(np.linalg.norm(gravity_jacobian(robot, q), 2)))
        y, s = rng.normal(size=(2, 6))
        ratio = np.linalg.norm(robot.coriolis_matrix(q, y) @ s) / (
            np.linalg.norm(y) * np.linalg.norm(s)
        )
        worst_c = max(worst_c, float(ratio))
    assert worst_g <= b.k_g and worst_c <= b.k_c
