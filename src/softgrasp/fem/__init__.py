"""softgrasp.fem."""
