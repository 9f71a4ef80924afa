"""softgrasp.wrench."""
