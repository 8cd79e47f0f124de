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
from collections.abc import Callable, Mapping, Sequence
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


def _staged(path: Path, dump: Callable[[IO[Any]], Any], binary: bool) -> Path:
    """``dump`` into a temporary file beside ``path`` (synced, with the umask's mode);
    the temporary file's path.  A fault removes it and raises one RLEDError line."""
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
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise RLEDError(f"{path}: cannot write the file ({exc.strerror or exc})") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return Path(tmp)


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
    tmp = _staged(path, dump, binary)
    try:
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise RLEDError(f"{path}: cannot write the file ({exc.strerror or exc})") from None


def text_file(text: str) -> tuple[Callable[[IO[Any]], Any], bool]:
    """``text`` as one file of an output set (:func:`write_set`): (dump, binary).

    Parameters
    ----------
    text : str
        The file's content.
    """
    return (lambda f: f.write(text)), False


def json_file(doc: Any) -> tuple[Callable[[IO[Any]], Any], bool]:
    """``doc`` as one file of an output set: JSON, indented, NaN and infinities as null
    (:func:`json_ready`).

    Parameters
    ----------
    doc : Any
        The document.
    """
    return text_file(json.dumps(json_ready(doc), indent=2) + "\n")


#: The file in an output folder that names the set of files one command wrote there.
MANIFEST = "manifest.json"

#: What a set's file is made of: name → (dump, binary), as for :func:`atomic_write`.
Files = Mapping[str, tuple[Callable[[IO[Any]], Any], bool]]


#: A Monte Carlo's own record in its folder, written before its first row
#: (:mod:`rled.io.montecarlo`).
MONTECARLO_RECORD = "run.json"


def owner(folder: Path) -> str | None:
    """The command whose set of files ``folder`` holds (its manifest's ``command``; a
    manifest of an earlier rled without one is ``run``'s; no manifest but a Monte
    Carlo's record, an interrupted ``montecarlo``'s), or None.

    Parameters
    ----------
    folder : Path
        An output folder.
    """
    doc = _manifest(folder)
    if doc is None:  # an interrupted Monte Carlo has its record and rows, no manifest yet
        return "montecarlo" if (folder / MONTECARLO_RECORD).is_file() else None
    return str(doc.get("command", "run"))


def claim(folder: Path, command: str) -> None:
    """Refuse an output folder that holds another command's set of files.

    Parameters
    ----------
    folder : Path
        The ``--out`` folder.
    command : str
        The command about to write there.

    Raises
    ------
    RLEDError
        ``folder`` holds the files of another command (``rled run`` and ``rled
        montecarlo`` would each overwrite the other's ``summary.json``).
    """
    found = owner(folder)
    if found is not None and found != command:
        raise RLEDError(
            f"--out {folder}: the folder holds the files of 'rled {found}'; choose another "
            f"folder for 'rled {command}'"
        )


def write_set(
    folder: Path,
    files: Files,
    about: Mapping[str, Any] | None,
    *,
    command: str,
    kept: Sequence[str] = (),
) -> list[Path]:
    """Write one command's files so that a folder holds one whole set or none.

    Every file is first written to a temporary file beside its target (this is where
    the time and the faults are: a figure, a full disk, Ctrl-C); a fault removes them
    all and leaves the folder as it was.  Then the previous set goes (its manifest
    first, and each file it listed that this set does not write: an old
    ``figure.svg`` after ``--format png``), the new files are renamed into place, and
    :data:`MANIFEST` is written last, naming the command, ``about`` and the SHA-256 of
    each file.  A folder without a manifest holds no complete set.

    Parameters
    ----------
    folder : Path
        The output folder (it exists).
    files : Mapping[str, (callable, bool)]
        File name (relative to ``folder``) → (dump, binary).
    about : Mapping[str, Any] or None
        What the manifest says of the run (scenario, digest, ...); ``None`` writes no
        manifest (a set of files beside others, ``rled identify``'s), the files still
        appearing together.
    command : str
        The command (``run``, ``frontier``, ...); a folder with another's set is refused.
    kept : sequence of str
        Files of the set already in the folder, written as they ran (a Monte Carlo's
        ``samples.csv``): named in the manifest with their digests, not removed.

    Returns
    -------
    list of Path
        The files written, the manifest last.
    """
    if about is not None:
        claim(folder, command)
    staged: dict[str, Path] = {}
    target = folder
    try:
        for name, (dump, binary) in files.items():
            staged[name] = _staged(folder / name, dump, binary)
        digests = {n: _sha256(tmp) for n, tmp in staged.items()}
        digests |= {n: _sha256(folder / n) for n in kept}
        if about is not None:
            old = _listed(folder)
            (folder / MANIFEST).unlink(missing_ok=True)
            for name in old - set(files) - set(kept):
                target = folder / name
                target.unlink(missing_ok=True)
        for name, tmp in staged.items():
            target = folder / name
            os.replace(tmp, target)
    except OSError as exc:
        raise RLEDError(f"{target}: cannot write the file ({exc.strerror or exc})") from None
    finally:
        for tmp in staged.values():
            tmp.unlink(missing_ok=True)
    written = [folder / name for name in [*kept, *files]]
    if about is not None:
        text = json.dumps({"command": command, **about, "files": digests}, indent=2) + "\n"
        atomic_write(folder / MANIFEST, lambda f: f.write(text))
        written.append(folder / MANIFEST)
    return written


def _sha256(path: Path) -> str:
    """The file's SHA-256, read in 1 MiB blocks (a Monte Carlo's samples.csv can be GBs)."""
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(2**20), b""):
            digest.update(block)
    return digest.hexdigest()


def _manifest(folder: Path) -> dict[str, Any] | None:
    """The folder's manifest as a mapping, or None (absent, unreadable, not an object)."""
    try:
        doc = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def _listed(folder: Path) -> set[str]:
    """The files the folder's manifest names (none without one)."""
    listed = (_manifest(folder) or {}).get("files", {})
    return {k for k in listed if isinstance(k, str) and "/" not in k and k != MANIFEST}
