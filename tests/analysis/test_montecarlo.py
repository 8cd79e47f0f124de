"""Monte Carlo over the uncertainty box: determinism, resume without loss, Dask, errors."""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import rled
import rled.analysis.montecarlo.runner
from rled.analysis.montecarlo.sampling import draw, uncertain_parameters
from rled.cli import main
from rled.io.montecarlo import montecarlo

SHORT = (
    rled.embedded_scenarios()["paper"]
    .replace("duration = 50.0", "duration = 20.0")
    .replace("output_interval = 0.01", "output_interval = 0.1")
)


@pytest.fixture(scope="module", autouse=True)
def small_batches() -> Iterator[None]:
    """Compiled batches of 5 samples, so that 12 samples make several tasks."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rled.analysis.montecarlo.runner, "BATCH", 5)
        yield


@pytest.fixture(scope="module")
def short() -> rled.Scenario:
    return rled.parse_scenario(SHORT, name="short")


@pytest.fixture(scope="module")
def reference(short: rled.Scenario, tmp_path_factory: pytest.TempPathFactory) -> bytes:
    out = tmp_path_factory.mktemp("ref")
    montecarlo(short, samples=12, seed=3, out=out, workers=1)
    return (out / "samples.csv").read_bytes()


def test_parameters_and_box(short: rled.Scenario) -> None:
    params = uncertain_parameters(short)
    assert [p.name for p in params] == [
        f"motors.{k}[{j}]" for k in ("torque_constant", "resistance", "inductance") for j in (1, 2)
    ]
    values = draw(params, 500, seed=0)
    nominal = np.array([p.nominal for p in params])
    assert np.all(np.abs(values / nominal - 1) <= 0.1)
    assert np.all(np.abs(values / nominal - 1).max(axis=0) > 0.09)  # fills the box
    np.testing.assert_array_equal(values, draw(params, 500, seed=0))


def test_rows_summary_and_files(short: rled.Scenario, tmp_path: Path, reference: bytes) -> None:
    lines = reference.decode().splitlines()
    assert lines[0].startswith("sample,motors.torque_constant[1],")
    assert lines[0].endswith("peak_current_1,peak_current_2,peaks_unresolved,converged")
    assert [int(line.split(",")[0]) for line in lines[1:]] == list(range(12))
    out = tmp_path / "again"
    run = montecarlo(short, samples=12, seed=3, out=out, workers=2)
    assert (out / "samples.csv").read_bytes() == reference  # same seed, other workers
    assert run.summary["counts"] == {
        "samples": 12,
        "converged": 12,
        "not_converged": 0,
        "peaks_unresolved": 0,
    }
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["settling_time"]["joint_1"]) == {"p5", "p50", "p95", "max"}
    assert (out / "histograms.png").read_bytes()[:4] == b"\x89PNG"


def test_each_row_is_its_own_plant(short: rled.Scenario, reference: bytes) -> None:
    """Row 5 re-simulated by hand from its own parameters gives its own metrics.

    The row comes from a compiled batch, the re-run from the reference path: they agree
    to the solvers' tolerance, not to the last digit (a batch shares its step sizes).
    """
    lines = reference.decode().splitlines()
    cols, row = lines[0].split(","), [float(v) for v in lines[6].split(",")]
    d = short.plant.drives
    ka = np.array(row[1:3])
    plant = rled.Plant(
        robot=short.plant.robot,
        drives=rled.Drives(
            torque_constant=ka,
            resistance=np.array(row[3:5]),
            inductance=np.array(row[5:7]),
            rotor_inertia=d.rotor_inertia,
            gear_ratio=d.gear_ratio,
        ),
    )
    traj = rled.simulate(
        plant,
        short.controller,
        short.initial_state,
        duration=20.0,
        output_interval=0.1,
        solver=short.solver,
    )
    m = rled.metrics(traj, short.controller.q_desired)
    np.testing.assert_allclose(row[cols.index("peak_current_1")], m.peak_current[0], rtol=1e-6)
    np.testing.assert_allclose(row[cols.index("settling_time_2")], m.settling_time[1])


def test_a_sample_whose_peaks_rest_on_the_samples_says_so(
    short: rled.Scenario,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """On LSODA with its peak re-integrations denied all but one step (as in
    test_peaks), every sample's first interval keeps its samples: its row counts the
    intervals, summary.json the samples, and ``rled montecarlo`` warns; on RODAS5P, whose
    observer resolves every peak, none."""
    from rled.sim import compiled

    lsoda = replace(short, duration=0.5, solver=replace(short.solver, method="LSODA"))
    monkeypatch.setattr(compiled, "REFINE_STEPS", 1)
    runs = {}
    for name, sc in (("lsoda", lsoda), ("rodas5p", replace(lsoda, solver=short.solver))):
        runs[name] = montecarlo(sc, samples=4, seed=3, out=tmp_path / name, workers=1)
        lines = (tmp_path / name / "samples.csv").read_text().splitlines()
        cols = lines[0].split(",")
        lost = [int(line.split(",")[cols.index("peaks_unresolved")]) for line in lines[1:]]
        assert all(k > 0 for k in lost) if name == "lsoda" else lost == [0] * 4
    assert runs["lsoda"].summary["counts"]["peaks_unresolved"] == 4  # type: ignore[index]
    assert runs["rodas5p"].summary["counts"]["peaks_unresolved"] == 0  # type: ignore[index]
    text = SHORT.replace("duration = 20.0", 'duration = 0.5\nmethod = "LSODA"')
    (tmp_path / "s.toml").write_text(text)
    argv = [
        "montecarlo",
        str(tmp_path / "s.toml"),
        "--samples",
        "4",
        "--workers",
        "1",
        "--out",
        str(tmp_path / "cli"),
    ]
    assert main(argv) == 0
    assert "the peaks of 4 sample(s) rest on the output samples" in capsys.readouterr().err


def test_interrupt_and_resume_lose_and_duplicate_nothing(
    short: rled.Scenario, tmp_path: Path, reference: bytes
) -> None:
    def stop_after_first_chunk(done: int, total: int) -> None:
        if done >= 10:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        montecarlo(
            short, samples=12, seed=3, out=tmp_path, workers=1, progress=stop_after_first_chunk
        )
    partial = (tmp_path / "samples.csv").read_bytes()
    assert partial.count(b"\n") == 11 and reference.startswith(partial)
    # a crash in the middle of a write leaves a cut row: resume drops it
    with open(tmp_path / "samples.csv", "ab") as f:
        f.write(b"10,0.57,0.3")
    montecarlo(short, samples=12, seed=3, out=tmp_path, resume=True, workers=1)
    assert (tmp_path / "samples.csv").read_bytes() == reference


@pytest.fixture(scope="module")
def interrupted(short: rled.Scenario, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder of the reference run (seed 3, 12 samples) interrupted after its first
    chunk: its run.json is the one a resume checks."""
    out = tmp_path_factory.mktemp("interrupted")

    def stop(done: int, total: int) -> None:
        if done >= 5:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        montecarlo(short, samples=12, seed=3, out=out, workers=1, progress=stop)
    return out


def _edited(rows: list[str], edit: str, at: int) -> list[str]:
    """``rows`` (each ending in a newline) with one edit at row ``at`` (wrapped)."""
    if not rows or edit == "none":
        return rows
    k = at % len(rows)
    cells = rows[k].rstrip("\n").split(",")
    if edit == "duplicate":
        return [*rows[: k + 1], rows[k], *rows[k + 1 :]]
    if edit == "delete":
        return rows[:k] + rows[k + 1 :]
    if edit == "blank":
        return [*rows[:k], "\n", *rows[k:]]
    if edit == "extra field":
        return [*rows[:k], rows[k].rstrip("\n") + ",0\n", *rows[k + 1 :]]
    cells[1] = {
        "nan": "nan",
        "digit": cells[1][:-1] + str((int(cells[1][-1]) + 1) % 10),
        "empty": "",
    }[edit]
    return [*rows[:k], ",".join(cells) + "\n", *rows[k + 1 :]]


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    rows=st.integers(0, 12),
    cut=st.integers(0, 60),
    edit=st.sampled_from(
        ["none", "duplicate", "delete", "blank", "extra field", "nan", "digit", "empty"]
    ),
    at=st.integers(0, 11),
)
def test_a_resume_holds_exactly_its_seeds_samples_or_refuses_in_one_line(
    short: rled.Scenario,
    reference: bytes,
    interrupted: Path,
    tmp_path_factory: pytest.TempPathFactory,
    rows: int,
    cut: int,
    edit: str,
    at: int,
) -> None:
    """A folder as an interruption leaves it (the first ``rows`` rows, and a row cut
    ``cut`` characters in), then edited as a person or a bad copy might: ``--resume``
    either completes exactly the seed's 12 samples (the uninterrupted run's bytes) or
    refuses in one line; it refuses exactly where the rows are not a prefix of the
    seed's own (issue 48: a duplicated, deleted, blank or ``nan`` row had been trusted
    by its line count)."""
    lines = reference.decode().splitlines(keepends=True)
    body = _edited(lines[1 : 1 + rows], edit, at)
    tail = lines[1 + rows][: min(cut, len(lines[1 + rows]) - 1)] if rows < 12 else ""
    out = tmp_path_factory.mktemp("resume")
    shutil.copy(interrupted / "run.json", out / "run.json")
    (out / "samples.csv").write_text("".join([lines[0], *body, tail]))
    prefix = "".join(body) == "".join(lines[1 : 1 + len(body)])
    if prefix:
        montecarlo(short, samples=12, seed=3, out=out, resume=True, workers=1)
        assert (out / "samples.csv").read_bytes() == reference
    else:
        with pytest.raises(rled.ParameterError, match="not sample") as err:
            montecarlo(short, samples=12, seed=3, out=out, resume=True, workers=1)
        assert "\n" not in str(err.value)


def test_dask_cluster_gives_the_local_result(
    short: rled.Scenario, tmp_path: Path, reference: bytes
) -> None:
    from dask.distributed import LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        montecarlo(short, samples=12, seed=3, out=tmp_path, scheduler=cluster.scheduler_address)
    assert (tmp_path / "samples.csv").read_bytes() == reference


def test_refuses_to_mix_runs(short: rled.Scenario, tmp_path: Path) -> None:
    montecarlo(short, samples=2, seed=1, out=tmp_path, workers=1)
    with pytest.raises(rled.ParameterError, match=r"already holds samples\.csv; pass --resume"):
        montecarlo(short, samples=2, seed=1, out=tmp_path, workers=1)
    with pytest.raises(rled.ParameterError, match="holds the rows of another scenario, seed"):
        montecarlo(short, samples=2, seed=2, out=tmp_path, resume=True, workers=1)
    other = replace(short, solver=replace(short.solver, solver="reference"))
    with pytest.raises(rled.ParameterError, match="sample count or solver"):
        montecarlo(other, samples=2, seed=1, out=tmp_path, resume=True, workers=1)


def test_reference_path_gives_the_same_rows_to_solver_tolerance(
    short: rled.Scenario, tmp_path: Path, reference: bytes
) -> None:
    """The plain SciPy path (one run per sample) agrees with the compiled batches."""
    other = replace(short, solver=replace(short.solver, solver="reference"))
    montecarlo(other, samples=12, seed=3, out=tmp_path, workers=1)
    ours = np.loadtxt(tmp_path / "samples.csv", delimiter=",", skiprows=1)
    theirs = np.loadtxt(reference.decode().splitlines()[1:], delimiter=",")
    np.testing.assert_array_equal(ours[:, :7], theirs[:, :7])  # same draws
    # the peak currents (columns 13-14): the reference path refines them between its
    # 0.1 s output samples, within 2.2e-5 of the true peak here (against a 1 µs Radau
    # grid), where RODAS, on its own steps, is within 1e-8
    peaks = [13, 14]
    rest = [k for k in range(7, ours.shape[1]) if k not in peaks]
    np.testing.assert_allclose(ours[:, rest], theirs[:, rest], rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(ours[:, peaks], theirs[:, peaks], rtol=5e-5)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--samples", "0"], "argument --samples: expected an integer from 1 to 10,000,000"),
        (["--samples", "-5"], "argument --samples: expected an integer from 1"),
        (
            ["--samples", "2", "--scheduler", "tcp://127.0.0.1:9"],
            "--scheduler tcp://127.0.0.1:9: cannot connect",
        ),
        (["--samples", "2", "--seed", "-1"], "argument --seed: expected an integer from 0"),
    ],
)
def test_cli_bad_arguments(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    path = tmp_path / "short.toml"
    path.write_text(SHORT)
    assert main(["montecarlo", str(path), "--out", str(tmp_path / "o"), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err


def test_cli_needs_uncertainty(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "certain.toml"
    path.write_text(SHORT.replace("motors = 0.10", "motors = 0.0"))
    assert main(["montecarlo", str(path), "--samples", "3", "--out", str(tmp_path / "o")]) == 2
    assert "montecarlo needs an uncertainty box" in capsys.readouterr().err


def test_robot_uncertainty_is_sampled(tmp_path: Path) -> None:
    sc = rled.parse_scenario(SHORT.replace("robot = 0.0", "robot = 0.05"))
    names = [p.name for p in uncertain_parameters(sc)]
    assert "robot.masses[2]" in names and "robot.com[1]" in names
    run = montecarlo(sc, samples=2, seed=0, out=tmp_path, workers=1)
    assert run.samples == 2


def test_a_limited_loop_runs_one_sample_a_block(short: rled.Scenario) -> None:
    """A drive limit switches the loop; stacked, every plant of a block would take the
    smallest step any of them needs (issue 48: 20 current-limited samples ran over
    300 s, silent). Such a loop runs one sample a block, so its progress moves per
    sample; a smooth one keeps its stacked blocks."""
    from rled.analysis.montecarlo.runner import blocks_of

    todo = [(k, np.zeros(1)) for k in range(12)]
    limited = replace(short, plant=replace(short.plant, current_limit=np.array([20.0, 20.0])))
    assert [len(b) for b in blocks_of(limited, todo)] == [1] * 12
    assert [len(b) for b in blocks_of(short, todo)] == [5, 5, 2]  # BATCH = 5 in this module
