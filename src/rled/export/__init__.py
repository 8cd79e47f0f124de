"""Generated controller code for the controller board: the sampled Proposition 1 as C99,
and a loader that runs a compiled step function in rled's loop."""
