"""
From a log to a box
===================

``rled experiment`` designs a multisine voltage table to play on the robot; ``rled
identify`` reads the log that comes back (t, q, u, i) and writes a scenario whose
``[uncertainty]`` is the box the data support, with simultaneous intervals, residual tests
and a warning where the model does not explain the log.

Here the "robot" is the Section 4 arm with motors a few per cent off their datasheet
values, simulated by rled; on hardware you play ``experiment.csv`` through your drive and
log the same columns. The experiment is 6 s long on this page (the default is 20 s).
"""

# %%
# Design the experiment on the nominal scenario (simulated first against the current limit
# and a joint excursion).
import contextlib
import io
from dataclasses import replace
from pathlib import Path
from tempfile import mkdtemp

import numpy as np

import rled
from rled.cli import main
from rled.control.playback import Playback

work = Path(mkdtemp())


def quietly(*args: str) -> int:
    """A command, its output shown with this page's folder left out of its paths."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = main(list(args))
    print(out.getvalue().replace(f"{work}/", "").rstrip())
    return status


quietly("experiment", "paper", "--duration", "6", "--out", str(work / "exp"))
table = np.loadtxt(work / "exp" / "experiment.csv", delimiter=",", skiprows=1)
T = table[1, 0] - table[0, 0]

# %%
# The "real" robot: R 6 % high and L 8 % low on joint 1, K_a 4 % high on joint 2.
paper = rled.load_scenario("paper")
d = paper.plant.drives
true_drives = replace(
    d,
    resistance=d.resistance * [1.06, 1.0],
    inductance=d.inductance * [0.92, 1.0],
    torque_constant=d.torque_constant * [1.0, 1.04],
    back_emf_constant=d.torque_constant * [1.0, 1.04],
)
robot = replace(paper.plant, drives=true_drives)

# %%
# Play the table as a zero-order hold and log t, q, u, i at its rate, with a 4096-count
# encoder on each motor (gear 15) and 10 mA of current noise.
log = rled.simulate(
    robot,
    Playback(voltages=table[:, 1:], sample_time=T),
    paper.initial_state,
    duration=table[-1, 0],
    output_interval=T,
    solver=paper.solver,
)
rng = np.random.default_rng(0)
step = 2 * np.pi / (4096 * 15)
q = np.round(log.q / step) * step
i = log.current + rng.normal(0.0, 0.01, log.current.shape)
header = "t,q1,q2,u1,u2,i1,i2"
np.savetxt(
    work / "log.csv",
    np.column_stack((log.t, q, log.voltage, i)),
    delimiter=",",
    header=header,
    comments="",
)

# %%
# Identify: the report names the estimator, the inter-sample assumption, the residual
# tests and the box it wrote.
quietly("identify", str(work / "log.csv"), "--scenario", "paper", "--out", str(work / "id.toml"))
identified = rled.load_scenario(work / "id.toml")
for kind, true in (("resistance", true_drives.resistance), ("inductance", true_drives.inductance)):
    box = identified.uncertainty.interval(kind, getattr(identified.plant.drives, kind))
    for j, iv in enumerate(box):
        inside = "inside" if float(iv.lo) <= true[j] <= float(iv.hi) else "OUTSIDE"
        print(
            f"{kind}[{j + 1}]: true {true[j]:.6g}, box [{float(iv.lo):.6g}, "
            f"{float(iv.hi):.6g}]: {inside}"
        )

# %%
# ``identify`` also draws its fit: the logged current against the one eq. (1) predicts with
# the identified parameters, and the residuals.
import matplotlib.image as mpimg
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(10, 6))
ax.imshow(mpimg.imread(work / "id-fit.png"))
ax.set_axis_off()
plt.show()

# %%
# The chain goes on: ``rled check`` over the identified box (its verdict, read back from
# ``--json``).
import json

out = io.StringIO()
with contextlib.redirect_stdout(out):
    status = main(["check", str(work / "id.toml"), "--json"])
report = json.loads(out.getvalue())
print("exit status:", status)
print("all conditions hold:", report["all_hold"])
print("failing:", [c["id"] for c in report["conditions"] if not c["holds"]])
