"""
Your own arm: from a URDF to certified gains
============================================

A scenario names the robot (here a URDF, read by Pinocchio), its motors, the regulator's
gains and the uncertainty box. ``rled check`` evaluates every condition of Proposition 1
over that box with outward rounding; ``rled tune`` searches for gains that satisfy them all
and settle fastest; ``rled frontier`` shows what the certificate costs as the box widens.

The embedded ``paper-urdf`` scenario is the Section 4 arm written as a URDF. For your arm,
copy it (``rled scenario paper-urdf > my.toml``), point ``robot.path`` at your URDF and put
your motors' datasheet values under ``[motors]``.
"""

# %%
# The scenario, as ``rled scenario paper-urdf`` prints it: its robot and motor tables.
import contextlib
import io
import json
import tomllib
from pathlib import Path
from tempfile import mkdtemp

from rled.cli import main

work = Path(mkdtemp())


def run(*args: str) -> tuple[int, str]:
    """A command, its exit status and what it printed."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = main(list(args))
    return status, out.getvalue()


_, text = run("scenario", "paper-urdf")
doc = tomllib.loads(text)
print("robot:", doc["robot"]["model"], Path(doc["robot"]["path"]).name)
print("motors:", {k: doc["motors"][k] for k in ("torque_constant", "resistance", "inductance")})
print("uncertainty:", doc["uncertainty"])

# %%
# Every condition over the ±10 % motor box, read back from ``--json``. The paper's gains
# fail (28b) on this box (a computed result: the paper says they pass); the exit status
# is 1.
status, out = run("check", "paper-urdf", "--json")
report = json.loads(out)
print("exit status:", status)
print("all conditions hold:", report["all_hold"])
print("failing:", [c["id"] for c in report["conditions"] if not c["holds"]])

# %%
# A short search for certified gains. This page runs 60 generations to keep the build
# short; the default (300) finds faster gains. The paper's own gains are not certified
# on this box, so certified gains may well be slower than them: the price of the proof.
# The written scenario is checked again.
status, out = run("tune", "paper-urdf", "--generations", "60", "--out", str(work / "tuned.toml"))
for line in out.splitlines():
    if "2% settling" in line or line.startswith(("original", "tuned")):
        print(line)
status, out = run("check", str(work / "tuned.toml"), "--json")
print(f"tuned gains, all conditions hold: {json.loads(out)['all_hold']} (exit {status})")

# %%
# What the certificate costs: the largest certifiable ε and the certified settling time
# against the half-width of the motor box (two widths here; give more with
# ``--uncertainty 0,0.02,0.05,0.1``). The command also writes ``frontier.png``; here the
# points of its ``frontier.json`` are drawn.
run("frontier", "paper", "--uncertainty", "0,0.05", "--out", str(work / "frontier"))
points = json.loads((work / "frontier" / "frontier.json").read_text())["points"]

import matplotlib.pyplot as plt

fig, (left, right) = plt.subplots(1, 2, figsize=(10, 3.5), layout="constrained")
delta = [100 * p["delta"] for p in points]
left.plot(delta, [p["max_epsilon"] for p in points], "o-")
left.set(xlabel="motor box half-width [%]", ylabel="largest certifiable ε [1/s]")
right.plot(delta, [p["settling"] for p in points], "o-")
right.set(xlabel="motor box half-width [%]", ylabel="certified gains' settling [s]")
for p in points:
    print(f"±{100 * p['delta']:.0f} %: ε cap {p['max_epsilon']:.3f} 1/s, "
          f"settling {p['settling']:.2f} s")  # fmt: skip
plt.show()
