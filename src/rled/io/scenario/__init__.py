"""io/scenario."""
