"""Figures (matplotlib) and 3-D scenes (meshcat, saved as self-contained HTML)."""
