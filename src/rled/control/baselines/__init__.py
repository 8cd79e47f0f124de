"""Baseline regulators the paper argues against, on the same voltage-driven plant: one
module per law, the shared motor model and gain procedure in :mod:`.torque`."""
