"""Provenance of a result row: which fiberdem commit made it."""

from __future__ import annotations

import functools
import os
import subprocess
from pathlib import Path

#: the provenance of a result made by an installed package (no git checkout around its sources)
NOT_A_CHECKOUT = "not a git checkout"


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """The git commit of the fiberdem checkout (``+dirty`` when the tree has uncommitted changes),
    ``$FIBERDEM_COMMIT`` when set, ``"not a git checkout"`` for an installed package (or when git is
    missing); never raises."""
    if os.environ.get("FIBERDEM_COMMIT"):
        return os.environ["FIBERDEM_COMMIT"]
    here = Path(__file__).resolve().parent
    try:
        # these sources tracked by a git checkout (an installed copy inside some other repository's
        # folder, a virtual environment in the checkout say, is not that checkout's commit)
        tracked = subprocess.run(["git", "ls-files", "--error-unmatch", Path(__file__).name], cwd=here,
                                 capture_output=True, text=True, timeout=10)
        if tracked.returncode != 0:
            return NOT_A_CHECKOUT
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return NOT_A_CHECKOUT
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=10)
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return NOT_A_CHECKOUT
