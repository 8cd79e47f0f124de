"""A Monte Carlo's folder (``rled montecarlo``, ``rled compare --samples``): the run over
the scenario's uncertainty box, its rows on disk as they come, resume, summary and
figures.

Sampling is :mod:`rled.analysis.montecarlo.sampling`'s, the blocks run in
:mod:`rled.analysis.montecarlo.runner`; this module writes.
Every uncertain physical parameter is drawn uniformly and independently in its box:
K_a, R, L of each joint for ``[uncertainty] motors`` (K_e follows K_a, the
power-conservation fact) and, for ``[uncertainty] robot``, each link's mass,
centre-of-mass distance and inertia.  All N draws come from one generator seeded with
``seed`` before anything runs, so a sample's parameters do not depend on chunking,
workers, interruption or resumption.  Each sample runs the scenario's own regulator
and simulation settings on its plant.

Files in the output folder:

* ``samples.csv``: one row per sample, in sample order, columns ``sample``, each
  parameter under its scenario name with a 1-based joint index
  (``motors.resistance[1]``), then ``final_error_j``, ``settling_time_j``,
  ``peak_voltage_j``, ``peak_current_j`` for each joint j, then ``converged``.  Rows are
  appended whole (one write, flushed and synced, per chunk); a row cut short by a
  crash is dropped on resume, so no half-written row is ever used.
* ``run.json``: scenario digest, seed, N and solver path, so ``--resume`` refuses to
  mix runs.  Under LSODA a compiled block of samples is one stacked system whose step
  sizes all its plants share, so a sample's last digits depend on its block (under
  RODAS every plant has its own steps); blocks are fixed by the sample index, so the
  same seed still gives the same file.
* ``summary.json``, ``histograms.png``: written when every sample is on disk.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rled.analysis.metrics import Metrics, metrics
from rled.analysis.montecarlo.runner import blocks_of, connect, execute
from rled.analysis.montecarlo.sampling import Parameter, draw, uncertain_parameters
from rled.analysis.montecarlo.store import header, summarise
from rled.core.errors import ParameterError, RLEDError, SimulationError
from rled.core.validation import FloatArray, integer
from rled.io.files import MONTECARLO_RECORD, atomic_write, claim, json_file, write_set
from rled.io.plots import figure_files, histogram_figure
from rled.sim.scenario import Scenario

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from rled.control.protocol import Controller


#: The run's own record in its folder (what --resume checks against).
META = MONTECARLO_RECORD


@dataclass(frozen=True, kw_only=True)
class MonteCarloRun:
    """What a finished run left in its folder."""

    folder: Path
    samples: int
    converged: int
    summary: dict[str, object]


def montecarlo(
    sc: Scenario,
    *,
    samples: int,
    seed: int,
    out: Path,
    resume: bool = False,
    scheduler: str | None = None,
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
    formats: Sequence[str] = ("png",),
) -> MonteCarloRun:
    """Run (or complete, with ``resume``) an N-sample Monte Carlo of ``sc`` (module doc);
    ``formats`` are those of ``histograms`` (:data:`rled.io.plots.FORMATS`).

    Raises
    ------
    ParameterError
        Bad N, seed or workers; no uncertainty; an existing folder without ``resume``, or
        one written by another scenario, seed or N.
    RLEDError
        The Dask scheduler cannot be reached.
    KeyboardInterrupt
        Passed on after every finished chunk is safely on disk.
    """
    integer("--samples", samples)
    integer("--seed", seed, low=0)
    integer("workers", workers)
    params = uncertain_parameters(sc)
    values = draw(params, samples, seed)
    client = connect(scheduler) if scheduler is not None else None  # fail before any file
    try:
        out = Path(out)
        csv, done, blocks = _prepare(sc, params, values, seed, samples, out, resume)
    except BaseException:
        if client is not None:
            client.close()
        raise
    if progress is not None:
        progress(done, samples)
    results = execute(sc, params, blocks, client, workers)
    try:
        for lines in results:
            append_rows(csv, lines)
            done += lines.count("\n")
            if progress is not None:
                progress(done, samples)
    finally:
        results.close()  # stops the workers at once after Ctrl-C or a fault
    cols, data = load(csv)
    summary = summarise(cols, data, sc.plant.n)
    try:  # the nominal plant's run, marked on the histograms
        nominal: Metrics | None = metrics(sc.simulate(), sc.controller.q_desired)
    except SimulationError:  # a law that fails on it too (its samples say so)
        nominal = None
    title = f"{sc.title}: {samples} plants of the box ({sc.uncertainty.describe()})"
    fig = histograms(cols, data, sc.plant.n, nominal, title)
    files = {"summary.json": json_file(summary), **figure_files(fig, "histograms", formats)}
    about = {"scenario": sc.name, "scenario_sha256": sc.digest(), "samples": samples,
             "seed": seed}  # fmt: skip
    write_set(out, files, about, command="montecarlo", kept=(csv.name, META))
    counts = summary["counts"]
    assert isinstance(counts, dict)
    return MonteCarloRun(
        folder=out, samples=samples, converged=int(counts["converged"]), summary=summary
    )


def _prepare(
    sc: Scenario,
    params: Sequence[Parameter],
    values: FloatArray,
    seed: int,
    samples: int,
    out: Path,
    resume: bool,
) -> tuple[Path, int, list[list[tuple[int, FloatArray]]]]:
    """The folder made or checked for a resume: ``samples.csv``, the rows already there,
    and the blocks still to run."""
    csv, meta_path = out / "samples.csv", out / META
    meta = {
        "scenario": sc.name,
        "scenario_sha256": sc.digest(),
        "seed": seed,
        "samples": samples,
        "solver": sc.solver.solver,
        "parameters": [p.name for p in params],
    }
    cols = header(sc, params)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError(f"--out {out}: cannot create the folder ({exc.strerror})") from None
    claim(out, "montecarlo")  # not another command's folder (run's summary.json)
    done = 0
    if csv.exists():
        if not resume:
            raise ParameterError(
                f"--out {out} already holds samples.csv; pass --resume to "
                "complete it, or choose another --out"
            )
        old = json.loads(meta_path.read_text()) if meta_path.exists() else None
        if old != meta:
            raise ParameterError(
                f"{csv} holds the rows of another scenario, seed, "
                "sample count or solver; choose another --out"
            )
        done = finished_rows(csv, cols, values)
    else:
        text = json.dumps(meta, indent=2) + "\n"
        atomic_write(meta_path, lambda f: f.write(text))
        atomic_write(csv, lambda f: f.write(",".join(cols) + "\n"))
    todo = [(k, values[k]) for k in range(done, samples)]
    return csv, done, blocks_of(sc, todo)


def append_rows(csv: Path, lines: str) -> None:
    """Append whole rows, synced; on a fault (a full disk) cut the file back to where it
    was, so no half row is ever left, and raise one line naming the file.

    Parameters
    ----------
    csv : Path
        ``samples.csv``.
    lines : str
        Complete rows, each ending in a newline.
    """
    size = csv.stat().st_size
    try:
        with open(csv, "a", encoding="utf-8") as f:
            f.write(lines)
            f.flush()
            os.fsync(f.fileno())
    except OSError as exc:
        with open(csv, "r+b") as f:
            f.truncate(size)
        raise RLEDError(
            f"{csv}: cannot append rows ({exc.strerror or exc}); every row before is kept, "
            "rerun with --resume once there is room"
        ) from None


def finished_rows(csv: Path, cols: list[str], values: FloatArray) -> int:
    """Count the complete rows, dropping a row cut short by a crash (no newline), and
    check that they are this run's: row k is sample k, with the seed's own draws of
    ``values[k]`` to the digit, a number in every result cell, 0 or 1 in ``converged``.

    Parameters
    ----------
    csv : Path
        ``samples.csv``.
    cols : list of str
        Its header.
    values : ndarray, shape (N, p)
        The seed's draws of every sample's parameters.

    Raises
    ------
    ParameterError
        Another header, or a row that is not the sample its place says (a row edited,
        repeated, removed or added after it was written): one line naming it.
    """
    raw = csv.read_bytes()
    if not raw.endswith(b"\n"):
        raw = raw[: raw.rfind(b"\n") + 1]
        with open(csv, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
    try:
        lines = raw.decode().split("\n")[:-1]
    except UnicodeDecodeError:
        raise ParameterError(f"{csv} is not a text file; choose another --out") from None
    if not lines or lines[0] != ",".join(cols):
        raise ParameterError(f"{csv} has another header; choose another --out")
    for k, line in enumerate(lines[1:]):
        why = _not_sample(line, k, cols, values)
        if why:
            raise ParameterError(
                f"{csv}, line {k + 2}: not sample {k} of this run ({why}): the file was "
                f"changed after it was written; choose another --out, or delete line "
                f"{k + 2} and every line after it and pass --resume to run them again"
            )
    return len(lines) - 1


def _not_sample(line: str, k: int, cols: list[str], values: FloatArray) -> str:
    """Why ``line`` is not sample ``k``'s row (:func:`rled.analysis.montecarlo.store.row`),
    or ''."""
    if k >= values.shape[0]:
        return f"the run has {values.shape[0]} samples"
    cells = line.split(",")
    if len(cells) != len(cols):
        return f"{len(cells)} fields, the header has {len(cols)}"
    if cells[0] != str(k):
        return f"its sample column reads {cells[0]!r}"
    p = values.shape[1]
    drawn = [format(float(v), ".17g") for v in values[k]]
    for name, cell, want in zip(cols[1 : 1 + p], cells[1 : 1 + p], drawn, strict=True):
        if cell != want:
            return f"{name} reads {cell!r}, the seed drew {want}"
    for name, cell in zip(cols[1 + p : -2], cells[1 + p : -2], strict=True):
        try:
            float(cell)
        except ValueError:
            return f"{name} reads {cell!r}, not a number"
    if not cells[-2].isdigit():
        return f"peaks_unresolved reads {cells[-2]!r}, not a count"
    if cells[-1] not in ("0", "1"):
        return f"converged reads {cells[-1]!r}, not 0 or 1"
    return ""


def load(csv: Path) -> tuple[list[str], FloatArray]:
    with open(csv, encoding="utf-8") as f:
        cols = f.readline().strip().split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    return cols, data


def histograms(
    cols: list[str], data: FloatArray, n: int, nominal: Metrics | None, title: str
) -> Figure:
    """The histograms figure of ``samples.csv`` (settling time, peak |u|, peak |i| of
    each joint), the nominal plant's values and the percentiles marked.

    Parameters
    ----------
    cols : list of str
        The header.
    data : ndarray, shape (N, len(cols))
        The rows.
    n : int
        Joints.
    nominal : Metrics or None
        The nominal plant's run (``None``: it failed, nothing is marked).
    title : str
        What was sampled.
    """
    columns, marks = {}, {}
    for j in range(n):
        for key, unit in (("settling_time", "s"), ("peak_voltage", "V"), ("peak_current", "A")):
            label = f"{key.replace('_', ' ')}, joint {j + 1} [{unit}]"
            columns[label] = data[:, cols.index(f"{key}_{j + 1}")]
            nom = np.full(n, np.nan) if nominal is None else getattr(nominal, key)
            if np.isfinite(nom[j]):
                marks[label] = float(nom[j])
    return histogram_figure(columns, marks, title=title)


def robustness(
    sc: Scenario,
    kinds: Sequence[str],
    *,
    samples: int,
    seed: int,
    out: Path,
    workers: int = 1,
    progress: Callable[[str, int, int], None] | None = None,
    laws: Mapping[str, Controller] | None = None,
) -> dict[str, MonteCarloRun]:
    """How each law degrades over the scenario's box: a Monte Carlo of ``samples``
    plants per law (:func:`rled.analysis.montecarlo.runner.montecarlo`), every law
    designed for the nominal plant (or given in ``laws``: tuned gains) and run in
    continuous time; the plants are the same for every law (one seed).  Each law's run
    goes to ``out/<kind>/`` and is resumed there if it was cut short (never with other
    gains: they enter the scenario's digest, which the resume checks).

    Parameters
    ----------
    sc : Scenario
        The scenario and its ``[uncertainty]`` box.
    kinds : sequence of str
        Controller kinds.
    samples : int
        Plants per law.
    seed : int
        Seed of the draws.
    out : Path
        Folder of the per-law runs.
    workers : int
        Worker processes.
    progress : callable, optional
        ``progress(kind, done, total)``.
    laws : mapping of str to Controller, optional
        Per kind, the continuous law to run instead of the design (tuned gains).
    """
    runs = {}
    for kind in kinds:
        law = replace(sc, kind=kind, sample_time=None, sensors=None,
                      tuned=(laws or {}).get(kind))  # fmt: skip
        runs[kind] = montecarlo(
            law, samples=samples, seed=seed, out=out / kind, resume=True, workers=workers,
            progress=None if progress is None else partial(progress, kind),
        )  # fmt: skip
    return runs
