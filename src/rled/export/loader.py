"""Running a compiled regulator in rled's loop (software in the loop), and building one.

:class:`CompiledRegulator` loads any shared library with the interface that
:mod:`rled.export.c_code` generates (``NAME_init/reset/step`` and the metadata
functions) through :mod:`ctypes` and is a :class:`~rled.control.protocol.
DiscreteController`: :func:`rled.simulate` runs it in the zero-order-hold loop, with
rled's plant between samples, so the code that will run on the board (hand edits
included) is what is checked.
"""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np

from rled.core.errors import ParameterError, RLEDError, SimulationError
from rled.core.validation import FloatArray

#: The most joints, and state bytes, a loaded regulator may declare (a generated one
#: for six joints needs under 1 kB).
MAX_JOINTS = 64
MAX_STATE_BYTES = 2**24
#: Flags the generated code must compile with, warning-free (the export issue's bar).
STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2")


def compile_library(source: Path, library: Path, *, compiler: str = "cc") -> Path:
    """Compile one C file into a shared library with :data:`STRICT_FLAGS`.

    Parameters
    ----------
    source : Path
        The ``.c`` file (its header beside it).
    library : Path
        The ``.so`` to write.
    compiler : str
        The C compiler (the machine's ``cc`` by default).

    Raises
    ------
    RLEDError
        No compiler, or it failed (its first error line is quoted).
    """
    if shutil.which(compiler) is None:
        raise RLEDError(f"no C compiler {compiler!r} on this machine (needed to build {source})")
    cmd = [compiler, *STRICT_FLAGS, "-shared", "-fPIC", "-o", str(library), str(source)]
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        first = (done.stderr.strip().splitlines() or ["no message"])[0]
        raise RLEDError(f"{compiler} failed on {source}: {first}")
    return library


#: Steps of a foreign library's trial run in a child process (:func:`_probe`).
PROBE_STEPS = 1000

#: A foreign library's init and its first :data:`PROBE_STEPS` steps, made in a child
#: process (ctypes only) so that a crash there is reported, not rled's own death by
#: signal: every input zero first, then a sweep of positions and rates (a sine of
#: 0.5 rad and 2 rad/s, in counts where the library takes counts), a reset halfway.
_PROBE = """
import ctypes, math, sys
path, name, n, real, counts, size, steps = sys.argv[1], sys.argv[2], *map(int, sys.argv[3:])
lib = ctypes.CDLL(path)
state = ctypes.create_string_buffer(size)
number = ctypes.c_double if real == 8 else ctypes.c_float
q = (ctypes.c_int64 * n)() if counts else (number * n)()
dq, u = (number * n)(), (number * n)()
getattr(lib, name + "_init")(state)
step, reset = getattr(lib, name + "_step"), getattr(lib, name + "_reset")
for k in range(steps):
    if k == steps // 2:
        reset(state)
    for j in range(n):
        s = math.sin(0.01 * k + j) if k else 0.0
        q[j] = int(1000 * s) if counts else 0.5 * s
        dq[j] = 2.0 * s
    print(k, flush=True)
    step(state, q, dq, u)
"""


def _probe(path: Path, name: str, n: int, real: int, counts: bool, size: int) -> None:
    """Call the library's ``init`` and its first :data:`PROBE_STEPS` steps in a child
    process (:data:`_PROBE`).

    Raises
    ------
    ParameterError
        The child died by a signal (a segmentation fault in ``step``) or failed.
    """
    import signal
    import sys

    args = [
        str(path.resolve()),
        name,
        str(n),
        str(real),
        str(int(counts)),
        str(size),
        str(PROBE_STEPS),
    ]
    try:
        done = subprocess.run([sys.executable, "-c", _PROBE, *args], capture_output=True,
                              text=True, timeout=60, check=False)  # fmt: skip
    except subprocess.TimeoutExpired:
        raise ParameterError(
            f"--controller-lib {str(path)!r}: {name}_step did not return within 60 s of its "
            "first call"
        ) from None
    if done.returncode < 0:
        sig = signal.Signals(-done.returncode).name
        calls = done.stdout.split()
        which = (
            "first call, with every input zero"
            if len(calls) <= 1
            else (f"call {len(calls)} of a trial run of {PROBE_STEPS}")
        )
        raise ParameterError(
            f"--controller-lib {str(path)!r}: {name}_step crashed ({sig}) on its {which}; "
            "rled did not run it in its own process"
        )
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no message"])[-1]
        raise ParameterError(f"--controller-lib {str(path)!r}: its first call failed ({last})")


class CompiledRegulator:
    """A compiled ``step`` function of the generated interface, as a discrete controller.

    Parameters
    ----------
    library : str or Path
        The shared library.
    prefix : str, optional
        Its C prefix (default: the file's stem without a leading ``lib``).
    resolution : ndarray, shape (n,), optional
        Link-side encoder resolution [rad per count], needed when the library takes
        encoder counts: a measured position q is passed as round(q / resolution).
    """

    def __init__(
        self, library: str | Path, *, prefix: str | None = None,
        resolution: FloatArray | None = None,
    ) -> None:  # fmt: skip
        path = Path(library)
        name = prefix if prefix is not None else path.stem.removeprefix("lib")
        try:
            lib = ctypes.CDLL(str(path.resolve()))
            functions = {
                f: getattr(lib, f"{name}_{f}")
                for f in (
                    "init",
                    "reset",
                    "step",
                    "state_size",
                    "real_size",
                    "uses_counts",
                    "sample_time",
                    "joints",
                )
            }
        except (OSError, AttributeError) as exc:
            raise ParameterError(
                f"--controller-lib {str(path)!r}: not a regulator library with prefix "
                f"{name!r} ({exc})"
            ) from None
        for f in ("init", "reset"):
            functions[f].argtypes = [ctypes.c_void_p]
            functions[f].restype = None
        functions["step"].argtypes = [ctypes.c_void_p] * 4
        functions["step"].restype = None
        functions["state_size"].restype = ctypes.c_size_t
        functions["sample_time"].restype = ctypes.c_double
        self._f = functions
        self._name = name
        where = f"--controller-lib {str(path)!r}"
        self._n = int(functions["joints"]())
        if not 1 <= self._n <= MAX_JOINTS:
            raise ParameterError(
                f"{where}: {name}_joints() must be from 1 to {MAX_JOINTS}; got {self._n}"
            )
        real = int(functions["real_size"]())
        if real not in (4, 8):
            raise ParameterError(
                f"{where}: {name}_real_size() must be 4 (float) or 8 (double); got {real}"
            )
        self._dtype = {4: np.float32, 8: np.float64}[real]
        uses = int(functions["uses_counts"]())
        if uses not in (0, 1):
            raise ParameterError(f"{where}: {name}_uses_counts() must be 0 or 1; got {uses}")
        self._counts = bool(uses)
        period = float(functions["sample_time"]())
        if not (math.isfinite(period) and period > 0.0):
            raise ParameterError(
                f"{where}: {name}_sample_time() must be a positive number of seconds; "
                f"got {period!r}"
            )
        size = int(functions["state_size"]())
        if not 0 < size <= MAX_STATE_BYTES:
            raise ParameterError(
                f"{where}: {name}_state_size() must be from 1 to {MAX_STATE_BYTES:,} bytes; "
                f"got {size:,}"
            )
        if self._counts and resolution is None:
            raise ParameterError(
                f"--controller-lib {str(path)!r} takes encoder counts: the scenario needs "
                "[sensors] counts_per_revolution"
            )
        self._resolution = None if resolution is None else np.asarray(resolution, float)
        _probe(path, name, self._n, real, self._counts, size)
        self.sample_time = period
        digest = getattr(lib, f"{name}_scenario_sha256", None)  # rled 0.1's exports have none
        if digest is not None:
            digest.restype = ctypes.c_char_p
        text = digest() if digest is not None else None
        #: The digest of the scenario the library was exported from (None: not recorded).
        self.scenario_sha256 = text.decode(errors="replace") if text else None
        self._state = ctypes.create_string_buffer(size)
        self._q = np.zeros(self._n, np.int64 if self._counts else self._dtype)
        self._dq = np.zeros(self._n, self._dtype)
        self._u = np.zeros(self._n, self._dtype)
        self._out = np.zeros(self._n)
        functions["init"](self._state)

    @property
    def n(self) -> int:
        """Number of joints the library drives."""
        return self._n

    @property
    def precision(self) -> str:
        """ "double" or "single"."""
        return "double" if self._dtype == np.float64 else "single"

    def reset(self) -> None:
        """``NAME_reset``."""
        self._f["reset"](self._state)

    def step(self, q: FloatArray, dq: FloatArray) -> FloatArray:
        """u_k [V] from the library's ``NAME_step``; returns an internal buffer (n,).

        Parameters
        ----------
        q : ndarray, shape (n,)
            Measured positions [rad] (converted to counts for a counts library).
        dq : ndarray, shape (n,)
            Measured rates [rad/s].
        """
        if self._resolution is not None and self._counts:
            self._q[:] = np.rint(q / self._resolution)
        else:
            self._q[:] = q
        self._dq[:] = dq
        self._f["step"](self._state, self._q.ctypes.data, self._dq.ctypes.data, self._u.ctypes.data)
        if not np.all(np.isfinite(self._u)):  # not the plant's fault: say whose it is
            raise SimulationError(
                f"the compiled regulator's {self._name}_step returned a non-finite voltage "
                f"{self._u.tolist()} for q = {np.asarray(q).tolist()}"
            )
        self._out[:] = self._u
        return self._out

    def recorded_states(self) -> Mapping[str, FloatArray]:
        """None: the library's state is its own."""
        return MappingProxyType({})
