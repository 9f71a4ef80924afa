"""softgrasp.metrics."""
