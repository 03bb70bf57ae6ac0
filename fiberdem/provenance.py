"""Provenance of a result row: which fiberdem commit made it."""

from __future__ import annotations

import functools
import os
import subprocess
from pathlib import Path


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """The git commit of the fiberdem checkout (``+dirty`` when the tree has uncommitted changes),
    ``$FIBERDEM_COMMIT`` when set, or ``"unknown"`` outside a git checkout."""
    if os.environ.get("FIBERDEM_COMMIT"):
        return os.environ["FIBERDEM_COMMIT"]
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return "unknown"
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=10)
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"
