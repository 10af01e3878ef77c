"""Provenance: the git commit names the code that ran, or says that it differs from it."""

import subprocess

from ensemble import provenance


def git(directory, *args):
    subprocess.run(["git", "-C", str(directory), *args], check=True, capture_output=True)


def test_a_checkout_with_changed_tracked_files_is_marked_dirty(tmp_path):
    git(tmp_path, "init", "-q")
    (tmp_path / "code.py").write_text("x = 1\n")
    git(tmp_path, "add", "code.py")
    git(tmp_path, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "one")
    clean = provenance.git_commit(tmp_path)
    assert clean and "+" not in clean
    (tmp_path / "notes.txt").write_text("untracked files do not count\n")
    provenance.git_commit.cache_clear()
    assert provenance.git_commit(tmp_path) == clean
    (tmp_path / "code.py").write_text("x = 2\n")
    provenance.git_commit.cache_clear()
    assert provenance.git_commit(tmp_path) == clean + "+dirty"


def test_outside_a_checkout_there_is_no_commit(tmp_path):
    assert provenance.git_commit(tmp_path) is None


def test_versions_name_warp_and_numpy():
    found = provenance.versions()
    assert found["warp"] and found["numpy"]
