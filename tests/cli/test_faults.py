"""Faults end in one line on stderr and exit status 2 (130 for Ctrl-C), and leave no
half-written or mixed files: full disk, read-only target, closed pipe, interrupt."""

from __future__ import annotations

import errno
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

import rled
import rled.io.files as files
import rled.io.montecarlo as store
from rled.cli import main

CLI = [sys.executable, "-m", "rled.cli"]
SHORT = rled.embedded_scenarios()["paper"].replace("duration = 50.0", "duration = 2.0")


def short(tmp_path: Path) -> Path:
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    return path


def one_line(err: str) -> str:
    lines = [line for line in err.strip().splitlines() if line]
    assert len(lines) == 1, err
    return lines[0]


def fail_with(code: int):  # type: ignore[no-untyped-def]
    def raiser(*args: object, **kwargs: object) -> None:
        raise OSError(code, os.strerror(code))

    return raiser


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS, errno.EACCES])
def test_a_run_that_cannot_write_fails_in_one_line_and_leaves_no_temporary_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
    code: int,
) -> None:  # fmt: skip
    out = tmp_path / "out"
    monkeypatch.setattr(files.os, "replace", fail_with(code))
    assert main(["run", str(short(tmp_path)), "--no-figure", "--out", str(out)]) == 2
    line = one_line(capsys.readouterr().err)
    assert os.strerror(code) in line and "trajectory.csv" in line
    assert list(out.iterdir()) == []  # no temporary file, no manifest


def _whole_set(folder: Path) -> set[str]:
    """The files of the folder, after checking that its manifest's digests are theirs."""
    listed = json.loads((folder / files.MANIFEST).read_text())["files"]
    for name, digest in listed.items():
        assert hashlib.sha256((folder / name).read_bytes()).hexdigest() == digest, name
    assert {p.name for p in folder.iterdir()} == {*listed, files.MANIFEST}
    return set(listed)


def test_a_failed_run_leaves_the_earlier_run_s_set_whole(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The disk fills while the second run writes summary.json: every new file is staged
    first, so the earlier run's set, figure included, stands as it was, its manifest
    true to each file, and no new file or temporary file is left beside it."""
    out = tmp_path / "out"
    assert main(["run", str(short(tmp_path)), "--out", str(out)]) == 0
    before = _whole_set(out)
    assert "figure.png" in before
    digests = {n: (out / n).read_bytes() for n in before}
    real = files._staged

    def full_at_summary(path: Path, *args: Any) -> Path:
        if path.name == "summary.json":
            raise rled.RLEDError(f"{path}: cannot write the file (No space left on device)")
        return real(path, *args)

    monkeypatch.setattr(files, "_staged", full_at_summary)
    assert main(["run", str(short(tmp_path)), "--no-figure", "--out", str(out)]) == 2
    assert "No space left on device" in one_line(capsys.readouterr().err)
    assert _whole_set(out) == before
    assert all((out / n).read_bytes() == digests[n] for n in before)


def test_a_rerun_replaces_every_file_of_the_set(tmp_path: Path) -> None:
    """--format png,svg, then png alone: the old figure.svg goes with the old set."""
    out = tmp_path / "out"
    assert main(["run", str(short(tmp_path)), "--format", "png,svg", "--out", str(out)]) == 0
    assert {"figure.png", "figure.svg"} <= _whole_set(out)
    assert main(["run", str(short(tmp_path)), "--out", str(out)]) == 0
    assert "figure.svg" not in _whole_set(out)


def test_a_folder_of_another_command_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """run and montecarlo would each overwrite the other's summary.json."""
    out = tmp_path / "out"
    assert main(["run", str(short(tmp_path)), "--no-figure", "--out", str(out)]) == 0
    before = _whole_set(out)
    assert main(["montecarlo", str(short(tmp_path)), "--samples", "2", "--out", str(out)]) == 2
    assert "holds the files of 'rled run'" in one_line(capsys.readouterr().err)
    assert _whole_set(out) == before
    # an interrupted Monte Carlo (its record and rows, no manifest yet) is one too
    stopped = tmp_path / "stopped"
    stopped.mkdir()
    (stopped / "run.json").write_text("{}\n")
    (stopped / "samples.csv").write_text("sample\n")
    assert main(["run", str(short(tmp_path)), "--no-figure", "--out", str(stopped)]) == 2
    assert "holds the files of 'rled montecarlo'" in one_line(capsys.readouterr().err)
    assert sorted(p.name for p in stopped.iterdir()) == ["run.json", "samples.csv"]


def test_files_follow_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o027)
    try:
        assert main(["run", str(short(tmp_path)), "--no-figure", "--out", str(tmp_path / "o")]) == 0
    finally:
        os.umask(old)
    for name in ("trajectory.csv", "summary.json", files.MANIFEST):
        assert (tmp_path / "o" / name).stat().st_mode & 0o777 == 0o640


def test_an_unwritable_out_is_refused_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    scenario = str(short(tmp_path))
    for args in (
        ["run", scenario, "--out", str(blocker / "sub")],
        ["compare", scenario, "--controllers", "pid", "--out", str(blocker / "sub")],
        ["montecarlo", scenario, "--samples", "2", "--out", str(blocker / "sub")],
        ["tune", scenario, "--out", str(blocker / "sub" / "t.toml")],
    ):
        assert main(args) == 2, args
        assert "--out" in one_line(capsys.readouterr().err)


def test_tune_refuses_a_folder_as_out_before_searching(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["tune", str(short(tmp_path)), "--out", str(tmp_path)]) == 2
    captured = capsys.readouterr()
    assert "is a folder" in one_line(captured.err) and "search:" not in captured.out


def test_a_full_disk_during_montecarlo_loses_no_row_and_resumes_byte_for_byte(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    scenario = short(tmp_path)  # its box: motors ±10 %; on the compiled path, blocks of 50
    args = ["montecarlo", str(scenario), "--samples", "60", "--workers", "1"]
    assert main([*args, "--out", str(tmp_path / "whole")]) == 0
    real_open = open
    calls = [0]

    class HalfWrite:
        """Writes half the rows, then the disk is full."""

        def __init__(self, f: object) -> None:
            self.f = f

        def write(self, lines: str) -> None:
            self.f.write(lines[: len(lines) // 2])  # type: ignore[attr-defined]
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

        def __enter__(self) -> HalfWrite:
            return self

        def __exit__(self, *exc: object) -> None:
            self.f.close()  # type: ignore[attr-defined]

    def opener(path: object, mode: str = "r", *a: object, **k: object) -> object:
        f = real_open(path, mode, *a, **k)  # type: ignore[call-overload]
        if mode == "a":
            calls[0] += 1
            if calls[0] == 2:  # the second block of rows
                return HalfWrite(f)
        return f

    monkeypatch.setattr(store, "open", opener, raising=False)
    broken = tmp_path / "broken"
    assert main([*args, "--out", str(broken)]) == 2
    assert "No space left on device" in one_line(capsys.readouterr().err)
    assert (broken / "samples.csv").read_bytes().endswith(b"\n")  # no half row
    monkeypatch.undo()
    assert main([*args, "--out", str(broken), "--resume"]) == 0
    capsys.readouterr()
    whole = (tmp_path / "whole" / "samples.csv").read_bytes()
    assert (broken / "samples.csv").read_bytes() == whole


def test_a_scheduler_that_cannot_be_reached_leaves_no_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("dask.distributed")
    scenario = short(tmp_path)
    out = tmp_path / "mc"
    args = ["montecarlo", str(scenario), "--samples", "2", "--out", str(out)]
    assert main([*args, "--scheduler", "tcp://127.0.0.1:9"]) == 2
    assert "cannot connect" in one_line(capsys.readouterr().err)
    assert not out.exists()
    assert main([*args, "--workers", "1"]) == 0  # a plain retry is not refused


def test_a_closed_pipe_and_a_full_stdout(tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    head = subprocess.run(
        f"{' '.join(CLI)} run {short(tmp_path)} --no-figure --out {tmp_path / 'o'} | head -1",
        shell=True, capture_output=True, text=True, env=env, timeout=300,
    )  # fmt: skip
    assert "pipe was closed" in one_line(head.stderr)
    with open("/dev/full", "w") as full:
        done = subprocess.run([*CLI, "check"], stdout=full, stderr=subprocess.PIPE, text=True,
                              timeout=300)  # fmt: skip
    assert done.returncode == 2 and "No space left on device" in one_line(done.stderr)


def test_ctrl_c_during_tune_exits_130_promptly_and_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "t.toml"
    proc = subprocess.Popen(
        [*CLI, "tune", str(short(tmp_path)), "--generations", "2000", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert proc.stdout is not None
    assert "compiled path ready" in proc.stdout.readline()  # the search has begun
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in one_line(err)
    assert not out.exists()


def test_urdf_faults_are_one_line(tmp_path: Path) -> None:
    template = SHORT.split("[motors]")[1]
    for name, urdf in (
        ("bad", '<robot name="x"><link name="a"/><joint name="j" type="revolute">'),
        ("empty", '<robot name="x"><link name="a"/></robot>'),
    ):
        (tmp_path / f"{name}.urdf").write_text(urdf)
        scenario = tmp_path / f"{name}.toml"
        scenario.write_text(f'[robot]\nmodel = "urdf"\npath = "{name}.urdf"\n[motors]{template}')
        done = subprocess.run([*CLI, "check", str(scenario)], capture_output=True, text=True,
                              timeout=300)  # fmt: skip
        assert done.returncode == 2
        assert "robot.path" in one_line(done.stderr)


def _rows(path: Path) -> int:
    """Whole data rows of a CSV being written (0 where it does not exist yet)."""
    try:
        text = path.read_bytes()
    except FileNotFoundError:
        return 0
    return max(text.count(b"\n") - 1, 0)


def _running_montecarlo(
    tmp_path: Path, *extra: str, **popen: Any
) -> tuple[subprocess.Popen[str], Path]:
    """``rled montecarlo`` of 400 samples at 50 ms a sample (a block of 10 in a few
    seconds, all 400 in well over a minute), returned once its first whole row is on disk
    (the header alone is written before any run), with its output folder."""
    out, brief = tmp_path / "mc", tmp_path / "brief.toml"
    brief.write_text(SHORT.replace("duration = 2.0", "duration = 0.05"))
    proc = subprocess.Popen(
        [*CLI, "montecarlo", str(brief), "--solver", "reference", "--samples", "400", *extra,
         "--out", str(out)],
        text=True, **popen,
    )  # fmt: skip
    deadline = time.monotonic() + 300.0
    while not _rows(out / "samples.csv") and proc.poll() is None:
        assert time.monotonic() < deadline, "no row of samples.csv was written in 300 s"
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before its first rows could be seen"
    return proc, out


def test_ctrl_c_during_montecarlo_stops_its_workers_and_keeps_whole_rows(tmp_path: Path) -> None:
    proc, out = _running_montecarlo(tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "rerun with --resume" in one_line(err)
    assert (out / "samples.csv").read_bytes().endswith(b"\n")


def test_a_closed_stdout_is_one_line_exit_2() -> None:
    """``rled scenario paper >&-``: Python starts with no stdout at all."""
    done = subprocess.run(f"{' '.join(CLI)} scenario paper >&-", shell=True,
                          capture_output=False, stderr=subprocess.PIPE, text=True,
                          timeout=300)  # fmt: skip
    assert done.returncode == 2
    assert "standard output is closed" in one_line(done.stderr)


def test_montecarlo_workers_end_when_their_parent_is_killed(tmp_path: Path) -> None:
    """SIGKILL (or the OOM killer) gives the parent no chance to stop its pool: its
    workers must end by themselves (issue 48: two were still alive 65 minutes later).
    The workers are found as the parent's children by psutil, not by rled."""
    psutil = pytest.importorskip("psutil")
    proc, _ = _running_montecarlo(tmp_path, "--workers", "2", stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)  # fmt: skip
    workers = psutil.Process(proc.pid).children(recursive=True)
    assert workers, "the run has no worker processes"
    proc.kill()
    proc.wait(timeout=60)
    _, alive = psutil.wait_procs(workers, timeout=60)
    for child in alive:  # leave nothing behind whatever the verdict
        child.kill()
    assert not alive, f"{len(alive)} worker(s) outlived their killed parent"


def test_ctrl_c_while_the_command_loads_is_one_line_exit_130() -> None:
    """SIGINT while ``rled``'s modules are imported (about a second of numpy, scipy and
    matplotlib; issue 48: a KeyboardInterrupt traceback): the signal is sent from inside
    the first import of rled.cli, so the test does not race the clock."""
    script = (
        "import builtins, os, signal, sys\n"
        "real = builtins.__import__\n"
        "def hook(name, *a, **k):\n"
        "    if name.startswith('rled.cli'):\n"
        "        os.kill(os.getpid(), signal.SIGINT)\n"
        "    return real(name, *a, **k)\n"
        "builtins.__import__ = hook\n"
        "from rled.command import main\n"
        "sys.exit(main())\n"
    )
    done = subprocess.run([sys.executable, "-c", script, "scenario"], capture_output=True,
                          text=True, timeout=300)  # fmt: skip
    assert done.returncode == 130, done.stderr
    assert "interrupted" in one_line(done.stderr)
