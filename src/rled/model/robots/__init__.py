"""Rigid-body robot models: the :class:`~rled.model.robots.protocol.Robot` protocol, the
closed-form two-link arm, URDF robots (Pinocchio), and the registry of models."""
