"""Warp functions and kernels only, grouped by physics; the solver's classes launch them."""
