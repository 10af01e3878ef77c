"""Where and with what a run was computed: host, package versions and the source's git commit."""

from __future__ import annotations

import functools
import platform
import subprocess
from importlib import metadata
from pathlib import Path

#: Distribution names of the versions recorded in status.json, under their short names.
DISTRIBUTIONS = {"pinch": "pinch-sph", "warp": "warp-lang", "numpy": "numpy"}


def host() -> str:
    return platform.node()


@functools.cache
def versions() -> dict[str, str | None]:
    """Installed versions of pinch, warp and numpy (None where a package is not installed)."""
    found = {}
    for short, dist in DISTRIBUTIONS.items():
        try:
            found[short] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            found[short] = None
    return found


@functools.cache
def git_commit() -> str | None:
    """Short commit of the pinch checkout this code runs from, or None outside a git checkout."""
    try:
        out = subprocess.run(["git", "-C", str(Path(__file__).resolve().parent), "rev-parse", "--short", "HEAD"],
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    return out.stdout.strip() or None
