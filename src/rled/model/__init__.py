"""The plant: robots, drives, friction, sensors, and eq. (1)-(2) (one kernel every path
calls)."""
