"""What is computed from simulations and models: metrics, the certificate, gain search,
comparisons, linearisation, Monte Carlo."""
