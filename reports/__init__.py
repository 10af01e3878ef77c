"""Figures and HTML reports from analysis results."""
