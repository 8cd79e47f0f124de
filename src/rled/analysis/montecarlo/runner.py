"""Monte Carlo robustness over the scenario's uncertainty box (``rled montecarlo``).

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
  mix runs.  On the compiled path a block of samples is one stacked system whose step
  sizes all its plants share, so a sample's last digits depend on its block; blocks are
  fixed by the sample index, so the same seed still gives the same file.
* ``summary.json``, ``histograms.png``: written when every sample is on disk.

Execution: in this process, on local worker processes, or as chunked tasks on a Dask
distributed cluster (``scheduler``); chunks are written in order whatever finishes
first, so the same seed gives the same ``samples.csv`` in every mode.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from rled.model.drives import Drives
from rled.core.errors import ParameterError, RLEDError, SimulationError
from rled.sim.trajectory import Metrics, atomic_write, batch_metrics, metrics
from rled.model.robots.planar2 import PlanarTwoLink
from rled.io.scenario.build import Scenario
from rled.sim.compiled import run_batch
from rled.core.validation import FloatArray

#: Samples per task (a row block written at once) on the reference path.
CHUNK = 10
#: Samples per task on the compiled path: one stacked batch (measured per run on one
#: core: 25-50 fastest, 100 about 10 % and 400 about 50 % slower, the shared step size
#: being the smallest any plant of the batch needs).
BATCH = 50


@dataclass(frozen=True)
class Parameter:
    """One uncertain parameter: scenario table, key, joint (0-based), nominal, half-width."""

    table: str
    key: str
    joint: int
    nominal: float
    half_width: float

    @property
    def name(self) -> str:
        """Scenario name with a 1-based joint index, e.g. ``motors.resistance[1]``."""
        return f"{self.table}.{self.key}[{self.joint + 1}]"


def uncertain_parameters(sc: Scenario) -> list[Parameter]:
    """The parameters the box varies, in a fixed order.

    Raises
    ------
    ParameterError
        The scenario has no uncertainty, or robot uncertainty on a robot model whose
        parameters cannot be varied here.
    """
    out = []
    n = sc.plant.n
    d = sc.plant.drives
    if sc.uncertainty.motors > 0:
        for key in ("torque_constant", "resistance", "inductance"):
            out += [
                Parameter("motors", key, j, float(getattr(d, key)[j]), sc.uncertainty.motors)
                for j in range(n)
            ]
    if sc.uncertainty.robot > 0:
        robot = sc.plant.robot
        if not isinstance(robot, PlanarTwoLink):
            raise ParameterError("uncertainty.robot sampling needs robot.model = 'planar2'")
        for key in ("masses", "com", "inertias"):
            out += [
                Parameter("robot", key, j, float(getattr(robot, key)[j]), sc.uncertainty.robot)
                for j in range(n)
            ]
    if not out:
        raise ParameterError(
            "montecarlo needs an uncertainty box: uncertainty.motors or uncertainty.robot "
            "must be above 0; got both 0"
        )
    return out


def draw(params: Sequence[Parameter], samples: int, seed: int) -> FloatArray:
    """All parameter values, shape (samples, len(params)), uniform in the box."""
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1.0, 1.0, size=(samples, len(params)))
    nominal = np.array([p.nominal for p in params])
    width = np.array([p.half_width for p in params])
    return np.asarray(nominal * (1.0 + width * u))


def sample_scenario(sc: Scenario, params: Sequence[Parameter], values: FloatArray) -> Scenario:
    """``sc`` with one sample's parameter values in its plant."""
    d, robot = sc.plant.drives, sc.plant.robot
    fields: dict[str, dict[str, FloatArray]] = {"motors": {}, "robot": {}}
    for p, v in zip(params, values, strict=True):
        table = fields[p.table]
        if p.key not in table:
            source = d if p.table == "motors" else robot
            table[p.key] = np.array(getattr(source, p.key), dtype=float)
        table[p.key][p.joint] = v
    m = fields["motors"]
    ka = m.get("torque_constant", d.torque_constant)
    drives = Drives(
        torque_constant=ka,
        resistance=m.get("resistance", d.resistance),
        inductance=m.get("inductance", d.inductance),
        rotor_inertia=d.rotor_inertia,
        gear_ratio=d.gear_ratio,
        back_emf_constant=d.back_emf_constant * ka / d.torque_constant,
    )
    if fields["robot"]:
        robot = replace(robot, **fields["robot"])  # type: ignore[type-var]
    return replace(sc, plant=replace(sc.plant, robot=robot, drives=drives))


def header(sc: Scenario, params: Sequence[Parameter]) -> list[str]:
    """Column names of ``samples.csv``."""
    cols = ["sample", *(p.name for p in params)]
    for key in ("final_error", "settling_time", "peak_voltage", "peak_current"):
        cols += [f"{key}_{j + 1}" for j in range(sc.plant.n)]
    return [*cols, "converged"]


def _row(index: int, values: FloatArray, m: Metrics | None, n: int) -> str:
    """One CSV line (with its newline) for sample ``index``; ``m`` None: the run failed."""
    if m is None:
        results, converged = np.full(4 * n, math.nan), False
    else:
        results = np.concatenate((m.final_error, m.settling_time, m.peak_voltage, m.peak_current))
        converged = m.converged
    cells = [
        str(index),
        *(format(float(v), ".17g") for v in values),
        *(format(float(v), ".17g") for v in results),
        str(int(converged)),
    ]
    return ",".join(cells) + "\n"


def _batched(sc: Scenario) -> bool:
    """Whether the samples run as one compiled batch (continuous Proposition 1)."""
    return sc.solver.solver == "compiled" and sc.kind == "proposition1" and sc.sample_time is None


def run_chunk(
    sc: Scenario, params: Sequence[Parameter], block: Sequence[tuple[int, FloatArray]]
) -> str:
    """CSV lines of a block of samples (the unit of work for workers and Dask).

    On the compiled path the block is one stacked batch (:func:`rled.sim.compiled.
    run_batch`) whose metrics are computed together; otherwise each sample runs alone.
    """
    samples = [sample_scenario(sc, params, v) for _, v in block]
    q_d = sc.controller.q_desired
    outcomes: list[Metrics | None]
    if _batched(sc):
        batch = run_batch(
            [s.plant for s in samples],
            [sc.controller] * len(samples),
            sc.initial_state,
            duration=sc.duration,
            output_interval=sc.output_interval,
            options=sc.solver,
        )
        found = batch_metrics(batch.t, batch.block(1), batch.block(0), batch.voltage, q_d)
        outcomes = [None if e is not None else m for e, m in zip(batch.errors, found, strict=True)]
    else:
        outcomes = []
        for s in samples:
            try:
                outcomes.append(metrics(s.simulate(), q_d))
            except SimulationError:
                outcomes.append(None)
    n = sc.plant.n
    return "".join(_row(k, v, m, n) for (k, v), m in zip(block, outcomes, strict=True))


@dataclass(frozen=True)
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
) -> MonteCarloRun:
    """Run (or complete, with ``resume``) an N-sample Monte Carlo of ``sc`` (module doc).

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
    for name, value, low in (
        ("--samples", samples, 1),
        ("--seed", seed, 0),
        ("workers", workers, 1),
    ):
        if isinstance(value, bool) or not isinstance(value, int) or value < low:
            word = "positive" if low == 1 else "non-negative"
            raise ParameterError(f"{name} must be a {word} integer; got {value!r}")
    params = uncertain_parameters(sc)
    values = draw(params, samples, seed)
    out = Path(out)
    csv, meta_path = out / "samples.csv", out / "run.json"
    meta = {
        "scenario": sc.name,
        "scenario_sha256": _digest(sc),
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
                f"--resume: {csv} was written by another scenario, seed, "
                "sample count or solver; choose another --out"
            )
        done = _finished_rows(csv, cols)
    else:
        text = json.dumps(meta, indent=2) + "\n"
        atomic_write(meta_path, lambda f: f.write(text))
        atomic_write(csv, lambda f: f.write(",".join(cols) + "\n"))
    todo = [(k, values[k]) for k in range(done, samples)]
    chunk = BATCH if _batched(sc) else CHUNK
    blocks = [todo[i : i + chunk] for i in range(0, len(todo), chunk)]
    if progress is not None:
        progress(done, samples)
    for lines in _execute(sc, params, blocks, scheduler, workers):
        with open(csv, "a", encoding="utf-8") as f:
            f.write(lines)
            f.flush()
            os.fsync(f.fileno())
        done += lines.count("\n")
        if progress is not None:
            progress(done, samples)
    cols, data = _load(csv)
    summary = _summarise(cols, data, sc.plant.n)
    text = json.dumps(summary, indent=2) + "\n"
    atomic_write(out / "summary.json", lambda f: f.write(text))
    _histograms(cols, data, sc.plant.n, out / "histograms.png")
    counts = summary["counts"]
    assert isinstance(counts, dict)
    return MonteCarloRun(
        folder=out, samples=samples, converged=int(counts["converged"]), summary=summary
    )


def _digest(sc: Scenario) -> str:
    text = json.dumps(sc.document, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _finished_rows(csv: Path, cols: list[str]) -> int:
    """Count the complete rows, dropping a row cut short by a crash (no newline)."""
    raw = csv.read_bytes()
    if not raw.endswith(b"\n"):
        raw = raw[: raw.rfind(b"\n") + 1]
        with open(csv, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
    lines = raw.decode().splitlines()
    if not lines or lines[0] != ",".join(cols):
        raise ParameterError(f"--resume: {csv} has another header; choose another --out")
    return len(lines) - 1


def _execute(
    sc: Scenario,
    params: Sequence[Parameter],
    blocks: list[list[tuple[int, FloatArray]]],
    scheduler: str | None,
    workers: int,
) -> Iterator[str]:
    """Results of every block, in block order."""
    if scheduler is not None:
        yield from _execute_dask(sc, params, blocks, scheduler)
    elif workers > 1:
        pool = ProcessPoolExecutor(max_workers=workers)
        try:
            yield from pool.map(run_chunk, [sc] * len(blocks), [params] * len(blocks), blocks)
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    else:
        for block in blocks:
            yield run_chunk(sc, params, block)


def _execute_dask(
    sc: Scenario,
    params: Sequence[Parameter],
    blocks: list[list[tuple[int, FloatArray]]],
    address: str,
) -> Iterator[str]:
    try:
        from dask.distributed import Client
    except ImportError:
        raise RLEDError("--scheduler needs dask.distributed: pip install 'rled[dask]'") from None
    try:
        client = Client(address, timeout=5)
    except (OSError, TimeoutError, ValueError) as exc:
        raise RLEDError(f"--scheduler {address}: cannot connect ({exc})") from None
    try:
        scenario = client.scatter(sc, broadcast=True)
        futures = client.map(
            run_chunk, [scenario] * len(blocks), [params] * len(blocks), blocks, pure=False
        )
        for fut in futures:
            yield fut.result()
    finally:
        client.close()


def _load(csv: Path) -> tuple[list[str], FloatArray]:
    with open(csv, encoding="utf-8") as f:
        cols = f.readline().strip().split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    return cols, data


def _summarise(cols: list[str], data: FloatArray, n: int) -> dict[str, object]:
    conv = data[:, cols.index("converged")] == 1
    out: dict[str, object] = {
        "counts": {
            "samples": int(data.shape[0]),
            "converged": int(conv.sum()),
            "not_converged": int((~conv).sum()),
        }
    }
    for key in ("settling_time", "peak_voltage", "peak_current", "final_error"):
        per_joint = {}
        for j in range(n):
            col = data[:, cols.index(f"{key}_{j + 1}")]
            col = col[np.isfinite(col)]
            per_joint[f"joint_{j + 1}"] = (
                {
                    "p5": float(np.percentile(col, 5)),
                    "p50": float(np.percentile(col, 50)),
                    "p95": float(np.percentile(col, 95)),
                    "max": float(col.max()),
                }
                if col.size
                else None
            )
        out[key] = per_joint
    return out


def _histograms(cols: list[str], data: FloatArray, n: int, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 3.0 * n), layout="constrained")
    axes = fig.subplots(n, 3, squeeze=False)
    for j in range(n):
        for ax, key, unit in zip(
            axes[j], ("settling_time", "peak_voltage", "peak_current"), ("s", "V", "A"), strict=True
        ):
            col = data[:, cols.index(f"{key}_{j + 1}")]
            # one filled step artist instead of 30 bar patches: measured 1.4x faster to draw
            counts, edges = np.histogram(col[np.isfinite(col)], bins=30)
            ax.stairs(counts, edges, fill=True)
            ax.set_xlabel(f"{key.replace('_', ' ')} joint {j + 1} [{unit}]")
            ax.grid(True, alpha=0.3)
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=100), binary=True)
