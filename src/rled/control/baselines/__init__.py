"""control/baselines."""
