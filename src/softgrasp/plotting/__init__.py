"""softgrasp.plotting."""
