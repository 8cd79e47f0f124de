"""
Reproduce Section 4
===================

The paper's Section 4: the two-link arm of its eq. (33), driven by two brushed DC motors,
regulated by Proposition 1 with the paper's gains from q(0) = 0 to q_d = (π/4, π/8). The
embedded scenario ``paper`` holds it; ``rled run`` runs it from the command line.
"""

# %%
# Load the scenario and look at what it holds.

import rled

sc = rled.load_scenario("paper")
print(sc.title)
print("q_d =", sc.controller.q_desired, "rad")
print("K_P =", sc.controller.KP, " K_D =", sc.controller.KD, " K_V =", sc.controller.KV)
print("epsilon =", sc.controller.epsilon)

# %%
# Simulate the closed loop, eq. (1)-(2) under (8)-(9), for the scenario's 50 s.
traj = rled.simulate(
    sc.plant,
    sc.controller,
    sc.initial_state,
    duration=sc.duration,
    output_interval=sc.output_interval,
    solver=sc.solver,
)
print(traj.stats.solver, traj.stats.integrator, traj.stats.kernel)

# %%
# The metrics are properties of the simulated signal: the 2 % settling time is the last
# crossing of the band by the interpolant between samples, and the peak voltages and currents
# are found between the output samples too.
m = rled.metrics(traj, sc.controller.q_desired)
print("final error [rad]:", m.final_error)
print("settling time [s]:", m.settling_time)
print("peak |u| [V]:", m.peak_voltage)
print("peak |i| [A]:", m.peak_current)

# %%
# The paper's Fig. 1: both joints reach their set points. The currents spike in the
# first milliseconds (the electrical time constant L/R is a few ms): the plotted output
# samples, 10 ms apart, show joint 1 near 34 A, while the true peak between them, which
# ``metrics`` reports above, is 44 A.
import matplotlib.pyplot as plt

fig, ax = plt.subplots(1, 2, figsize=(9, 3.2), layout="constrained")
for j in range(2):
    ax[0].plot(traj.t, traj.q[:, j], label=f"q{j + 1}")
    ax[0].axhline(sc.controller.q_desired[j], ls=":", c="k")
    ax[1].plot(traj.t, traj.current[:, j], label=f"i{j + 1}")
ax[0].set(xlabel="t [s]", ylabel="q [rad]", title="positions")
ax[1].set(xlabel="t [s]", ylabel="i [A]", title="armature currents", xlim=(0, 0.2))
ax[0].legend()
ax[1].legend()
plt.show()

# %%
# The same run from the command line writes ``trajectory.csv``, ``summary.json``,
# ``figure.png`` and a manifest (see :doc:`/reference/files`)::
#
#     rled run --out rled-out/paper
