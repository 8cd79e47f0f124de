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
# The two laws on the nominal plant, from the same state (``rled compare paper
# --controllers proposition1,pid`` runs the same and writes ``comparison.png``).
from pathlib import Path
from tempfile import mkdtemp

import matplotlib.pyplot as plt

import rled
from rled.cli import main

work = Path(mkdtemp())
sc = rled.load_scenario("paper")
fig, axes = plt.subplots(1, 2, figsize=(10, 3.5), layout="constrained")
for kind in ("proposition1", "pid"):
    run = sc.simulate(sc.regulator(kind))
    m = rled.metrics(run, sc.controller.q_desired)
    print(
        f"{kind:>12}: 2 % settling {m.settling_time.round(2)} s, "
        f"peak |u| {m.peak_voltage.round(1)} V, peak |i| {m.peak_current.round(1)} A"
    )
    for j, ax in enumerate(axes):
        ax.plot(run.t, run.q[:, j], label=kind)
for j, ax in enumerate(axes):
    ax.axhline(sc.controller.q_desired[j], color="k", linestyle=":", label="q_d")
    ax.set(xlabel="t [s]", ylabel=f"q{j + 1} [rad]")
    ax.legend()
plt.show()

# %%
# Robustness of Proposition 1 over the ±10 % motor box, 24 plants (the command's
# summary; its files go to a temporary folder here).
import contextlib
import io

out = io.StringIO()
with contextlib.redirect_stdout(out):
    main(["montecarlo", "paper", "--samples", "24", "--seed", "1", "--out", str(work / "mc")])
print("\n".join(line for line in out.getvalue().splitlines() if not line.startswith("wrote")))
