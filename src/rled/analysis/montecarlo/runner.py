"""Running a Monte Carlo's samples: blocks of plants, in this process, on local worker
processes, or as chunked tasks on a Dask distributed cluster; each block returns its
CSV rows (:func:`run_chunk`) and the blocks come back in order whatever finishes first,
so the same seed gives the same rows in every mode.  The files of a run (its folder,
resume, summary and figures) are :mod:`rled.io.montecarlo`'s.
"""

from __future__ import annotations

import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Generator, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from rled.analysis.metrics import SETTLING_BAND, from_rows
from rled.analysis.montecarlo.sampling import Parameter, sample_plant
from rled.analysis.montecarlo.store import (
    row,
)
from rled.core.errors import MissingDependencyError, RLEDError
from rled.core.validation import FloatArray
from rled.sim.plan import plan
from rled.sim.scenario import Scenario


def blocks_of(
    sc: Scenario, todo: list[tuple[int, FloatArray]]
) -> list[list[tuple[int, FloatArray]]]:
    """``todo`` in the blocks the run executes: :data:`BATCH` samples where the loops
    stack on the compiled path, one where a drive limit switches them (a stacked block
    shares its step sizes, and a limiter's switching forces every plant of it to the
    smallest any of them needs), else :data:`CHUNK`.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    todo : list of (int, ndarray)
        Sample indices and values still to run.
    """
    stacked = plan([sc.plant], [sc.law()], sc.solver, sensors=sc.sensors).kind == "compiled"
    limited = bool(np.isfinite(np.concatenate(sc.plant.limits)).any())
    chunk = (1 if limited else BATCH) if stacked else CHUNK
    return [todo[i : i + chunk] for i in range(0, len(todo), chunk)]


#: Samples per task (a row block written at once) on the reference path.
CHUNK = 10
#: Samples per task on the compiled path: one stacked batch (measured per run on one
#: core: 25-50 fastest, 100 about 10 % and 400 about 50 % slower, the shared step size
#: being the smallest any plant of the batch needs).  With a drive limit, one sample a
#: task: 20 samples of paper-fast with a 3.4 A limit took 48 s so, against 100 s as one
#: block (2026-12-25), and the progress moves per sample.
BATCH = 50


def run_chunk(
    sc: Scenario, params: Sequence[Parameter], block: Sequence[tuple[int, FloatArray]]
) -> str:
    """CSV lines of a block of samples (the unit of work for workers and Dask).

    The block runs through :meth:`rled.sim.scenario.Scenario.summarise_plants`: on RODAS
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
    n, lost = sc.plant.n, found.peaks_unresolved
    return "".join(row(k, v, m, n, int(lost[s]))
                   for s, ((k, v), m) in enumerate(zip(block, outcomes, strict=True)))  # fmt: skip


def execute(
    sc: Scenario,
    params: Sequence[Parameter],
    blocks: list[list[tuple[int, FloatArray]]],
    client: Any,
    workers: int,
) -> Generator[str, None, None]:
    """CSV lines of every block (:func:`run_chunk`), in block order: on the Dask
    ``client`` when given, else on ``workers`` local processes, else here.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    params : sequence of Parameter
        The sampled parameters.
    blocks : list of list of (int, ndarray)
        The blocks still to run.
    client : dask.distributed.Client or None
        The cluster (:func:`connect`).
    workers : int
        Local worker processes.
    """
    if client is not None:
        yield from _execute_dask(sc, params, blocks, client)
    elif workers > 1:
        pool = ProcessPoolExecutor(
            max_workers=workers, initializer=_worker_start, initargs=(os.getpid(),)
        )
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


#: Seconds between a worker's checks that its parent is alive.
WATCH_PERIOD = 0.5


def _worker_start(parent: int) -> None:
    """A worker leaves Ctrl-C to its parent, which stops it (no traceback from each), and
    ends when its parent ends, even by SIGKILL or the OOM killer, which give the parent
    no chance to stop it: on Linux the kernel sends it SIGKILL then (prctl
    PR_SET_PDEATHSIG); everywhere, a daemon thread ends it once it is orphaned (its
    parent's pid is no longer ``parent``), at the latest when a compiled block returns
    the interpreter to it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # no prctl: the thread below alone
            pass
    threading.Thread(target=_watch, args=(parent,), daemon=True).start()


#: prctl(2)'s option: the signal a process gets when its parent dies (linux/prctl.h).
PR_SET_PDEATHSIG = 1


def _watch(parent: int) -> None:
    """End this process once it is orphaned (:func:`_worker_start`)."""
    while os.getppid() == parent:
        time.sleep(WATCH_PERIOD)
    os._exit(1)


def connect(address: str) -> Any:
    """A Dask client of the scheduler at ``address``, before any file is written.

    Parameters
    ----------
    address : str
        The scheduler's address (``tcp://host:8786``).
    """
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
