"""Tiny campaigns for the ensemble tests: fluid-only channels of about 1100 markers (CPU, seconds)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]

#: A plane channel at 8 markers across with the shortest periodic extents (1134 markers);
#: one time step is about 3.5 ms of simulated time.
TINY = """
[campaign]
name = "{name}"
replicas = {replicas}
seed = 7

[base]
domain = "channel"
width = 2.0e-3
markers_across = 8
body_force = 5.0e-3
jitter = 0.05

[base.time]
end_time = {end_time}
sample_interval = {sample_interval}
"""


def tiny_campaign(directory: Path, name: str = "tiny", replicas: int = 8, end_time: float = 0.02,
                  sample_interval: float = 0.01, extra: str = "") -> Path:
    """Writes a tiny campaign file and returns its path."""
    path = directory / f"{name}.toml"
    path.write_text(TINY.format(name=name, replicas=replicas, end_time=end_time,
                                sample_interval=sample_interval) + extra, encoding="utf-8")
    return path


@pytest.fixture
def tiny(tmp_path):
    return lambda **kwargs: tiny_campaign(tmp_path, **kwargs)


def pinch(*args: str, **kwargs) -> subprocess.Popen:
    """``pinch ARGS`` in a subprocess of this interpreter, output captured."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen([sys.executable, "-m", "ensemble.cli", *args], cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)
