"""Shared test settings: every solver test runs on the CPU so that results do not depend on a GPU."""

import pytest


@pytest.fixture(scope="session")
def device() -> str:
    return "cpu"
