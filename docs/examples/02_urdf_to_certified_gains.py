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
# The scenario, as a user copies it.
from pathlib import Path
from tempfile import mkdtemp

from rled.cli import main

work = Path(mkdtemp())
main(["scenario", "paper-urdf"])

# %%
# Every condition over the ±10 % motor box. The paper's gains fail (28b) on this box
# (a computed result: the paper says they pass); the exit status is 1.
status = main(["check", "paper-urdf"])
print("exit status:", status)

# %%
# A short search for certified gains. This page runs 60 generations to keep the build
# short; the default (300) finds faster gains. The written scenario runs as it is.
main(["tune", "paper-urdf", "--generations", "60", "--out", str(work / "tuned.toml")])
print("exit status of check on the tuned scenario:", main(["check", str(work / "tuned.toml")]))

# %%
# What the certificate costs: the largest certifiable ε and the certified settling time
# against the half-width of the motor box (two widths here; give more with
# ``--uncertainty 0,0.02,0.05,0.1``). The figure is ``frontier.png``.
main(["frontier", "paper", "--uncertainty", "0,0.05", "--out", str(work / "frontier")])

import matplotlib.image as mpimg
import matplotlib.pyplot as plt

fig, ax = plt.subplots(figsize=(10, 4.5))
ax.imshow(mpimg.imread(work / "frontier" / "frontier.png"))
ax.set_axis_off()
plt.show()
