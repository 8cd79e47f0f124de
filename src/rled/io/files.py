"""Files of a run: ``trajectory.csv``, ``summary.json``, and atomic writes.

Files are written atomically (a temporary file in the same folder, then
``os.replace``), so an interrupted run never leaves a half-written file.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from rled.analysis.metrics import Metrics, summary_dict
from rled.core.errors import RLEDError
from rled.core.validation import FloatArray
from rled.sim.trajectory import Trajectory


def csv_columns(
    traj: Trajectory, extra: Mapping[str, FloatArray] | None = None
) -> tuple[list[str], FloatArray]:
    """Header and data of ``trajectory.csv``.

    Columns: ``t, q1..qn, dq1..dqn, i1..in, u1..un``, then ``theta_hat1..theta_hatm``
    when the controller adapts parameters, then the ``extra`` series (each shape (T,))
    under their own names (``W``, ``dW``, ``bound27`` with ``rled run --lyapunov``).
    """
    n = traj.n
    names = ["t"]
    blocks: list[FloatArray] = [traj.t[:, None]]
    for prefix, arr in (("q", traj.q), ("dq", traj.dq), ("i", traj.current), ("u", traj.voltage)):
        names += [f"{prefix}{j + 1}" for j in range(n)]
        blocks.append(arr)
    if "theta_hat" in traj.controller_states:
        arr = traj.controller_states["theta_hat"]
        names += [f"theta_hat{j + 1}" for j in range(arr.shape[1])]
        blocks.append(arr)
    for key, series in (extra or {}).items():
        names.append(key)
        blocks.append(np.asarray(series)[:, None])
    return names, np.hstack(blocks)


def write_trajectory(
    traj: Trajectory, f: IO[str], extra: Mapping[str, FloatArray] | None = None
) -> None:
    """``trajectory.csv`` (SI units, q in rad; see :func:`csv_columns`) into ``f``.

    Parameters
    ----------
    traj : Trajectory
        The run.
    f : file
        An open text file.
    extra : Mapping[str, ndarray], optional
        More columns, each shape (T,).
    """
    names, data = csv_columns(traj, extra)
    f.write(",".join(names) + "\n")
    np.savetxt(f, data, delimiter=",", fmt="%.10g")


def write_metrics(m: Metrics, f: IO[str]) -> None:
    """``summary.json`` into ``f``.

    Parameters
    ----------
    m : Metrics
        The run's metrics.
    f : file
        An open text file.
    """
    f.write(json.dumps(summary_dict(m), indent=2) + "\n")


def file_mode() -> int:
    """The mode a new file gets under this process's umask (0o666 & ~umask), as any
    tool's ``open`` would give it; ``tempfile.mkstemp`` alone would give 0600."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def json_ready(value: Any) -> Any:
    """``value`` with every inf and NaN made ``None`` (JSON has neither), through dicts,
    lists and numpy arrays.

    Parameters
    ----------
    value : Any
        A JSON-like structure.
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    return value


def atomic_write(path: Path, dump: Callable[[IO[Any]], Any], *, binary: bool = False) -> None:
    """Call ``dump(file)`` on a temporary file next to ``path``, then rename it into place.

    The file gets the mode the umask gives (:func:`file_mode`).  A fault (a read-only
    folder, a full disk) leaves no temporary file behind and raises one
    :class:`~rled.core.errors.RLEDError` line that names the path.

    Parameters
    ----------
    path : Path
        The file to write.
    dump : callable
        Writes the content to the open file it is given.
    binary : bool
        Open the temporary file in binary mode (for images).
    """
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise RLEDError(f"{path}: cannot write the file ({exc.strerror})") from None
    try:
        with os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", newline="") as f:
            dump(f)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, file_mode())
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise RLEDError(f"{path}: cannot write the file ({exc.strerror or exc})") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


#: Files a run writes into its folder, and the manifest that names them as one run.
RUN_FILES = ("trajectory.csv", "summary.json", "figure.png")
MANIFEST = "manifest.json"


def write_run(
    folder: Path,
    files: Mapping[str, tuple[Callable[[IO[Any]], Any], bool]],
    about: Mapping[str, Any],
) -> None:
    """Write one run's files so that a folder never passes off two runs as one.

    The old manifest goes first and every run file of :data:`RUN_FILES` this run does not
    write (an old ``figure.png`` after ``--no-figure``); then each file is written
    atomically; then :data:`MANIFEST`, which names the run (``about``) and the SHA-256 of
    each file.  A run that fails or is interrupted part way leaves no manifest, and files
    that disagree with the manifest are not of that run.

    Parameters
    ----------
    folder : Path
        The run's folder (it exists).
    files : Mapping[str, (callable, bool)]
        File name → (dump, binary) as for :func:`atomic_write`.
    about : Mapping[str, Any]
        What the manifest says of the run (scenario, digest, solver, time).
    """
    manifest = folder / MANIFEST
    try:
        manifest.unlink(missing_ok=True)
        for name in RUN_FILES:
            if name not in files:
                (folder / name).unlink(missing_ok=True)
    except OSError as exc:
        raise RLEDError(
            f"{folder}: cannot replace the earlier run's files ({exc.strerror})"
        ) from None
    digests = {}
    for name, (dump, binary) in files.items():
        atomic_write(folder / name, dump, binary=binary)
        digests[name] = hashlib.sha256((folder / name).read_bytes()).hexdigest()
    text = json.dumps({**about, "files": digests}, indent=2) + "\n"
    atomic_write(manifest, lambda f: f.write(text))
