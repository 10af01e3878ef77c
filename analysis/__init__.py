"""Collects runs into xarray datasets and computes distributions, bootstrap bands and equilibria.

Reads datasets only; never imports ``solver``.
"""
