"""
To the controller board
=======================

``rled export`` writes the scenario's sampled regulator (Proposition 1 at
``controller.sample_time``, with its Tustin filter, integrator and limits) as C99 for a
controller board. Software in the loop: compile it into a shared library with the machine's
C compiler and let ``rled run --controller-lib`` call it at every sample, with rled's plant
between samples.
"""

# %%
# The Section 4 scenario, sampled at 1 ms (one key: ``controller.sample_time``), 5 s long
# on this page to keep the build short.
import contextlib
import io
import shutil
import subprocess
from pathlib import Path
from tempfile import mkdtemp

import rled
from rled.cli import main

work = Path(mkdtemp())


def quietly(*args: str) -> int:
    """A command, its output shown with this page's folder left out of its paths."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = main(list(args))
    print(out.getvalue().replace(f"{work}/", "").rstrip())
    return status


text = rled.embedded_scenarios()["paper"]
text = text.replace("[controller]\n", "[controller]\nsample_time = 0.001\n")
text = text.replace("duration = 50.0", "duration = 5.0")
(work / "sampled.toml").write_text(text)
quietly("export", str(work / "sampled.toml"), "--prefix", "arm", "--out", str(work / "c"))
print(sorted(p.name for p in (work / "c").iterdir()))
print((work / "c" / "arm.h").read_text()[:1500])

# %%
# Build it as a shared library (any C99 compiler; the board's cross-compiler on hardware)
# and run it in the loop, then run rled's own sampled regulator on the same scenario.
cc = shutil.which("cc") or shutil.which("gcc")
if cc is None:
    raise SystemExit("this tutorial needs a C compiler (cc or gcc) for its last step")
lib = work / "libarm.so"
sources = [str(work / "c" / "arm.c")]
subprocess.run([cc, "-O2", "-std=c99", "-shared", "-fPIC", "-o", str(lib), *sources], check=True)
quietly("run", str(work / "sampled.toml"), "--controller-lib", str(lib), "--out", str(work / "sil"))
quietly("run", str(work / "sampled.toml"), "--out", str(work / "own"))

# %%
# The two runs, read back from their ``trajectory.csv`` (10 significant digits): the C
# regulator in the loop and rled's own. They agree to the file's precision (the export
# page gives 6.6e-13 rad in memory). 5 s is the start of the step: the paper's gains
# settle in 16.5 s.
import matplotlib.pyplot as plt
import numpy as np

sil = np.genfromtxt(work / "sil" / "trajectory.csv", delimiter=",", names=True)
own = np.genfromtxt(work / "own" / "trajectory.csv", delimiter=",", names=True)
gap = max(np.max(np.abs(sil[f"q{j}"] - own[f"q{j}"])) for j in (1, 2))
print(f"largest |q_C - q_rled| in the two files: {gap:.2e} rad")
fig, ax = plt.subplots(figsize=(7, 3.2), layout="constrained")
for j in (1, 2):
    ax.plot(own["t"], own[f"q{j}"], label=f"q{j}, rled's regulator")
    ax.plot(sil["t"], sil[f"q{j}"], "--", label=f"q{j}, exported C in the loop")
ax.set(xlabel="t [s]", ylabel="q [rad]", title="software in the loop, T = 1 ms")
ax.legend()
plt.show()
