"""Figures and report rendering (``figures``: plots of a simulated run)."""
