"""The computed certificate (issue 31): its error loop is the closed loop, its enclosures
hold the exact matrices, and its verdicts are sound."""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import tomli_w
from scipy.integrate import solve_ivp

import rled
from rled.analysis.certify.computed import certify_scenario
from rled.analysis.certify.computed_record import ComputedCertificate
from rled.analysis.certify.emulation import emulation_time, sample_time_bound
from rled.analysis.certify.error_loop import ErrorLoop, error_states
from rled.analysis.certify.motor_box import motor_box, vertices
from rled.cli import main
from rled.io.scenario import scenario_toml

TIGHT = rled.SolverOptions(solver="reference", rtol=1e-10, atol=1e-12)


def corner_plant(paper: rled.Scenario, theta: np.ndarray) -> rled.Plant:
    """The plant at θ = (K_a, R, 1/L, K_e) per joint."""
    d = paper.plant.drives
    drives = replace(d, torque_constant=theta[0], resistance=theta[1],
                     inductance=1.0 / theta[2], back_emf_constant=theta[3])  # fmt: skip
    return replace(paper.plant, drives=drives)


def test_the_error_loop_is_the_closed_loop(paper: rled.Scenario, rng: np.random.Generator) -> None:
    """At random states of a plant off the nominal one, 𝓜(q, θ, q̇)x (the Coriolis term
    inside, as C(q, y) at y = q̇) equals the rate of the error coordinates computed from
    the plant's own eq. (1)-(2) and the regulator's own (8)-(9) (the reference path's
    right-hand side)."""
    c, n = paper.controller, paper.plant.n
    loop = ErrorLoop(paper.plant, c)
    theta_box, _ = motor_box(paper.plant, paper.uncertainty)
    corners = vertices(paper.plant, theta_box, True)
    corner = 0.5 * (corners.lo[5] + corners.hi[5])
    plant = corner_plant(paper, corner)
    phi = paper.plant.regressor(c.q_desired)
    gd = plant.robot.gravity(c.q_desired)
    i_star = gd / plant.drives.Km
    for _ in range(10):
        i, q, dq = rng.normal(0, 3, n), rng.uniform(-2, 2, n), rng.normal(0, 1, n)
        xc = rng.normal(0, 1, c.n_states)
        u = c.voltage(0.0, xc, q, dq)
        rate = plant.dynamics(np.concatenate([i, q, dq]), u)
        dxc = c.derivative(0.0, xc, q, dq)
        theirs = np.concatenate([rate, dxc[:n], phi @ dxc[n:]])
        w = phi @ xc[n:]
        x = np.concatenate([i - i_star, q - c.q_desired, dq, xc[:n],
                            w - plant.drives.resistance * i_star])  # fmt: skip
        ours = loop.matrix(q, corner, dq) @ x
        np.testing.assert_allclose(ours, theirs, rtol=1e-9, atol=1e-9 * np.abs(theirs).max())


def test_the_enclosures_hold_the_exact_matrices(
    paper: rled.Scenario, rng: np.random.Generator
) -> None:
    """Over random boxes of q and θ, at a velocity y, [𝓜] holds 𝓜(q, θ, y) at points of
    the box; the secant G(q) (Gauss-Legendre here) lies in the interval gradient over the
    hull with q_d."""
    loop = ErrorLoop(paper.plant, paper.controller)
    theta_box, _ = motor_box(paper.plant, paper.uncertainty)
    for _ in range(10):
        lo = rng.uniform(-2, 2, 2)
        hi = lo + rng.uniform(0, 0.5, 2)
        y = rng.normal(0, 2, 2)
        box = loop.enclosure(lo[None], hi[None], theta_box[None], y[None])
        for _ in range(20):
            q = lo + rng.uniform(size=2) * (hi - lo)
            theta = theta_box.lo + rng.uniform(size=theta_box.lo.shape) * (
                theta_box.hi - theta_box.lo
            )
            exact = loop.matrix(q, theta, y)
            assert np.all((box.lo[0] <= exact) & (exact <= box.hi[0]))


def near(paper: rled.Scenario, step: float, motors: float, **gains: float) -> rled.Scenario:
    """The Section 4 arm with the gains of a plain search without certificate (the
    ``paper-fast`` scenario: inputs of these tests, not results), ``gains`` changed,
    starting ``step`` rad short of q_d, the motor box ±``motors``."""
    c = replace(rled.load_scenario("paper-fast").controller, **gains)
    x0 = paper.initial_state.copy()
    x0[2:4] = c.q_desired - step
    return replace(paper, controller=c, initial_state=x0,
                   uncertainty=rled.Uncertainty(motors=motors))  # fmt: skip


@pytest.fixture(scope="module")
def proved(paper: rled.Scenario) -> tuple[rled.Scenario, object]:
    sc = near(paper, 0.01, 0.0)
    return sc, certify_scenario(sc, umax=160.0, max_cells=400)


def test_what_it_proves_holds_along_the_run(proved: tuple[rled.Scenario, object]) -> None:
    """Where it holds, the simulated run (the reference path, tight) obeys every claim:
    V(t) ≤ c e^{−2αt}, q inside the set's q-box, |u| within the voltage bound, and the
    2 % settling time within the settling bound."""
    sc, cert = proved
    assert isinstance(cert, ComputedCertificate)
    assert cert.holds and cert.failure == "" and cert.within_limits
    run = rled.simulate(sc.plant, sc.controller, sc.initial_state, duration=3.0,
                        output_interval=1e-3, solver=TIGHT)  # fmt: skip
    z = error_states(sc.plant, sc.controller, run) / cert.scale
    v = np.einsum("ti,ij,tj->t", z, cert.P, z)
    assert v[0] <= cert.level * (1 + 1e-9)
    assert np.all(v <= cert.level * np.exp(-2 * cert.alpha * run.t) * (1 + 1e-6) + 1e-12)
    assert np.all((run.q >= cert.q_range[:, 0]) & (run.q <= cert.q_range[:, 1]))
    assert np.all(np.abs(run.voltage) <= cert.voltage_bound)
    m = rled.metrics(run, sc.controller.q_desired)
    assert np.all(m.settling_time <= cert.settling_bound)


def test_a_gain_set_unstable_on_a_corner_is_not_certified(paper: rled.Scenario) -> None:
    """Negative control: ε = 30 leaves the nominal loop stable but not every corner of the
    ±10 % box; the corner's instability is shown here from a finite-difference Jacobian
    of the plant's and the regulator's own equations, and the certificate fails."""
    sc = near(paper, 0.01, 0.1, epsilon=30.0)
    c, n = sc.controller, sc.plant.n
    box, _ = motor_box(sc.plant, sc.uncertainty)
    worst = -np.inf
    corners = vertices(sc.plant, box, True)
    for corner in 0.5 * (corners.lo + corners.hi):
        plant = corner_plant(sc, corner)
        i_star = plant.robot.gravity(c.q_desired) / plant.drives.Km
        theta = np.linalg.lstsq(plant.regressor(c.q_desired), plant.drives.resistance * i_star,
                                rcond=None)[0]  # fmt: skip
        y0 = np.concatenate([i_star, c.q_desired, np.zeros(n), np.zeros(n), theta])

        def f(y: np.ndarray, plant: rled.Plant = plant) -> np.ndarray:
            xp, xc = y[: 3 * n], y[3 * n :]
            u = c.voltage(0.0, xc, xp[n : 2 * n], xp[2 * n :])
            return np.concatenate([plant.dynamics(xp, u),
                                   c.derivative(0.0, xc, xp[n : 2 * n], xp[2 * n :])])  # fmt: skip

        h = 1e-7
        jac = np.column_stack([(f(y0 + h * e) - f(y0 - h * e)) / (2 * h) for e in np.eye(y0.size)])
        # the m − n directions of θ̂ that Φ(q_d) does not see are neutral (zero eigenvalues)
        eig = np.linalg.eigvals(jac)
        worst = max(worst, float(eig.real[np.abs(eig) > 1e-6].max()))
    assert worst > 0.05
    cert = certify_scenario(sc, umax=160.0, max_cells=200)
    assert not cert.holds and cert.failure


def test_the_cli_reports_the_computed_certificate(
    proved: tuple[rled.Scenario, object], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sc, _ = proved
    path = tmp_path / "near.toml"
    text = scenario_toml(sc, title="near q_d", controller=sc.controller,
                         uncertainty={"motors": 0.0, "robot": 0.0})  # fmt: skip
    doc = tomllib.loads(text)
    doc["simulation"]["initial"]["q"] = sc.initial_state[2:4].tolist()
    path.write_text(tomli_w.dumps(doc))
    assert main(["check", str(path), "--certificate", "computed", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["certificate"] == "computed" and report["certified"] is True
    # the command reports the certificate the library computes for the same file
    cert = certify_scenario(rled.load_scenario(path))
    assert report["settling_bound"] == pytest.approx(cert.settling_bound, rel=1e-9)
    np.testing.assert_allclose(report["P"], cert.P, rtol=1e-9)
    assert main(["check", "--certificate", "computed", "--max-epsilon"]) == 2
    assert "--max-epsilon is the paper's certificate" in capsys.readouterr().err


@pytest.mark.parametrize(("gamma", "lipschitz"), [(3.0, 1.0), (2.0, 2.0), (1.0, 3.0), (2.0, 0.0)])
def test_the_emulation_time_is_the_clock_of_its_proof(gamma: float, lipschitz: float) -> None:
    """T(γ, L) against its definition: the time φ̇ = −2Lφ − γ(φ² + 1) takes from +∞ to
    0, ∫₀^∞ dφ / (2Lφ + γ(φ² + 1)) by SciPy's quadrature."""
    from scipy.integrate import quad

    want, _ = quad(lambda f: 1.0 / (2 * lipschitz * f + gamma * (f * f + 1)), 0.0, np.inf,
                   epsabs=0.0, epsrel=1e-12)  # fmt: skip
    assert emulation_time(gamma, lipschitz) == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize(("a", "b", "k"), [(0.0, 1.0, 2.0), (-1.0, 1.0, 3.0), (0.5, 2.0, 1.0)])
def test_the_emulation_bound_is_below_the_exact_limit(a: float, b: float, k: float) -> None:
    """ẋ = ax + bû with û = −k x(t_k) held: with V = x², V̇ = −2αV + 2bxe (α = bk − a),
    and ė = −u̇ = k(a − bk)x + kbe, so β = |b|, h = |k|α, ℓ = |kb|.  T* is below the exact
    limit of the sampled loop, where x_{k+1} = (e^{aT} − (kb/a)(e^{aT} − 1)) x_k (a = 0:
    1 − kbT) reaches −1."""
    from scipy.optimize import brentq

    alpha = b * k - a
    star = sample_time_bound(alpha, abs(b), abs(k) * alpha, abs(k * b))

    def pole(t: float) -> float:
        grow = math.expm1(a * t) / a if a else t  # ∫₀ᵗ e^{as} ds
        return math.exp(a * t) - k * b * grow + 1.0  # 0 where the pole is −1

    exact = brentq(pole, 1e-9, 50.0)
    assert 0 < star < exact


def test_the_sampled_bounds_hold_along_the_run(proved: tuple[rled.Scenario, object]) -> None:
    """The certificate's (β, h) on a run of its set (the reference path, tight): the
    law's voltage rate, differenced on 0.1 ms samples, stays within h√V, and a voltage
    error e in the current rows of eq. (1) moves V by at most 2β√V|e|; T* follows."""
    sc, cert = proved
    assert isinstance(cert, ComputedCertificate)
    beta, h, ell = cert.sampling
    assert ell == 0.0  # Proposition 1's voltage does not read the current
    # T* is Carnevale, Teel & Nesic's T(γ, L) at γ = βh/α, L = ℓ: the time φ' = −2Lφ −
    # γ(φ² + 1) takes from +∞ to 0, here by quadrature of its definition
    from scipy.integrate import quad

    gamma = beta * h / cert.alpha
    want, _ = quad(lambda f: 1.0 / (2 * ell * f + gamma * (f * f + 1)), 0.0, np.inf,
                   epsabs=0.0, epsrel=1e-12)  # fmt: skip
    assert cert.sample_time_bound == pytest.approx(want, rel=1e-9)
    run = rled.simulate(sc.plant, sc.controller, sc.initial_state, duration=1.0,
                        output_interval=1e-4, solver=TIGHT)  # fmt: skip
    z = error_states(sc.plant, sc.controller, run) / cert.scale
    v = np.einsum("ti,ij,tj->t", z, cert.P, z)
    rate = np.linalg.norm(np.gradient(run.voltage, run.t, axis=0), axis=1)
    assert np.all(rate[1:-1] <= h * np.sqrt(v[1:-1]))
    n, inv_l = sc.plant.n, 1.0 / sc.plant.drives.inductance
    e = np.random.default_rng(1).normal(size=(run.t.size, n))
    push = np.zeros_like(z)
    push[:, :n] = e * inv_l / cert.scale[:n]  # S⁻¹Be: e_j / (L_j s_j) in the current rows
    moved = 2 * np.abs(np.einsum("ti,ij,tj->t", z, cert.P, push))
    assert np.all(moved <= 2 * beta * np.sqrt(v) * np.linalg.norm(e, axis=1) * (1 + 1e-9))


def test_a_current_limit_below_the_holding_current_is_not_certified(
    paper: rled.Scenario, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The audit's first scope case (issue 46): paper-fast 0.01 rad short of q_d, ±10 %
    box, ``motors.current_limit = [3.4, 1.0]``.  Holding q_d takes g₁(q_d) = 28.9 N m
    (Pinocchio's gravity of the same arm's URDF, a library nobody here wrote); at the
    box's weakest motor (K_a −10 %) 3.4 A gives 0.9 K_a N × 3.4 A = 26.3 N m.  So the
    limiter acts at the target on that plant, and no certificate may ignore it (it said
    "certified, 0.908 s" before)."""
    pin = pytest.importorskip("pinocchio")
    urdf = Path(rled.__file__).parent / "scenarios" / "reyes_kelly_2001.urdf"
    model = pin.buildModelFromUrdf(str(urdf))
    c = rled.load_scenario("paper-fast").controller
    hold = pin.computeGeneralizedGravity(model, model.createData(), c.q_desired)
    d = paper.plant.drives
    assert 0.9 * d.torque_constant[0] * d.gear_ratio[0] * 3.4 < hold[0]
    sc = near(paper, 0.01, 0.1)
    sc = replace(sc, plant=replace(sc.plant, current_limit=np.array([3.4, 1.0])))
    cert = certify_scenario(sc)
    assert not cert.certified and not cert.holds
    assert "joint 1" in cert.failure and "motors.current_limit = 3.4 A" in cert.failure
    # the command line says so too, exit 1, in strict JSON (null where nothing was proved)
    doc = tomllib.loads(scenario_toml(sc, title="near q_d", controller=sc.controller))
    doc["simulation"]["initial"]["q"] = sc.initial_state[2:4].tolist()
    doc["motors"]["current_limit"] = [3.4, 1.0]
    path = tmp_path / "limited.toml"
    path.write_text(tomli_w.dumps(doc))
    assert main(["check", str(path), "--certificate", "computed", "--json"]) == 1
    out, err = capsys.readouterr()

    def strict(word: str) -> None:
        raise AssertionError(f"{word} is not JSON")

    report = json.loads(out, parse_constant=strict)
    assert report["certified"] is False and report["voltage_bound"] == [None, None]
    assert "joint 1 needs up to 3.734 A" in report["failure"]
    assert "computing the certificate" in err


@pytest.fixture(scope="module")
def clipped(paper: rled.Scenario) -> tuple[rled.Scenario, ComputedCertificate]:
    """The audit's second scope case on the nominal plant: joint 2's supply 1.2 V."""
    sc = near(paper, 0.01, 0.0)
    sc = replace(sc, plant=replace(sc.plant, voltage_limit=np.array([160.0, 1.2])))
    return sc, certify_scenario(sc)


def test_each_joint_is_held_to_its_own_supply(
    clipped: tuple[rled.Scenario, ComputedCertificate],
) -> None:
    """``motors.voltage_limit = [160, 1.2]`` (issue 46): joint 2's voltage on the set is
    held against its own 1.2 V, not the largest joint's 160 V, and the certificate
    refuses.  Why it must: from the point of {V = c} where the law asks joint 2 the most
    (z* = √c P⁻¹a / (aᵀP⁻¹a)^½ for its voltage row a), the loop with the 1.2 V limiter
    (the reference path, tight) leaves the set: V climbs above c, so no claim made on
    the set would hold for the limited loop."""
    sc, cert = clipped
    np.testing.assert_array_equal(cert.supply, [160.0, 1.2])
    assert cert.holds and not cert.certified and cert.voltage_bound[1] > 1.2
    assert [line for line in cert.scope if "joint 2" in line and "1.2 V" in line]
    assert not [line for line in cert.scope if "joint 1" in line]
    c, n, plant = sc.controller, sc.plant.n, sc.plant
    row = ErrorLoop(plant, c).voltage_rows()[1] * cert.scale
    pa = np.linalg.solve(cert.P, row)
    z = np.sqrt(cert.level) * pa / np.sqrt(row @ pa)
    x = z * cert.scale  # (ĩ, q̃, q̇, ϑ, w̃) of the nominal plant
    i_star = plant.robot.gravity(c.q_desired) / plant.drives.Km
    theta = np.linalg.lstsq(
        plant.regressor(c.q_desired), x[4 * n :] + plant.drives.resistance * i_star, rcond=None
    )[0]
    y0 = np.concatenate(
        [x[:n] + i_star, x[n : 2 * n] + c.q_desired, x[2 * n : 3 * n], x[3 * n : 4 * n], theta]
    )

    def f(t: float, y: np.ndarray) -> np.ndarray:
        xp, xc = y[: 3 * n], y[3 * n :]
        q, dq = xp[n : 2 * n], xp[2 * n :]
        u = c.voltage(t, xc, q, dq)  # the plant's dynamics clip it to its voltage_limit
        return np.concatenate([plant.dynamics(xp, u), c.derivative(t, xc, q, dq)])

    sol = solve_ivp(
        f, (0.0, 0.5), y0, method="Radau", rtol=1e-9, atol=1e-11, t_eval=np.linspace(0.0, 0.5, 2001)
    )
    y = sol.y.T
    w = y[:, 3 * n + n :] @ plant.regressor(c.q_desired).T
    zt = (
        np.hstack(
            [
                y[:, :n] - i_star,
                y[:, n : 2 * n] - c.q_desired,
                y[:, 2 * n : 4 * n],
                w - plant.drives.resistance * i_star,
            ]
        )
        / cert.scale
    )
    v = np.einsum("ti,ij,tj->t", zt, cert.P, zt)
    assert v[0] == pytest.approx(cert.level, rel=1e-6)
    assert v.max() > 1.05 * cert.level


def test_a_lower_umax_or_a_lower_limit_wins_per_joint(
    clipped: tuple[rled.Scenario, ComputedCertificate],
) -> None:
    """The supply of each joint is the lower of ``umax`` and ``motors.voltage_limit``: a
    given ``umax`` never lifts a joint above its drive's limit."""
    from rled.analysis.certify.computed_record import limits_of

    sc, _ = clipped
    np.testing.assert_array_equal(limits_of(sc.plant, 100.0, None).supply, [100.0, 1.2])
    np.testing.assert_array_equal(limits_of(sc.plant, 0.5, None).supply, [0.5, 0.5])
    np.testing.assert_array_equal(limits_of(sc.plant, None, None).supply, [160.0, 1.2])


def test_a_sampled_scenario_is_not_certified_by_the_continuous_proof(
    proved: tuple[rled.Scenario, ComputedCertificate],
) -> None:
    """The scenario that certifies in continuous time, sampled at 1 ms (what ``rled
    export`` writes): the certificate of its continuous loop is computed (it crashed on
    the sampled run's states before) and still holds, but the sampled loop is not
    certified: T* is far below 1 ms, and T* is not about the Tustin recursion anyway."""
    sc, continuous = proved
    cert = certify_scenario(replace(sc, sample_time=1e-3), umax=160.0, max_cells=400)
    assert continuous.certified and cert.holds and not cert.certified
    assert cert.sample_time_bound < 1e-3
    assert len(cert.scope) == 1 and "T = 0.001 s" in cert.scope[0]
