"""softgrasp.sim."""
