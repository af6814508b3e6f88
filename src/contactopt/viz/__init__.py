"""Plots, model drawings, animations and self-contained HTML reports."""
