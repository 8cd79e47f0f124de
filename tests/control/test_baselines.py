"""Baseline regulators: each reaches q_d where its own theory says it should; compare."""

from __future__ import annotations

import json
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pytest

import rled
from rled.analysis.compare import compare
from rled.cli import main
from rled.control.baselines.torque import StaticMotorModel
from rled.control.registry import KINDS
from rled.sim.trajectory import SolverStats, Trajectory

FAST = rled.SolverOptions(rtol=1e-7, atol=1e-9)


def ideal_arm(paper: rled.Scenario) -> rled.Plant:
    """The torque-driven arm: the same plant with L/100 (electrical poles near −2.4e4 1/s),
    where the static motor model u = R K_m⁻¹ τ + K_b q̇ applies the designed torque."""
    d = paper.plant.drives
    return rled.Plant(
        robot=paper.plant.robot,
        drives=rled.Drives(
            torque_constant=d.torque_constant,
            resistance=d.resistance,
            inductance=d.inductance * 1e-2,
            rotor_inertia=d.rotor_inertia,
            gear_ratio=d.gear_ratio,
        ),
    )


#: The torque-level baselines whose theory says they reach q_d on the torque-driven arm
#: (plain PD does not: it stops at its gravity offset, tested below; the cascade has its
#: own current loop and its own tests, test_cascade.py, as have Tarn's law and the
#: backstepping law).
REACHING = [k for k in KINDS[1:] if k not in ("pd", "cascade", "tarn", "backstepping")]


@pytest.mark.parametrize("kind", REACHING)
def test_baseline_reaches_qd_on_the_torque_driven_arm(paper: rled.Scenario, kind: str) -> None:
    c = rled.controller(kind, paper.plant, paper.controller)
    traj = rled.simulate(
        ideal_arm(paper), c, paper.initial_state, duration=40.0, output_interval=0.05, solver=FAST
    )
    err = np.linalg.norm(traj.q - paper.controller.q_desired, axis=1)
    assert err[-1] < 2e-3
    assert err[-1] < 0.2 * err[np.searchsorted(traj.t, 10.0)]  # converging, not stalled


def test_plain_pd_stops_at_its_gravity_offset(paper: rled.Scenario) -> None:
    """Plain PD on the torque-driven arm settles where K_p (q_d − q) = g(q) (Kelly et al.
    2005, Ch. 6), which is not q_d: the equilibrium equation, not the code, is the check."""
    c = rled.controller("pd", paper.plant, paper.controller)
    traj = rled.simulate(
        ideal_arm(paper), c, paper.initial_state, duration=20.0, output_interval=0.05, solver=FAST
    )
    q = traj.q[-1]
    offset = c.Kp * (paper.controller.q_desired - q)
    np.testing.assert_allclose(offset, paper.plant.robot.gravity(q), rtol=1e-4, atol=1e-4)
    assert np.abs(q - paper.controller.q_desired).max() > 1e-2


def test_static_motor_model_applies_the_torque_on_the_ideal_arm(paper: rled.Scenario) -> None:
    c = rled.controller("pd_gravity", paper.plant, paper.controller)
    plant = ideal_arm(paper)
    traj = rled.simulate(plant, c, paper.initial_state, duration=2.0, solver=FAST)
    k = traj.t.size // 2
    tau = c.torque(np.zeros(0), traj.q[k], traj.dq[k])
    np.testing.assert_allclose(plant.drives.Km * traj.current[k], tau, rtol=2e-3, atol=1e-2)


def test_pi2d_needs_the_ideal_actuator(paper: rled.Scenario) -> None:
    """With these gains PI²D converges on the torque-driven arm and diverges once the motor
    inductance is back: the degradation Tarn et al. [2] warn of, in its strongest form."""
    c = rled.controller("pi2d", paper.plant, paper.controller)
    ideal = rled.simulate(ideal_arm(paper), c, paper.initial_state, duration=10.0, solver=FAST)
    step = np.abs(paper.controller.q_desired - paper.initial_state[2:4])
    assert np.all(np.abs(ideal.q[-1] - paper.controller.q_desired) < 0.01 * step)  # within 1 %
    with pytest.raises(rled.SimulationError, match="diverged"):
        rled.simulate(paper.plant, c, paper.initial_state, duration=10.0, solver=FAST)


def test_gains_follow_the_stated_procedure(paper: rled.Scenario) -> None:
    c = paper.controller
    kmr = np.array([15 * 0.573 / 2.3, 15 * 0.382 / 1.2])
    pid = rled.controller("pid", paper.plant, c)
    np.testing.assert_allclose(pid.Kp, kmr * 200)
    np.testing.assert_allclose(pid.Kd, kmr * 90)
    np.testing.assert_allclose(pid.Ki, 0.27 * kmr * 200)
    pi2d = rled.controller("pi2d", paper.plant, c)
    np.testing.assert_allclose(pi2d.Kd, kmr * 250)
    apd = rled.controller("adaptive_pd", paper.plant, c)
    # π = (a, b): a only in joint 1's block, b in both (largest rate taken)
    np.testing.assert_allclose(apd.Gamma, [kmr[0] * 500, max(kmr) * 500])
    motor = StaticMotorModel.of(paper.plant)
    np.testing.assert_allclose(motor.voltage(np.array([8.595, 5.73]), np.zeros(2)), [2.3, 1.2])


def _synthetic(q: np.ndarray, u: np.ndarray, i: np.ndarray) -> Trajectory:
    t = np.linspace(0.0, 1.0, q.shape[0])
    return Trajectory(
        t=t,
        q=q,
        dq=np.zeros_like(q),
        current=i,
        voltage=u,
        controller_states=MappingProxyType({}),
        stats=SolverStats(
            solver="reference",
            integrator="",
            kernel="",
            held="",
            method="none",
            rtol=1.0,
            atol=1.0,
            nfev=0,
        ),
    )


def test_overshoot_and_energy_by_hand() -> None:
    q = np.column_stack(
        [[0, 0.5, 0.9, 1.1, 1.15, 1.05, 1.0, 1.0, 1.0, 1.0, 1.0], np.linspace(0.0, 0.5, 11)]
    )  # joint 1 peaks at 1.15, joint 2 never
    u = np.full((11, 2), 2.0)
    i = np.full((11, 2), 3.0)
    m = rled.metrics(_synthetic(q, u, i), np.array([1.0, 0.5]))
    np.testing.assert_allclose(m.overshoot, [15.0, 0.0], atol=1e-12)  # 0.15 past a step of 1
    np.testing.assert_allclose(m.electrical_energy, [6.0, 6.0])  # 2 V · 3 A · 1 s


def test_scenario_kind_runs_a_baseline(tmp_path: Path) -> None:
    text = (
        rled.embedded_scenarios()["paper"]
        .replace("[controller]\n", '[controller]\nkind = "pid"\n')
        .replace("duration = 50.0", "duration = 10.0")
    )
    sc = rled.parse_scenario(text)
    assert sc.kind == "pid"
    traj = sc.simulate()
    assert "integral" in traj.controller_states
    path = tmp_path / "pid.toml"
    path.write_text(text)
    assert main(["run", str(path), "--no-figure", "--out", str(tmp_path / "o")]) == 0
    assert main(["check", str(path)]) == 2  # the certificate is Proposition 1's


@pytest.mark.parametrize(
    ("line", "message"),
    [
        ('kind = "pidd"', r"controller\.kind must be one of .*got 'pidd' \(did you mean 'pid'\?\)"),
        (
            'kind = "pid"\nsample_time = 0.001',
            r"controller\.sample_time is implemented for controller\.kind = 'proposition1' only",
        ),
    ],
)
def test_bad_kind(line: str, message: str) -> None:
    text = rled.embedded_scenarios()["paper"].replace("[controller]\n", f"[controller]\n{line}\n")
    with pytest.raises(rled.ScenarioError, match=message):
        rled.parse_scenario(text)


def test_cli_compare(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """3 s of every law (PI²D diverges at 0.6 s, so the run reports it)."""
    path = tmp_path / "short.toml"
    path.write_text(rled.embedded_scenarios()["paper"].replace("duration = 50.0", "duration = 3.0"))
    out = tmp_path / "cmp"
    assert main(["compare", str(path), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    for kind in KINDS:
        assert kind in text
    doc = json.loads((out / "comparison.json").read_text())
    assert set(doc) == set(KINDS)
    assert "diverged" in doc["pi2d"]  # reported, not hidden
    assert {"settling_time", "overshoot", "electrical_energy"} <= set(doc["pid"])
    assert doc["cascade"]["needs"]["sensors"] == "q, dq, i"  # what each law needs
    assert "measures" in text
    assert (out / "comparison.png").read_bytes()[:4] == b"\x89PNG"


def test_cli_compare_runs_the_current_loops_at_their_own_rate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Sampled at 1 ms, past the cascade's single-rate limit (0.87 ms), the cascade
    diverges; with its current loop at 0.1 ms (multirate) it regulates, and Tarn's law
    runs whole at that rate.  A period that does not divide T, or a continuous loop,
    is refused in one line."""
    text = rled.embedded_scenarios()["paper"].replace("duration = 50.0", "duration = 0.15")
    path = tmp_path / "sampled.toml"
    path.write_text(text.replace("epsilon = 0.27", "epsilon = 0.27\nsample_time = 0.001", 1))
    args = ["compare", str(path), "--controllers", "cascade,tarn"]
    assert main(["compare", str(path), "--controllers", "cascade", "--out",
                 str(tmp_path / "single")]) == 0  # fmt: skip
    single = json.loads((tmp_path / "single" / "comparison.json").read_text())
    assert "diverged" in single["cascade"]
    assert main([*args, "--current-sample-time", "1e-4", "--out", str(tmp_path / "multi")]) == 0
    assert "current loops at 0.1 ms" in capsys.readouterr().out
    multi = json.loads((tmp_path / "multi" / "comparison.json").read_text())
    ideal = compare(rled.parse_scenario(text), ["cascade", "tarn"])  # continuous time
    for run in ideal:  # where the continuous loop is at 0.15 s
        assert run.metrics is not None
        np.testing.assert_allclose(multi[run.kind]["final_error"], run.metrics.final_error,
                                   rtol=0.01, atol=2e-3, err_msg=run.kind)  # fmt: skip
    for bad, message in (
        ("3e-4", "must divide controller.sample_time"),
        ("-1e-4", "--current-sample-time: expected a positive number"),
        ("1e-300", "current samples per position sample"),  # overflowed (issue 48)
        ("1e-9", "at most 1000"),  # ran for hours (issue 48)
    ):
        assert main([*args, f"--current-sample-time={bad}"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err
    cont = tmp_path / "continuous.toml"
    cont.write_text(text)
    assert main(["compare", str(cont), "--current-sample-time", "1e-4"]) == 2
    assert "needs a sampled loop" in capsys.readouterr().err


def test_cli_compare_bad_controllers(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", "--controllers", "pid,lqr"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--controllers must be one of" in err[0] and "got 'lqr'" in err[0]


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("[controller]\n", '[controller]\nkind = "lqr"\n', "controller.kind must be one of"),
        (
            "epsilon = 0.27 ",
            "epsilon = 0.27\nsample_time = -0.001\n#",
            "controller.sample_time must be a positive number",
        ),
        (
            "gear_ratio = [15.0, 15.0]",
            "gear_ratio = [15.0, 15.0]\nvoltage_limit = [-24.0, 24.0]",
            "motors.voltage_limit must have 2 positive entries",
        ),
        (
            "gear_ratio = [15.0, 15.0]",
            "gear_ratio = [15.0, 15.0]\ncurrent_limit = [5.0, -1.0]",
            "motors.current_limit must have 2 positive entries",
        ),
    ],
)
def test_cli_bad_hardware_values_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str, message: str
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(rled.embedded_scenarios()["paper"].replace(old, new, 1))
    for command in ("run", "compare"):
        assert main([command, str(path), "--out", str(tmp_path / "o")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0]


def test_cli_compare_robustness_runs_every_law_on_the_same_plants(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "short.toml"
    path.write_text(rled.embedded_scenarios()["paper"].replace("duration = 50.0", "duration = 3.0"))
    out = tmp_path / "cmp"
    args = ["compare", str(path), "--controllers", "pd_gravity,cascade", "--samples", "3"]
    assert main([*args, "--out", str(out)]) == 0
    doc = json.loads((out / "comparison.json").read_text())
    for kind in ("pd_gravity", "cascade"):
        rob = doc["robustness"][kind]
        assert rob["samples"] == 3 and rob["counts"]["samples"] == 3
    heads = [(out / "robustness" / k / "samples.csv").read_text().splitlines() for k in
             ("pd_gravity", "cascade")]  # fmt: skip
    cols = heads[0][0].split(",")
    params = [c for c, name in enumerate(cols) if name.startswith("motors.")]
    assert params  # the same draws for both laws
    for a, b in zip(heads[0][1:], heads[1][1:], strict=True):
        assert [a.split(",")[c] for c in params] == [b.split(",")[c] for c in params]
    assert "converged" in capsys.readouterr().out
    # the manifest names robustness/'s files too, and a later compare without --samples
    # is refused rather than leave them beside its own set (issue 48)
    listed = json.loads((out / "manifest.json").read_text())["files"]
    assert "robustness/cascade/samples.csv" in listed
    assert main(["compare", str(path), "--controllers", "pd", "--out", str(out)]) == 2
    assert "holds robustness/ of an earlier rled compare" in capsys.readouterr().err


def test_robustness_runs_the_given_gains_and_never_mixes_them(tmp_path: Path) -> None:
    """A law with other gains (as --tune gives) runs on the same plants, its rows differ
    from the design's, and a resume with the design's gains is refused, not mixed."""
    from dataclasses import replace

    from rled.io.montecarlo import robustness

    text = rled.embedded_scenarios()["paper"].replace("duration = 50.0", "duration = 1.0")
    sc = rled.parse_scenario(text)
    design = sc.regulator("pd_gravity")
    stiffer = replace(design, Kp=2.0 * design.Kp)  # type: ignore[type-var]
    kw = {"samples": 2, "seed": 5}
    ran = robustness(sc, ["pd_gravity"], out=tmp_path / "design", **kw)  # type: ignore[arg-type]
    tuned = robustness(sc, ["pd_gravity"], out=tmp_path / "tuned",
                       laws={"pd_gravity": stiffer}, **kw)  # type: ignore[arg-type]  # fmt: skip
    rows = [(tmp_path / f / "pd_gravity" / "samples.csv").read_text().splitlines()
            for f in ("design", "tuned")]  # fmt: skip
    cols = rows[0][0].split(",")
    drawn = [c for c, name in enumerate(cols) if name.startswith("motors.")]
    assert rows[0][0] == rows[1][0] and drawn
    for a, b in zip(rows[0][1:], rows[1][1:], strict=True):  # the same plants, other runs
        assert [a.split(",")[c] for c in drawn] == [b.split(",")[c] for c in drawn] and a != b
    assert ran["pd_gravity"].samples == tuned["pd_gravity"].samples == 2
    with pytest.raises(rled.ParameterError, match="another scenario"):
        robustness(sc, ["pd_gravity"], out=tmp_path / "tuned", **kw)  # type: ignore[arg-type]
