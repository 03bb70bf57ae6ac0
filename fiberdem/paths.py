"""Every path the project writes, in one place.

``results/`` (or ``$FIBERDEM_RESULTS``) under the current directory holds everything generated:
``runs/<engine>/<case>/`` the kept run folders of external engines, ``raw/`` one JSON file per
finished study case, the CSV tables, ``figures/`` and ``reports/``.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
REFERENCE_INPUTS = REPO / "reference_inputs"


def results() -> Path:
    return Path(os.environ.get("FIBERDEM_RESULTS", "results")).resolve()


def runs(engine: str) -> Path:
    return results() / "runs" / engine


def new_run_dir(engine: str, label: str = "case") -> Path:
    """A fresh, kept run folder ``results/runs/<engine>/<label>-<time>-<pid>``."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    base = runs(engine) / f"{label}-{stamp}-{os.getpid()}"
    path, k = base, 0
    while path.exists():
        k += 1
        path = base.with_name(f"{base.name}-{k}")
    path.mkdir(parents=True)
    return path
