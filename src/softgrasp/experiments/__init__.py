"""softgrasp.experiments."""
