"""Files and figures: scenarios, atomic writes, plots."""
