"""Reports: ``studies/<name>.py`` (jupytext percent format) -> notebook -> executed -> HTML.

The notebooks read the tables and figures of one study root and never run a case; which root is
passed in the environment: ``FIBERDEM_RESULTS`` (absolute) and ``FIBERDEM_STUDY_QUICK`` (``1`` for
QUICK=1). They run in the ``python3`` kernel of the Python that runs this (the venv's ipykernel).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

from .. import paths
from ..errors import FiberdemError, UnknownNameError

QUICK_ENV = "FIBERDEM_STUDY_QUICK"


def quick_from_env() -> bool:
    """In a notebook: is this the QUICK=1 study?"""
    return os.environ.get(QUICK_ENV, "0") == "1"


def report_names() -> list[str]:
    return sorted(p.stem for p in paths.NOTEBOOKS.glob("*.py"))


def render(name: str, quick: bool = False, timeout: int = 600) -> Path:
    """Execute ``studies/<name>.py`` and write ``reports/<name>.html`` (atomically)."""
    src = paths.notebook(name)
    if not src.exists():
        raise UnknownNameError("report", name, report_names())
    out = paths.report(name, quick)
    out.parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, FIBERDEM_RESULTS=str(paths.results()), **{QUICK_ENV: "1" if quick else "0"},
               MPLBACKEND="Agg")
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=f".{name}.") as tmp:
        nb = Path(tmp) / f"{name}.ipynb"
        steps = [
            [sys.executable, "-m", "jupytext", "--quiet", "--to", "notebook", "--output", str(nb), str(src)],
            [sys.executable, "-m", "jupyter", "nbconvert", "--execute", "--to", "html", "--log-level=WARN",
             "--ExecutePreprocessor.kernel_name=python3", f"--ExecutePreprocessor.timeout={timeout}",
             "--output-dir", tmp, "--output", name, str(nb)],
        ]
        for cmd in steps:
            r = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=paths.REPO)
            if r.returncode != 0:
                tail = (r.stderr or r.stdout).strip().splitlines()[-12:]
                raise FiberdemError(f"report {name}: `{' '.join(cmd[2:4])}` failed:\n" + "\n".join(tail))
        os.replace(Path(tmp) / f"{name}.html", out)
    return out
