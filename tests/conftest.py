"""Shared test settings.

Solver tests run on the CPU by default, so that CI needs no GPU. PINCH_TEST_DEVICE=cuda:0 runs the
same tests (the same kernels) on a GPU.
"""

import os

import pytest


@pytest.fixture(scope="session")
def device() -> str:
    return os.environ.get("PINCH_TEST_DEVICE", "cpu")
