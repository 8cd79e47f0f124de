"""Identification from logs: excitation experiments and estimates of eq. (1)."""
