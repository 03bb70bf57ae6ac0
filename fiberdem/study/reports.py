"""Reports: ``studies/<name>.py`` (jupytext percent format) -> notebook -> executed -> HTML.

Every benchmark that has a study sweep gets a report ``reports/<benchmark with _>.html``: its own
notebook ``studies/<benchmark with _>.py`` when there is one, else the template
``studies/_benchmark.py`` (claims, the generic error figure, the tables), told which benchmark by
``FIBERDEM_REPORT_BENCHMARK``. Other notebooks of ``studies/`` (not ``_``-prefixed) are reports too.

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
BENCHMARK_ENV = "FIBERDEM_REPORT_BENCHMARK"
TEMPLATE = "_benchmark"


def quick_from_env() -> bool:
    """In a notebook: is this the QUICK=1 study?"""
    return os.environ.get(QUICK_ENV, "0") == "1"


def benchmark_from_env() -> str:
    """In the template notebook: which benchmark it reports on."""
    return os.environ.get(BENCHMARK_ENV, "")


def _benchmark_reports() -> dict:
    """report name -> benchmark, for every benchmark that has a study sweep."""
    from ..benchmarks import benchmark_names
    from .sweeps import load, sweep_names

    have = {load(s).benchmark for s in sweep_names()}
    return {b.replace("-", "_"): b for b in benchmark_names() if b in have}


def report_names() -> list[str]:
    own = {p.stem for p in paths.NOTEBOOKS.glob("*.py") if not p.stem.startswith("_")}
    return sorted(own | set(_benchmark_reports()))


def render(name: str, quick: bool = False, timeout: int = 600) -> Path:
    """Execute ``studies/<name>.py`` and write ``reports/<name>.html`` (atomically)."""
    src = paths.notebook(name)
    extra = {}
    if not src.exists() or name.startswith("_"):
        benchmarks = _benchmark_reports()
        if name not in benchmarks or not paths.notebook(TEMPLATE).exists():
            if not paths.NOTEBOOKS.exists():
                raise FiberdemError(f"report {name}: the notebooks folder {paths.NOTEBOOKS} is not there (reports "
                                    "are rendered from a source checkout of fiberdem)")
            raise UnknownNameError("report", name, report_names())
        src, extra = paths.notebook(TEMPLATE), {BENCHMARK_ENV: benchmarks[name]}
    out = paths.report(name, quick)
    out.parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, FIBERDEM_RESULTS=str(paths.results()), **{QUICK_ENV: "1" if quick else "0"},
               MPLBACKEND="Agg", **extra)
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
