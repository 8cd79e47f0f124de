"""Voltage-level controllers for RLED robots: the protocols, Proposition 1 (continuous and
sampled), the baselines, and the registry of kinds."""
