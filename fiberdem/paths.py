"""Every path the project writes, in one place.

``results/`` (or ``$FIBERDEM_RESULTS``) under the current directory holds everything generated
(from a source checkout or an installed package alike):
``runs/<engine>/<case>/`` the kept run folders of external engines, ``raw/`` one JSON file per
finished study case, ``cache/references/`` the exact references of the discrete models, the CSV
tables, ``figures/`` and ``reports/``.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from .errors import ParameterError

#: the source checkout around this package, or None for an installed package (no pyproject.toml
#: beside it): then the files a checkout holds beside the package (reference inputs, the report
#: notebooks) are looked for in the current directory
SOURCE = Path(__file__).resolve().parent.parent
REPO = SOURCE if (SOURCE / "pyproject.toml").is_file() else Path.cwd()
REFERENCE_INPUTS = REPO / "reference_inputs"


#: the environment variable naming the results folder
RESULTS_ENV = "FIBERDEM_RESULTS"


def results() -> Path:
    """``$FIBERDEM_RESULTS`` (default ``results``), resolved; a path that is a file, or under one, is
    refused (:class:`~fiberdem.errors.ParameterError`)."""
    value = os.environ.get(RESULTS_ENV, "results")
    return check_output(value, f"${RESULTS_ENV}", folder=True)


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_output(path, name: str, *, inputs=(), folder: bool = False) -> Path:
    """``path`` (resolved) if a run may write there, else :class:`~fiberdem.errors.ParameterError`
    naming ``name``, before anything is written: an output is not one of the ``inputs``, not an
    existing folder (``folder``: not an existing file), not under a file, and its nearest existing
    folder takes a new file (probed with a temporary file that is removed at once)."""
    import tempfile

    text = str(path)
    if not text.strip():
        raise ParameterError(name, text, "a path (empty here)")
    p = Path(path).expanduser().absolute()
    try:
        resolved = p.resolve()
    except (OSError, RuntimeError) as exc:  # a symlink loop
        raise ParameterError(name, text, f"a path that can be resolved ({exc})") from None
    for inp in inputs:
        q = Path(inp)
        same = q.exists() and resolved.exists() and os.path.samefile(q, resolved)
        if same or q.absolute().resolve() == resolved:
            raise ParameterError(name, text, f"a path other than the input {str(q)!r} (a run never writes "
                                 "over what it reads)")
    if folder and resolved.exists() and not resolved.is_dir():
        raise ParameterError(name, text, "a folder (or a path to create), not an existing file")
    if not folder and resolved.is_dir():
        raise ParameterError(name, text, "a file name, not an existing folder")
    base = _nearest_existing(resolved if folder else resolved.parent)
    if not base.is_dir():
        raise ParameterError(name, text, f"a path under a folder ({str(base)!r} is a file)")
    if resolved.exists() and not os.access(resolved, os.W_OK):
        raise ParameterError(name, text, "a writable path (this one is read-only)")
    try:
        with tempfile.TemporaryFile(dir=base):
            pass
    except OSError as exc:
        raise ParameterError(name, text, f"a writable path ({str(base)!r} takes no new file: "
                             f"{exc.strerror or exc})") from None
    return resolved


def runs(engine: str) -> Path:
    return results() / "runs" / engine


def reference_cache() -> Path:
    """``results/cache/references/``: the exact references of the discrete models, one file per
    physical case (:mod:`fiberdem.benchmarks._budget`); shared by the full and the QUICK study."""
    return results() / "cache" / "references"


def new_run_dir(engine: str, label: str = "case") -> Path:
    """A fresh, kept run folder ``results/runs/<engine>/<label>-<time>-<pid>``."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    base = runs(engine) / f"{label}-{stamp}-{os.getpid()}"
    base.parent.mkdir(parents=True, exist_ok=True)
    for k in range(10000):  # mkdir is atomic: two threads never get the same folder
        path = base if k == 0 else base.with_name(f"{base.name}-{k}")
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue
    raise RuntimeError(f"could not create a run folder next to {base}")


# --- the study: one root per kind of run, so QUICK=1 results never mix with full ones ----
#
#   <study root>/                       results/ (full study) or results/quick/ (QUICK=1)
#     engines/<engine>.status           which engines are available (rewritten only when it changes)
#     raw/<sweep>/<variant>/<case>.json one finished case (never edited, only derived from)
#     raw/<sweep>/<engine>.done         stamp: every case of that sweep in that engine's variants has
#                                       a file (or the engine is missing: the stamp says why)
#     tables/<name>.csv                 tidy tables: <sweep>.csv, analytic-<sweep>.csv, agreement.csv,
#                                       engines.csv
#     figures/<name>.png
#     reports/<name>.html               executed notebooks of studies/<name>.py
#
# The Makefile's study section spells the same layout (STUDY, RAW, TABLES, FIGURES, REPORTS);
# tests/test_study.py checks that the two agree.

SWEEPS = Path(__file__).resolve().parent / "sweeps"
NOTEBOOKS = REPO / "studies"
DOCS_FIGURES = REPO / "docs" / "figures"


def study_root(quick: bool = False) -> Path:
    """``results/`` for the full study, ``results/quick/`` for the QUICK=1 subset."""
    return results() / "quick" if quick else results()


def results_relative(path) -> str:
    """``path`` as reports name it: relative to the results folder (``quick/tables/taut-string.csv``),
    not the machine's absolute path; a path outside it as given."""
    path = Path(path).resolve()
    try:
        return path.relative_to(results()).as_posix()
    except ValueError:
        return str(path)


def results_relative_text(text: str, root: Path | None = None) -> str:
    """``text`` (a failure message that quotes a kept run folder) with every path under the results
    folder ``root`` (default :func:`results`) named relative to it, as reports name paths:
    ``(run folder kept: runs/liggghts-1a2b)``, not the machine's absolute path."""
    root = results() if root is None else root
    for prefix in dict.fromkeys((str(root), os.path.realpath(root))):
        text = text.replace(prefix + os.sep, "")
    return text


def sweep_file(sweep: str) -> Path:
    return SWEEPS / f"{sweep}.toml"


def engine_status(engine: str, quick: bool = False) -> Path:
    return study_root(quick) / "engines" / f"{engine}.status"


def raw(sweep: str, variant: str, quick: bool = False) -> Path:
    """Folder of the case files of one sweep in one engine variant."""
    return study_root(quick) / "raw" / sweep / variant


def case_file(sweep: str, variant: str, case_id: str, quick: bool = False) -> Path:
    return raw(sweep, variant, quick) / f"{case_id}.json"


def sweep_stamp(sweep: str, engine: str, quick: bool = False) -> Path:
    """Make's unit of a sweep: written when every case of the engine's variants has its file."""
    return study_root(quick) / "raw" / sweep / f"{engine}.done"


def tables(quick: bool = False) -> Path:
    return study_root(quick) / "tables"


def table(name: str, quick: bool = False) -> Path:
    return tables(quick) / f"{name}.csv"


def figures(quick: bool = False) -> Path:
    return study_root(quick) / "figures"


def figure(name: str, quick: bool = False) -> Path:
    return figures(quick) / f"{name}.png"


def reports(quick: bool = False) -> Path:
    return study_root(quick) / "reports"


def report(name: str, quick: bool = False) -> Path:
    return reports(quick) / f"{name}.html"


def notebook(name: str) -> Path:
    """The jupytext percent-format source ``studies/<name>.py`` of a report."""
    return NOTEBOOKS / f"{name}.py"
