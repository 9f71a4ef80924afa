"""Figures and the HTML report (the only place matplotlib is imported)."""
