"""Closed-loop simulation: :func:`rled.sim.api.simulate` is where plant, controller and
solver meet (the only place a path is chosen)."""
