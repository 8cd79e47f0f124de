"""Every law of the registry tuned to one budget over the box (``rled compare --tune``).

A comparison of laws is decided by their gains as much as by the laws.  Here each law's
gains come from the same search, with the same goal and the same limits:

    minimise   the worst 2 % settling time over the plants of the box
    subject to peak |u| ≤ supply, peak |i| ≤ current rating (true peaks, between the
               samples: :mod:`rled.sim.peaks`), and |q(H) − q_d| ≤ tolerance, on every
               plant, within the horizon H.

The search runs the continuous loops on the scenario's plants without their limits
(``rled compare`` then runs the tuned laws in the scenario's own loop, sampled where it
is).  The supply is a constraint on the commanded voltage, not a clip: a law that meets the
budget never reaches its limiter, so it runs in the range its own theory covers (a law
driven into a limiter may settle faster, or chatter; that loop is ``rled compare``'s,
with the scenario's limits).  The current rating is what the driver may deliver; a
candidate that asks more is rejected, not clamped.

**The search**, for each law alike: ``scipy.optimize.differential_evolution`` (seeded,
so deterministic) over the base-10 logarithms of per-joint multipliers of the law's
gains (:func:`searched`: the law's own ``searched``), within [1/spread, spread] of its
gains by the stated procedure of :mod:`rled.control.baselines.torque` (Proposition 1: of
the scenario's gains), the procedure's own gains among the starting population. A gain
that may take either sign (Proposition 1's K̄_D, condition-free once no certificate is
asked) is searched linearly in [−3, 3] × its value. The cost of a candidate over the
search plants is its worst settling time when it meets the budget, else H·(1 + its
largest relative excess over the budget), and 10 H for a run that fails. The search
plants start as the nominal plant and a few seeded corners of the box; after each search
the winner is run on the verification plants (the nominal plant, the box's corners,
seeded random plants), and the plant that breaks its budget worst joins the search
plants for another round (a cutting-plane loop, :attr:`SearchSettings.rounds` at most).
The verdict is the verification's, at tight tolerance, never the search's.

Proposition 1 is tuned twice: by this search, without its certificate, and by
``rled tune`` (:func:`rled.analysis.tune.tune`, the paper's certificate, umax = supply),
each verified the same way; the verdict says which is certified.
"""

from rled.analysis.law_tuning.budget import (
    DEFAULT_CURRENT,
    DEFAULT_SUPPLY,
    Budget,
    Verdict,
    box_plants,
    verdict_dict,
)
from rled.analysis.law_tuning.search import (
    LawSpace,
    SearchSettings,
    certified_proposition1,
    searched,
    tune_all,
    tune_law,
)

__all__ = [
    "DEFAULT_CURRENT",
    "DEFAULT_SUPPLY",
    "Budget",
    "LawSpace",
    "SearchSettings",
    "Verdict",
    "box_plants",
    "certified_proposition1",
    "searched",
    "tune_all",
    "tune_law",
    "verdict_dict",
]  # fmt: skip
