"""
Choosing a law
==============

``rled compare`` runs Proposition 1 and the controllers the paper builds on (PD, PD + g,
PID, PI²D, adaptive PD, and laws that measure current: a cascade, Tarn's law, adaptive
backstepping) on the same plant, in the scenario's loop, with a chatter detector on u and
i. ``rled montecarlo`` draws plants in the uncertainty box and reports the spread.

This page compares Proposition 1 with PID (which needs no current sensor either) on
the nominal Section 4 plant, and draws 24 plants; the
comparison page (:doc:`/explanation/comparison`) gives the full, tuned comparison over the
box and the commands that reproduce it. Add the laws that measure current with
``--controllers proposition1,pid,cascade,tarn,backstepping``; ``rled compare --tune``
holds every law to one supply and current rating.
"""

# %%
from pathlib import Path
from tempfile import mkdtemp

import matplotlib.image as mpimg
import matplotlib.pyplot as plt

from rled.cli import main

work = Path(mkdtemp())
main(
    [
        "compare",
        "paper",
        "--controllers",
        "proposition1,pid",
        "--out",
        str(work / "compare"),
    ]
)

fig, ax = plt.subplots(figsize=(10, 10))
ax.imshow(mpimg.imread(work / "compare" / "comparison.png"))
ax.set_axis_off()
plt.show()

# %%
# Robustness of Proposition 1 over the ±10 % motor box, 24 plants.
main(["montecarlo", "paper", "--samples", "24", "--seed", "1", "--out", str(work / "mc")])
