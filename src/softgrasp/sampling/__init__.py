"""softgrasp.sampling."""
