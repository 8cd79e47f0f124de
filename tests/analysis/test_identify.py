"""Identification of eq. (1) from logs (issue 15): on data no one typed, simulated from a
known plant that differs from the scenario's, with a current sensor's noise and an
encoder's quantization; coverage of the intervals measured over seeds."""

from __future__ import annotations

import json
import math
import re
from dataclasses import replace
from functools import partial
from pathlib import Path

import numpy as np
import pytest

import rled
from rled.analysis.identify import motor
from rled.analysis.identify.excitation import experiment
from rled.analysis.identify.log import Log
from rled.analysis.identify.motor import identify_motors
from rled.analysis.identify.position_error import simex
from rled.cli import main
from rled.control.playback import Playback

DATA = Path(__file__).parent.parent / "data"
#: A current sensor's noise [A] and a 17-bit motor-side encoder (gear ratio 15).
NOISE, COUNTS, GEAR = 0.01, 2**17, 15.0
#: The robot's true motors: the scenario's nominal ones, off by a few per cent.
TRUE = {"resistance": [1.07, 0.95], "inductance": [0.88, 1.1], "torque_constant": [1.04, 0.97]}


@pytest.fixture(scope="module")
def record(paper: rled.Scenario) -> tuple[rled.Scenario, rled.Trajectory]:
    """The true plant under a 10 s experiment designed on the nominal scenario."""
    ex = experiment(paper, duration=10.0, amplitude=20.0)
    d = paper.plant.drives
    ke = d.back_emf_constant * np.array(TRUE["torque_constant"])  # K_e = K_a still
    drives = replace(d, **{k: getattr(d, k) * np.array(f) for k, f in TRUE.items()},
                     back_emf_constant=ke)  # fmt: skip
    true = replace(paper, plant=replace(paper.plant, drives=drives))
    law = Playback(voltages=ex.voltages, sample_time=ex.sample_time)
    traj = rled.simulate(true.plant, law, true.initial_state, duration=10.0 - ex.sample_time,
                         output_interval=ex.sample_time, solver=true.solver)  # fmt: skip
    return true, traj


def measured(
    traj: rled.Trajectory, seed: int, counts: int = COUNTS, rows: int | None = None
) -> Log:
    """What the robot's sensors log: quantized q, noisy i, the applied u."""
    rng = np.random.default_rng(seed)
    step = 2 * np.pi / (counts * GEAR)
    k = slice(0, rows)
    return Log(t=traj.t[k], q=np.round(traj.q[k] / step) * step, u=traj.voltage[k],
               i=traj.current[k] + rng.normal(0.0, NOISE, traj.current[k].shape), dq=None,
               source="simulated")  # fmt: skip


def truth(true: rled.Scenario) -> np.ndarray:
    d = true.plant.drives
    return np.array([d.inductance, d.resistance, d.Kb]).T  # (n, 3): L, R, K_b


def test_intervals_cover_the_true_motors_at_their_confidence(
    record: tuple[rled.Scenario, rled.Trajectory],
) -> None:
    """100 seeds of sensor noise: the 99 % simultaneous box holds all six true values in
    at least 95 of them (binomial: 95 or fewer of 100 at p ≥ 0.99 has probability 6e-4)."""
    true, traj = record
    exact = truth(true)
    covered = 0
    for seed in range(100):
        fit = identify_motors(measured(traj, seed), confidence=0.99)
        covered += all(
            np.all((f.lo <= exact[j]) & (exact[j] <= f.hi)) for j, f in enumerate(fit.joints)
        )
    assert covered >= 95


def test_intervals_shrink_with_longer_experiments(
    record: tuple[rled.Scenario, rled.Trajectory],
) -> None:
    """A quarter of the record gives intervals about twice as wide (1/√N)."""
    _, traj = record
    short = identify_motors(measured(traj, 1, rows=2500))
    full = identify_motors(measured(traj, 1))
    for a, b in zip(short.joints, full.joints, strict=True):
        ratio = (b.hi - b.lo) / (a.hi - a.lo)
        assert np.all((ratio > 0.3) & (ratio < 0.7)), ratio


def test_a_coarse_encoder_is_flagged(record: tuple[rled.Scenario, rled.Trajectory]) -> None:
    """A 4096-count encoder: quantization, an input error, dominates the residual (its
    share, computed from the encoder step alone, near 1), which is when the estimate is
    biased; rled identify warns then."""
    _, traj = record
    coarse = identify_motors(measured(traj, 0, counts=4096))
    fine = identify_motors(measured(traj, 0))
    assert all(f.position_noise_share > 0.5 for f in coarse.joints)
    assert all(f.position_noise_share < 0.05 for f in fine.joints)


def write_log(path: Path, log: Log) -> Path:
    n = log.n
    cols = ["t", *(f"q{j + 1}" for j in range(n)), *(f"u{j + 1}" for j in range(n)),
            *(f"i{j + 1}" for j in range(n))]  # fmt: skip
    assert log.i is not None
    data = np.column_stack([log.t, log.q, log.u, log.i])
    np.savetxt(path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.12g")
    return path


def test_cli_writes_a_scenario_that_check_and_tune_accept(
    tmp_path: Path, record: tuple[rled.Scenario, rled.Trajectory],
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    true, traj = record
    log = write_log(tmp_path / "log.csv", measured(traj, 7))
    out = tmp_path / "identified.toml"
    assert main(["identify", str(log), "--out", str(out)]) == 0
    sc = rled.load_scenario(out)
    exact = truth(true)
    for kind, k in (("inductance", 0), ("resistance", 1)):
        iv = sc.uncertainty.interval(kind, getattr(sc.plant.drives, kind))
        assert np.all((iv.lo <= exact[:, k]) & (exact[:, k] <= iv.hi)), kind
    ka = sc.uncertainty.interval("torque_constant", sc.plant.drives.torque_constant)
    true_ka = true.plant.drives.torque_constant
    assert np.all((ka.lo <= true_ka) & (true_ka <= ka.hi))
    report = json.loads((tmp_path / "identified-report.json").read_text())
    assert report["confidence"] == 0.99 and len(report["joints"]) == 2
    assert (tmp_path / "identified-fit.png").stat().st_size > 10_000
    capsys.readouterr()
    code = main(["check", str(out), "--json"])  # exit 0 exactly when every condition holds
    assert code == (0 if json.loads(capsys.readouterr().out)["all_hold"] else 1)
    tuned = tmp_path / "tuned.toml"
    assert main(["tune", str(out), "--generations", "3", "--out", str(tuned)]) == 0
    assert rled.load_scenario(tuned).uncertainty == sc.uncertainty  # tuned on that box
    capsys.readouterr()


def test_three_link_urdf(tmp_path: Path, three: rled.Scenario) -> None:
    """The same on a three-joint URDF arm (its own scenario), one seed."""
    sc = three
    ex = experiment(sc, duration=6.0, amplitude=15.0, max_excursion=3.0)
    log = measured(ex.predicted, 3)
    fit = identify_motors(log)
    exact = truth(sc)
    for j, f in enumerate(fit.joints):
        assert np.all((f.lo <= exact[j]) & (exact[j] <= f.hi)), j
    # the arm side through Pinocchio's regressor: π inside, the structural zeros named
    from rled.analysis.identify.arm import identify_arm

    arm = identify_arm(log, sc.plant, fit)
    pi = sc.plant.robot.gravity_parameters
    assert np.all((arm.lo <= pi) & (pi <= arm.hi))
    assert "rotor_inertia[1]" in arm.unidentified and arm.rank < arm.columns


def lines(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    return path


GOOD_HEAD = "t,q1,q2,u1,u2,i1,i2\n"


def good_rows(k: int, t0: float = 0.0) -> str:
    return "".join(
        f"{t0 + 0.001 * r:.3f},{0.01 * r},{0.02 * r},1,{r % 3},0.1,0.2\n" for r in range(k)
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("t,q1,u1\n0,0,0\n0.001,0,0\n", r"the log has 1 joints; the scenario 'paper' has 2"),
        ("t,q1,q2,u1\n0,0,0,0\n", r"missing column\(s\) u2"),
        (GOOD_HEAD + "0,0,0,0,0,0\n", r"line 2 has 6 values; expected 7"),
        (GOOD_HEAD + "0,0,0,0,0,0,nan\n", r"line 2, column i2: expected a finite number"),
        (GOOD_HEAD + "0,0,0,0,0,0,x\n", r"line 2, column i2: expected a number; got 'x'"),
        (GOOD_HEAD + "0,0,0,0,0,0,1_0\n", r"line 2, column i2: expected a number; got '1_0'"),
        (GOOD_HEAD + "0,0,0,0,0,0,0x1\n", r"line 2, column i2: expected a number; got '0x1'"),
        ("t,q1,q2,u1,u2,i1,i1\n" + good_rows(5), r"column\(s\) i1 appear more than once"),
        (GOOD_HEAD + "0,0,0,0,0,0," + "1" * 200_000 + "\n", r"not a CSV log \(field larger"),
        (GOOD_HEAD + "0,0,0,0,0,0,\x00\n", r"column i2: expected a number; got '\\x00'"),
        (GOOD_HEAD + good_rows(5) + "0.003,0,0,0,0,0,0\n", r"line 7: time does not increase"),
        (GOOD_HEAD + good_rows(5) + good_rows(5, 0.01), r"line 7: the time step is 0.006 s"),
        (GOOD_HEAD + good_rows(20), r"20 samples are too few for 4 parameters per joint"),
        ("t,q1,q2,u1,u2\n" + "".join(f"{0.001 * r:.3f},0,0,1,1\n" for r in range(200)),
         r"the motor side needs the currents i1..i2; the log has none"),
        (GOOD_HEAD + "".join(f"{0.001 * r:.3f},0,0,1,1,0.5,0.5\n" for r in range(200)),
         r"joint 1 has no voltage change: the data do not excite it \(a robot at rest\?\)"),
        ("t,q1,q2,dq1,dq2,u1,u2,i1,i2\n" + "".join(
            f"{0.001 * r:.3f},{0.01 * r},0,0,0,1,{r % 3},0.1,0.2\n" for r in range(200)),
         r"dq1 is 0 in every row while q1 moves by 1.99 rad"),  # issue 48: accepted
    ],
)  # fmt: skip
def test_bad_logs_are_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, message: str
) -> None:
    path = lines(tmp_path, text)
    assert main(["identify", str(path), "--out", str(tmp_path / "x.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(message, err[0]), err
    assert not (tmp_path / "x.toml").exists()


def test_a_log_that_is_not_utf8_text_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "latin1.csv"
    path.write_bytes((GOOD_HEAD + good_rows(5)).encode() + "0,0,0,0,0,0,é\n".encode("latin-1"))
    assert main(["identify", str(path), "--out", str(tmp_path / "x.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is not UTF-8 text" in err[0], err


def test_a_byte_order_mark_and_blank_lines_are_read(tmp_path: Path) -> None:
    """What a spreadsheet writes: a UTF-8 BOM before the header, a blank line at the end;
    the rows read are the rows written."""
    from rled.io.logs import read_log

    path = tmp_path / "bom.csv"
    path.write_bytes(b"\xef\xbb\xbf" + (GOOD_HEAD + good_rows(50) + "\n\n").encode())
    log = read_log(path)
    assert log.t.size == 50 and log.q[-1].tolist() == [0.49, 0.98]


def test_experiment_cli_writes_a_table_within_limits(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "e"
    assert main(["experiment", "--duration", "2", "--amplitude", "10", "--out", str(out)]) == 0
    table = np.genfromtxt(out / "experiment.csv", delimiter=",", names=True)
    assert table.size == 2000 and np.abs(table["u1"]).max() == pytest.approx(10.0)
    summary = json.loads((out / "experiment.json").read_text())
    assert max(summary["excursion"]) <= 1.0
    # a limit the prediction breaks: no table, exit 1
    out2 = tmp_path / "e2"
    args = ["experiment", "--duration", "2", "--amplitude", "20", "--max-excursion", "0.01"]
    assert main([*args, "--out", str(out2)]) == 1
    assert "breaks a limit" in capsys.readouterr().err
    assert not (out2 / "experiment.csv").exists()


@pytest.mark.parametrize("which", ["planar2", "urdf2", "urdf3"])
def test_inertial_regressors_give_m_and_c(which: str, rng: np.random.Generator) -> None:
    """Y_d(q, q̇, q̈) φ_d = M(q) q̈ + C(q, q̇) q̇, against each robot's own M and C."""
    from rled.model.robots.urdf import URDFRobot

    robot = {
        "planar2": lambda: rled.PlanarTwoLink.reyes_kelly_2001(),
        "urdf2": lambda: URDFRobot(path=Path(rled.__file__).parent / "scenarios"
                                   / "reyes_kelly_2001.urdf"),
        "urdf3": lambda: URDFRobot(path=DATA / "three_link.urdf"),
    }[which]()  # fmt: skip
    for _ in range(10):
        q, dq, ddq = rng.normal(size=(3, robot.n))
        want = robot.mass_matrix(q) @ ddq + robot.coriolis_matrix(q, dq) @ dq
        got = robot.inertial_regressor(q, dq, ddq) @ robot.inertial_parameters
        np.testing.assert_allclose(got, want, atol=1e-12 * max(1.0, np.abs(want).max()))


def test_arm_side_gravity_parameters_and_what_is_not_identified(
    record: tuple[rled.Scenario, rled.Trajectory],
) -> None:
    """π of the true arm lies in its 99 % box for every one of 20 noise seeds; the rotor
    inertia of joint 1 is reported as not separated (its column, N² q̈₁, is a multiple
    of the first inertial column, q̈₁), and what is identified in its place is the
    combination θ1 + N²J₁ (planar2's φ), whatever the rounding of the installed LAPACK."""
    from rled.analysis.identify.arm import identify_arm

    true, traj = record
    pi = true.plant.robot.gravity_parameters
    drives = true.plant.drives
    gear2 = drives.gear_ratio[0] ** 2
    group = f"inertial[1] + {gear2:g}*rotor_inertia[1]"
    combined = true.plant.robot.inertial_parameters[0] + gear2 * drives.rotor_inertia[0]
    for seed in range(20):
        log = measured(traj, seed)
        arm = identify_arm(log, true.plant, identify_motors(log))
        assert np.all((arm.lo <= pi) & (pi <= arm.hi)), (seed, arm.lo, arm.hi)
        assert arm.unidentified == ("rotor_inertia[1]",) and arm.rank == arm.columns - 1
        assert arm.groups == (group,)
        assert arm.covariance == "hac"  # the filter's mismatch: residuals not white
        estimate, std = arm.others[group]
        assert abs(estimate - combined) < 3.0 * std, (seed, estimate, std)
    # θ* of (7) from the intervals encloses the true plant's θ*
    assert np.all((arm.theta_lo <= true.plant.theta_star) & (true.plant.theta_star <= arm.theta_hi))


def test_the_position_error_is_found_only_where_the_log_has_it() -> None:
    """σ_q from the third differences: an encoder's step/√12, white noise's σ, and about
    nothing for a smooth signal (identify then no longer blames quantization that is not
    there: it warned of 168 % and 803 % on unquantized logs)."""
    from rled.analysis.identify.position_error import position_noise

    t = np.linspace(0.0, 8.0, 8001)
    q = 0.3 * np.sin(2.0 * t) + 0.1 * t
    step = 2 * np.pi / (4096 * GEAR)
    assert position_noise(np.round(q / step) * step) == pytest.approx(step / np.sqrt(12), rel=0.2)
    noisy = q + np.random.default_rng(3).normal(0.0, 2e-5, q.shape)
    assert position_noise(noisy) == pytest.approx(2e-5, rel=0.05)
    assert position_noise(q) < 1e-8
    slow = 1e-3 * np.sin(0.2 * t)  # about 2 encoder steps over 8 s: Δ³q is mostly zero
    assert position_noise(np.round(slow / step) * step) == pytest.approx(step / np.sqrt(12))


def test_identify_never_writes_over_its_log_or_into_a_missing_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--out the log itself, or a scenario whose report would be the log, is refused
    before anything is read; so is a folder that does not exist (not 'permission
    denied')."""
    log = lines(tmp_path, GOOD_HEAD + good_rows(300))
    before = log.read_bytes()
    report = log.rename(tmp_path / "x-report.json")  # x.toml's report would be this file
    for out, message in (
        (report, "would overwrite the log it reads"),
        (tmp_path / "x.toml", "would overwrite the log it reads"),
        (tmp_path / "nowhere" / "x.toml", "the folder .*nowhere does not exist"),
    ):
        assert main(["identify", str(report), "--out", str(out)]) == 2
        assert re.search(message, capsys.readouterr().err.strip().splitlines()[-1]), out
    assert report.read_bytes() == before


@pytest.fixture(scope="module")
def closed_loop(record: tuple[rled.Scenario, rled.Trajectory]) -> rled.Trajectory:
    """The same true plant under Proposition 1, 8 s logged at 1 kHz: the log users have
    first; u changes continuously between the samples (the identification issue)."""
    true, _ = record
    return rled.simulate(true.plant, true.controller, true.initial_state, duration=8.0,
                         output_interval=1e-3, solver=true.solver)  # fmt: skip


def test_a_closed_loop_log_at_1_khz_gets_a_box_that_holds_the_motors(
    record: tuple[rled.Scenario, rled.Trajectory], closed_loop: rled.Trajectory
) -> None:
    """With u taken held (the old fit) R of joint 2 came out 41 % high and outside its
    interval; the held model now fits worse than the smooth ones, so the quadratic
    inter-sample model is used, the linear one's difference widens the interval, and
    every true L, R, K_b lies in its box for each of 5 noise seeds."""
    true, _ = record
    exact = truth(true)
    for seed in range(5):
        fit = identify_motors(measured(closed_loop, seed))
        for j, f in enumerate(fit.joints):
            assert f.inter_sample == "quadratic" and np.all(f.systematic > 0)
            assert np.all((f.lo <= exact[j]) & (exact[j] <= f.hi)), (seed, j, f.lo, f.hi)
            assert abs(f.residual_lag1) < 0.1


def test_a_fit_the_log_refutes_writes_no_box(
    tmp_path: Path, closed_loop: rled.Trajectory, capsys: pytest.CaptureFixture[str]
) -> None:
    """Forced to take u held on that log, eq. (1) leaves residuals with a lag-1
    autocorrelation near 0.9: identify says so in one line and writes nothing."""
    log = write_log(tmp_path / "log.csv", measured(closed_loop, 0))
    out = tmp_path / "id.toml"
    assert main(["identify", str(log), "--inter-sample", "held", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "eq. (1) does not explain the log" in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.csv"]


def test_the_chain_from_a_log_to_a_checked_box(
    paper: rled.Scenario, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """log -> box -> check, as a user runs it: three true plants drawn from the paper's
    ±10 % box, each logged under rled experiment's table with the sensors above; the
    [uncertainty] box identify writes holds each true plant's L, R and K_a, and rled
    check runs on the identified scenario (exit 0 exactly when every condition holds)."""
    from rled.analysis.montecarlo.sampling import draw, sample_scenario, uncertain_parameters

    params = uncertain_parameters(paper)
    ex = experiment(paper, duration=6.0, amplitude=20.0)
    law = Playback(voltages=ex.voltages, sample_time=ex.sample_time)
    for k, values in enumerate(draw(params, 3, seed=11)):
        true = sample_scenario(paper, params, values)
        traj = rled.simulate(true.plant, law, true.initial_state, duration=6.0 - ex.sample_time,
                             output_interval=ex.sample_time, solver=true.solver)  # fmt: skip
        log = write_log(tmp_path / f"log{k}.csv", measured(traj, 100 + k))
        out = tmp_path / f"identified{k}.toml"
        assert main(["identify", str(log), "--out", str(out)]) == 0
        sc = rled.load_scenario(out)
        for kind in ("inductance", "resistance", "torque_constant"):
            box = sc.uncertainty.interval(kind, getattr(sc.plant.drives, kind))
            exact = getattr(true.plant.drives, kind)
            assert np.all((box.lo <= exact) & (exact <= box.hi)), (k, kind, box, exact)
    capsys.readouterr()
    code = main(["check", str(out), "--json"])
    assert code == (0 if json.loads(capsys.readouterr().out)["all_hold"] else 1)


@pytest.fixture(scope="module")
def fast_log(record: tuple[rled.Scenario, rled.Trajectory]) -> rled.Trajectory:
    """The same true plant under a 4 s experiment logged at 10 kHz."""
    true, _ = record
    T = 1e-4
    ex = experiment(true, sample_time=T, duration=4.0, amplitude=20.0, seed=3)
    law = Playback(voltages=ex.voltages, sample_time=T)
    return rled.simulate(true.plant, law, true.initial_state, duration=4.0 - T,
                         output_interval=T, solver=true.solver)  # fmt: skip


def test_simex_removes_the_bias_of_the_position_error_at_10_khz(
    record: tuple[rled.Scenario, rled.Trajectory],
    fast_log: rled.Trajectory,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """2e-5 rad of white position noise at 10 kHz: an input error through the rates
    Δq/T that biases L beyond its interval (the coverage table's 10 kHz cells, 0 of 20).
    SIMEX (Cook & Stefanski 1994) corrects it: every true value in its box, and the
    error of L smaller on every joint, for each of 3 seeds."""
    true, _ = record
    exact = truth(true)
    rng = np.random.default_rng(0)
    for seed in range(3):
        base = measured(fast_log, seed)
        noisy = replace(base, q=fast_log.q + rng.normal(0.0, 2e-5, fast_log.q.shape))
        fit = identify_motors(noisy)
        with monkeypatch.context() as m:
            m.setattr(motor, "SIMEX_SHARE", math.inf)
            plain = identify_motors(noisy)
        held = [np.all((f.lo <= exact[j]) & (exact[j] <= f.hi)) for j, f in enumerate(fit.joints)]
        assert all(held), (seed, [(f.lo, f.hi) for f in fit.joints], exact)
        missed = [not np.all((f.lo <= exact[j]) & (exact[j] <= f.hi))
                  for j, f in enumerate(plain.joints)]  # fmt: skip
        assert any(missed), seed  # the bias the correction removes is real
        for j, (f, p) in enumerate(zip(fit.joints, plain.joints, strict=True)):
            assert f.position_noise_share > motor.SIMEX_SHARE and np.any(f.simex != 0)
            assert abs(f.inductance - exact[j, 0]) < abs(p.inductance - exact[j, 0]), (seed, j)
            assert np.all(p.simex == 0)


def test_the_prediction_is_the_circuit_integrated() -> None:
    """``motor.predict`` against eq. (1)'s circuit, L di/dt = u − R i − K_b q̇, integrated
    by SciPy (Radau, 1e-12) with u held over each interval and q̇ linear in time (so each
    interval's mean rate is q̇ at its middle and the recursion's slope is exact)."""
    from scipy.integrate import solve_ivp

    L, R, kb, i0, T, N = 2e-3, 0.6, 0.05, 0.7, 1e-3, 60
    u = np.random.default_rng(4).normal(0.0, 10.0, N)
    rate = lambda t: 3.0 - 40.0 * t  # noqa: E731  q̇ [rad/s]
    v = rate(T * (np.arange(N - 1) + 0.5))  # the intervals' mean rates
    got = motor.predict(np.array([L, R, kb, i0]), u, v, T)
    want = [i0]
    for k in range(N - 1):  # one interval at a time: u is held, the right-hand side smooth
        sol = solve_ivp(lambda t, i, k=k: (u[k] - R * i - kb * rate(t)) / L,
                        (k * T, (k + 1) * T), [want[-1]], method="Radau", rtol=1e-12,
                        atol=1e-14)  # fmt: skip
        want.append(sol.y[0, -1])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_simex_spread_is_the_variance_the_position_error_adds(
    record: tuple[rled.Scenario, rled.Trajectory],
) -> None:
    """The variance ``simex`` adds to a corrected estimate against the variance of the
    plain fit over 30 fresh draws of white position error (σ_q = 0.2 mrad, no current
    noise, so the position error is all that varies).  Its 12 replicates make it noisy;
    over four seeds its mean is of the same size (here 1.3, 0.73 and 3.0 times the
    empirical variance for L, R and K_b: conservative for K_b)."""
    true, traj = record
    T, j, sigma = float(traj.t[1] - traj.t[0]), 0, 2e-4
    q, i, u = traj.q[:, j], traj.current[:, j], traj.voltage[:, j]
    d = true.plant.drives
    start = (float(d.inductance[j]), float(d.resistance[j]), float(d.Kb[j]))
    rng = np.random.default_rng(0)
    draws = []
    for _ in range(30):
        noisy = q + rng.normal(0.0, sigma, q.shape)
        fit = motor._output_error(i, u, np.diff(noisy) / T, T, start, "held")
        draws.append(motor._theta(fit.x)[:3])
    empirical = np.var(draws, axis=0, ddof=1)
    noisy = q + rng.normal(0.0, sigma, q.shape)
    fit = motor._output_error(i, u, np.diff(noisy) / T, T, start, "held")
    refit = partial(motor._refit, i, u, T, start, "held", float(fit.x[3]))
    plain = motor._theta(fit.x)[:3]
    spreads = [simex(noisy, T, plain, refit, sigma, seed=s)[1] for s in range(4)]
    ratio = np.mean(spreads, axis=0) / empirical
    assert np.all((0.3 < ratio) & (ratio < 5.0)), ratio
