"""softgrasp.io."""
