"""Campaigns: file schema, expansion into runs, run store, executors and the ``pinch`` CLI."""
