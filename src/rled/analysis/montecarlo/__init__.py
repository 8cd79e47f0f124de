"""analysis/montecarlo."""
