"""Figures and HTML reports from analysis results (imports ``analysis``, never ``solver``)."""

from .build import build_report

__all__ = ["build_report"]
