"""Monte Carlo robustness over the uncertainty box: sampling, running, the files."""
