"""The ``rled`` command as a user runs it."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import rled
from rled.cli import main

PAPER = rled.embedded_scenarios()["paper"]


def rled_cmd(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    exe = shutil.which("rled")
    cmd = [exe] if exe else [sys.executable, "-m", "rled.cli"]
    return subprocess.run([*cmd, *args], cwd=cwd, capture_output=True, text=True, timeout=300)


def test_run_default_writes_the_three_files(
    tmp_path: Path, paper: rled.Scenario, paper_run: rled.Trajectory
) -> None:
    """The files of the default run are the run of the path that ran (the manifest says
    which: the reference path where the compiled one is not built yet)."""
    done = rled_cmd("run", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    out = tmp_path / "rled-out" / "paper"
    if json.loads((out / "manifest.json").read_text())["solver"] == "reference":
        reference = replace(paper.solver, solver="reference")
        paper_run = replace(paper, solver=reference).simulate()
    header = (out / "trajectory.csv").read_text().splitlines()[0]
    assert header == "t,q1,q2,dq1,dq2,i1,i2,u1,u2,theta_hat1,theta_hat2,theta_hat3"
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert data.shape == (5001, 12)
    np.testing.assert_allclose(np.diff(data[:, 0]), 0.01, atol=1e-9)
    np.testing.assert_allclose(data[:, 1:3], paper_run.q, atol=1e-8)
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == {
        "final_error",
        "settling_time",
        "peak_voltage",
        "peak_current",
        "peaks_unresolved_at",
        "converged",
    }
    assert summary["converged"] is True
    assert summary["peaks_unresolved_at"] == []  # RODAS's observer resolves every peak
    per_joint = set(summary) - {"converged", "peaks_unresolved_at"}
    assert all(len(summary[k]) == 2 for k in per_joint)
    assert (out / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "converged: yes" in done.stdout and "settling" in done.stdout
    assert not list(out.glob(".*tmp"))  # no temporary files left behind


def test_run_user_scenario(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "short.toml"
    path.write_text(PAPER.replace("duration = 50.0", "duration = 2.0"))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-figure"]) == 0
    data = np.loadtxt(tmp_path / "o" / "trajectory.csv", delimiter=",", skiprows=1)
    assert data[-1, 0] == pytest.approx(2.0)
    assert "converged: no" in capsys.readouterr().out  # 2 s is too short to settle
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["settling_time"] == [None, None] and summary["converged"] is False


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["run", "missing.toml"], "is neither an existing file nor an embedded scenario"),
        (["run", "--bogus"], "unrecognized arguments: --bogus"),
        (["scenario", "nope"], "no embedded scenario 'nope'"),
        (["frobnicate"], "invalid choice: 'frobnicate'"),
    ],
)
def test_bad_input_one_line_exit_2(tmp_path: Path, args: list[str], message: str) -> None:
    done = rled_cmd(*args, cwd=tmp_path)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], done.stderr
    assert "Traceback" not in done.stderr


def test_bad_scenario_value_one_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(PAPER.replace("resistance = [2.3, 1.2]", "resistance = [-2.3, 1.2]"))
    done = rled_cmd("run", str(path), cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.strip() == (
        f"rled run: error: {path}: motors.resistance must have 2 positive entries, "
        "one per joint; got [-2.3, 1.2]"
    )
    assert not (tmp_path / "rled-out").exists()


def test_warning_goes_to_stderr(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "ke.toml"
    path.write_text(
        PAPER.replace(
            "gear_ratio = [15.0, 15.0]",
            "gear_ratio = [15.0, 15.0]\nback_emf_constant = [0.6, 0.382]",
        ).replace("duration = 50.0", "duration = 0.5")
    )
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-figure"]) == 0
    assert "rled: warning: motors.back_emf_constant differs" in capsys.readouterr().err


def test_scenario_list_and_print(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenario"]) == 0
    assert capsys.readouterr().out.startswith("paper ")
    assert main(["scenario", "paper"]) == 0
    printed = capsys.readouterr().out
    assert printed == PAPER
    (tmp_path / "copy.toml").write_text(printed)
    copy = rled.load_scenario(tmp_path / "copy.toml")
    np.testing.assert_array_equal(copy.controller.KP, rled.load_scenario("paper").controller.KP)


#: Every numeric flag of every command, with a value its type must refuse and what it
#: expects (argparse's float() takes nan and inf, and int() takes -1, for each of them).
NUMERIC_FLAGS = [
    (["check", "--max-epsilon", "--umax"], "nan", "a positive number"),
    (["check", "--max-epsilon", "--radius"], "-1", "a positive number"),
    (["check", "--max-epsilon", "--seed"], "-1", "an integer from 0"),
    (["compare", "--samples"], "2.5", "an integer from 0"),
    (["compare", "--seed"], "1_0", "an integer from 0"),
    (["compare", "--workers"], "0", "an integer from 1"),
    (["experiment", "--duration"], "inf", "a positive number"),
    (["experiment", "--sample-time"], "0", "a positive number"),
    (["experiment", "--amplitude"], "heavy", "a positive number"),
    (["experiment", "--max-excursion"], "nan", "a positive number"),
    (["experiment", "--seed"], "-1", "an integer from 0"),
    (["frontier", "--umax"], "-2.5", "a positive number"),
    (["frontier", "--target-settling"], "1_0", "a positive number"),
    (["frontier", "--seed"], "-1", "an integer from 0"),
    (["identify", "log.csv", "--out", "x.toml", "--confidence"], "1", "a positive number below 1"),
    (["montecarlo", "--samples"], "1000000000000", "an integer from 1 to 10,000,000"),
    (["montecarlo", "--samples", "2", "--seed"], "nan", "an integer from 0"),
    (["montecarlo", "--samples", "2", "--workers"], "-2", "an integer from 1"),
    (["tune", "--radius"], "0x10", "a positive number"),
    (["tune", "--umax"], "0", "a positive number"),
    (["tune", "--seed"], "-1", "an integer from 0"),
    (["tune", "--generations"], "1e20", "an integer from 1 to 100,000"),
]


@pytest.mark.parametrize(("args", "value", "expected"), NUMERIC_FLAGS)
def test_every_numeric_flag_is_checked_before_any_work(
    args: list[str], value: str, expected: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """One line naming the flag, what it expects and what it got; exit 2, no traceback."""
    assert main([*args, value]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert f"argument {args[-1]}: expected {expected}" in err[0] and repr(value) in err[0]


def test_a_flag_value_in_range_is_taken_as_written() -> None:
    from rled.cli import parser

    args = parser().parse_args(["tune", "--seed", "7", "--umax", "160", "--generations", "3"])
    assert (args.seed, args.umax, args.generations) == (7, 160.0, 3)
    args = parser().parse_args(["identify", "log.csv", "--out", "x.toml", "--confidence", ".95"])
    assert args.confidence == 0.95


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["check", "--seed", "3"], "--seed goes with --max-epsilon"),
        (["run", "--controller-prefix", "reg"], "--controller-prefix goes with --controller-lib"),
        (["run", "--out", ""], "argument --out: expected a path; got ''"),
        (["tune", "--out", " "], "argument --out: expected a path; got ' '"),
    ],
)
def test_a_flag_that_would_be_ignored_is_refused(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_a_supply_is_never_above_the_drive_s_limit(paper: rled.Scenario) -> None:
    """``tune --certificate computed --umax 160`` on a 20 V drive (issue 48: it tuned and
    certified against 160 V, and wrote gains the drive cannot follow): the budget's
    supply is the lower of the flag and the scenario's smallest joint limit."""
    from dataclasses import replace

    import numpy as np

    from rled.cli.tuned import supply_of

    limited = replace(paper, plant=replace(paper.plant, voltage_limit=np.array([20.0, 30.0])))
    assert supply_of(limited, 160.0) == 20.0
    assert supply_of(limited, 10.0) == 10.0
    assert supply_of(limited, None) == 20.0
    assert supply_of(paper, None) == 160.0  # no limit: the stated default


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["compare", "--controllers", "pd,pd"], "--controllers names 'pd' more than once"),
        (["compare", "--controllers", "pd,,pid"], "--controllers has an empty entry"),
        (["frontier", "--uncertainty", "0,,0.1"], "--uncertainty has an empty entry"),
        (["frontier", "--uncertainty", "0,0.1,0"], "--uncertainty names '0' more than once"),
        (["frontier", "--kinds", "motors,motors"], "--kinds names 'motors' more than once"),
        (["compare", "--supply", "100"], "--supply sets --tune's budget; add --tune"),
        (["compare", "--tolerance", "0.01"], "--tolerance sets --tune's budget; add --tune"),
        (["compare", "--move", "1e9"], "--move 1e+09 s does not end within the run"),
    ],
)
def test_a_list_with_an_empty_or_repeated_entry_is_refused(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """Issue 48: two rows under one JSON key, or an empty entry silently dropped."""
    assert main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_tune_computed_refuses_what_no_gains_can_meet_before_any_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Holding the paper's q_d takes R g(q_d)/K_m = 7.7 V on joint 1 (2.3 Ω × 28.9 N m /
    8.6 N m/A), 9.45 V at the ±10 % box's corner R +10 %, K_a −10 %: a 1 mV supply
    cannot, whatever the gains (issue 48: it said "the closed loop diverged" after its
    search).  A sampled scenario is refused too: the computed
    certificate does not cover its loop.  Nothing is printed but the refusal."""
    assert main(["tune", "--certificate", "computed", "--umax", "0.001"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "no gains can meet this budget: joint 1 needs up to 9.4" in err
    sampled = tmp_path / "sampled.toml"
    sampled.write_text(PAPER.replace("epsilon = 0.27 ", "epsilon = 0.27\nsample_time = 0.001\n#"))
    assert main(["tune", str(sampled), "--certificate", "computed"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "the scenario samples at controller.sample_time = 0.001 s" in err
