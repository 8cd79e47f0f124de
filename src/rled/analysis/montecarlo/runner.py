"""Monte Carlo robustness over the scenario's uncertainty box (``rled montecarlo``).

Sampling is in :mod:`.sampling`, the files in :mod:`.store`; this module runs the blocks.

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

Execution: in this process, on local worker processes, or as chunked tasks on a Dask
distributed cluster (``scheduler``); chunks are written in order whatever finishes
first, so the same seed gives the same ``samples.csv`` in every mode.
"""

from __future__ import annotations

import json
import multiprocessing
import signal
from collections.abc import Callable, Generator, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rled.analysis.metrics import SETTLING_BAND, Metrics, from_rows, metrics
from rled.analysis.montecarlo.sampling import Parameter, draw, sample_plant, uncertain_parameters
from rled.analysis.montecarlo.store import (
    append_rows,
    finished_rows,
    header,
    histograms,
    load,
    row,
    summarise,
)
from rled.core.errors import MissingDependencyError, ParameterError, RLEDError, SimulationError
from rled.core.validation import FloatArray, integer
from rled.io.files import atomic_write, claim, json_file, write_set
from rled.io.plots import figure_files
from rled.io.scenario import Scenario
from rled.sim.plan import plan

#: Samples per task (a row block written at once) on the reference path.
CHUNK = 10
#: Samples per task on the compiled path: one stacked batch (measured per run on one
#: core: 25-50 fastest, 100 about 10 % and 400 about 50 % slower, the shared step size
#: being the smallest any plant of the batch needs).
BATCH = 50


def run_chunk(
    sc: Scenario, params: Sequence[Parameter], block: Sequence[tuple[int, FloatArray]]
) -> str:
    """CSV lines of a block of samples (the unit of work for workers and Dask).

    The block runs through :meth:`rled.io.scenario.Scenario.summarise_plants`: on RODAS
    each loop is reduced to its metrics inside the kernel as soon as it is integrated;
    otherwise the block is simulated (one stacked LSODA system on the compiled path, one
    run after another off it) and the metrics are computed on its samples.

    Parameters
    ----------
    sc : Scenario
        The scenario (nominal plant, regulator, settings).
    params : sequence of Parameter
        The sampled parameters.
    block : sequence of (int, ndarray)
        Sample indices and their parameter values.
    """
    plants = [sample_plant(sc.plant, params, v) for _, v in block]
    found = sc.summarise_plants(plants, band=SETTLING_BAND)
    ran = from_rows(found.rows, (found.peak_voltage, found.peak_current))
    outcomes = [None if e is not None else m for e, m in zip(found.errors, ran, strict=True)]
    n = sc.plant.n
    return "".join(row(k, v, m, n) for (k, v), m in zip(block, outcomes, strict=True))


#: The run's own record in its folder (what --resume checks against).
META = "run.json"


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
    client = _connect(scheduler) if scheduler is not None else None  # fail before any file
    try:
        out = Path(out)
        csv, done, blocks = _prepare(sc, params, values, seed, samples, out, resume)
    except BaseException:
        if client is not None:
            client.close()
        raise
    if progress is not None:
        progress(done, samples)
    results = _execute(sc, params, blocks, client, workers)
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


def _execute(
    sc: Scenario,
    params: Sequence[Parameter],
    blocks: list[list[tuple[int, FloatArray]]],
    client: Any,
    workers: int,
) -> Generator[str, None, None]:
    """Results of every block, in block order (on the Dask ``client`` when given)."""
    if client is not None:
        yield from _execute_dask(sc, params, blocks, client)
    elif workers > 1:
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_interrupts)
        # futures submitted by hand, not pool.map: on an interrupt map cancels the pending
        # ones, and once the workers are killed CPython 3.11's manager thread sets
        # BrokenProcessPool on every pending future, raising InvalidStateError (a
        # traceback on stderr) on the cancelled ones.  Uncancelled, they just break.
        futures = [pool.submit(run_chunk, sc, params, block) for block in blocks]
        try:
            for future in futures:
                yield future.result()
        except BaseException:  # Ctrl-C, or the caller stopped early: stop the workers now
            pool.shutdown(wait=False)
            for child in multiprocessing.active_children():
                child.terminate()
            raise
        pool.shutdown(wait=True)
    else:
        for block in blocks:
            yield run_chunk(sc, params, block)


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
        done = finished_rows(csv, cols)
    else:
        text = json.dumps(meta, indent=2) + "\n"
        atomic_write(meta_path, lambda f: f.write(text))
        atomic_write(csv, lambda f: f.write(",".join(cols) + "\n"))
    todo = [(k, values[k]) for k in range(done, samples)]
    stacked = plan([sc.plant], [sc.law()], sc.solver, sensors=sc.sensors).kind == "compiled"
    chunk = BATCH if stacked else CHUNK
    blocks = [todo[i : i + chunk] for i in range(0, len(todo), chunk)]
    return csv, done, blocks


def _ignore_interrupts() -> None:
    """Workers leave Ctrl-C to the parent, which stops them (no traceback from each)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _connect(address: str) -> Any:
    """A Dask client of the scheduler at ``address``, before any file is written."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise MissingDependencyError(
            "--scheduler needs dask.distributed: pip install 'rled[dask]'", package="dask"
        ) from None
    try:
        return Client(address, timeout=5)
    except (OSError, TimeoutError, ValueError) as exc:
        raise RLEDError(f"--scheduler {address}: cannot connect ({exc})") from None


def _execute_dask(
    sc: Scenario,
    params: Sequence[Parameter],
    blocks: list[list[tuple[int, FloatArray]]],
    client: Any,
) -> Iterator[str]:
    try:
        scenario = client.scatter(sc, broadcast=True)
        futures = client.map(
            run_chunk, [scenario] * len(blocks), [params] * len(blocks), blocks, pure=False
        )
        for fut in futures:
            yield fut.result()
    finally:
        client.close()
