"""The ``rled`` command as a user runs it."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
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


def test_run_default_writes_the_three_files(tmp_path: Path, paper_run: rled.Trajectory) -> None:
    done = rled_cmd("run", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    out = tmp_path / "rled-out" / "paper"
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
        "converged",
    }
    assert summary["converged"] is True
    assert all(len(summary[k]) == 2 for k in summary if k != "converged")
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
