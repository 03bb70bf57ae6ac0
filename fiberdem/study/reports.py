"""Reports: ``studies/<name>.py`` (jupytext percent format) -> notebook -> executed -> HTML.

Every benchmark that has a study sweep gets a report ``reports/<benchmark with _>.html``: its own
notebook ``studies/<benchmark with _>.py`` when there is one, else the template
``studies/_benchmark.py`` (claims, the generic error figure, the tables), told which benchmark by
``FIBERDEM_REPORT_BENCHMARK``. Other notebooks of ``studies/`` (not ``_``-prefixed) are reports too.

The notebooks read the tables and figures of one study root and never run a case; which root is
passed in the environment: ``FIBERDEM_RESULTS`` (absolute) and ``FIBERDEM_STUDY_QUICK`` (``1`` for
QUICK=1). They run in the ``python3`` kernel of the Python that runs this (the venv's ipykernel).

The HTML a reader opens holds the outputs only (nbconvert ``--no-input --no-prompt``): the code stays
in the notebooks. :func:`audit` counts what a reader should never see in a rendered report (code
cells, truncated tables, numbers of more than 6 significant digits in a table, tracker words);
``python -m fiberdem.study.reports FILE.html ...`` prints those counts.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from .. import paths
from ..benchmarks import benchmark_names, get_benchmark
from ..errors import FiberdemError, UnknownNameError
from .sweeps import load, sweep_names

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
    have = {load(s).benchmark for s in sweep_names()}
    return {b.replace("-", "_"): b for b in benchmark_names() if b in have}


def report_names() -> list[str]:
    own = {p.stem for p in paths.NOTEBOOKS.glob("*.py") if not p.stem.startswith("_")}
    return sorted(own | set(_benchmark_reports()))


def report_title(name: str, template: bool = False) -> str:
    """A report's title: the first ``# `` heading of its notebook, or the benchmark's title for a
    report from the template."""
    src = paths.notebook(name)
    if src.exists() and not name.startswith("_") and not template:
        for line in src.read_text(encoding="utf-8").splitlines():
            m = re.match(r"#\s+#\s+(.+)", line)
            if m:
                return m.group(1).strip()
    bench = _benchmark_reports().get(name)
    if bench and paths.notebook(TEMPLATE).exists():
        return get_benchmark(bench).title or bench
    return name


def render(name: str, quick: bool = False, timeout: int = 600, template: bool = False,
           out: Path | None = None) -> Path:
    """Execute ``studies/<name>.py`` and write ``reports/<name>.html`` (atomically). A benchmark's
    report without a notebook of its own (or with ``template=True``) comes from the template;
    ``out``: write there instead."""
    src = paths.notebook(name)
    extra = {}
    if template or not src.exists() or name.startswith("_"):
        benchmarks = _benchmark_reports()
        if name not in benchmarks or not paths.notebook(TEMPLATE).exists():
            if not paths.NOTEBOOKS.exists():
                raise FiberdemError(f"report {name}: the notebooks folder {paths.NOTEBOOKS} is not there (reports "
                                    "are rendered from a source checkout of fiberdem)")
            raise UnknownNameError("report", name, report_names())
        src, extra = paths.notebook(TEMPLATE), {BENCHMARK_ENV: benchmarks[name]}
    out = Path(out) if out is not None else paths.report(name, quick)
    out.parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, FIBERDEM_RESULTS=str(paths.results()), **{QUICK_ENV: "1" if quick else "0"},
               MPLBACKEND="Agg", **extra)
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=f".{name}.") as tmp:
        nb = Path(tmp) / f"{name}.ipynb"
        steps = [
            [sys.executable, "-m", "jupytext", "--quiet", "--to", "notebook", "--output", str(nb), str(src)],
            [sys.executable, "-m", "jupyter", "nbconvert", "--execute", "--to", "html", "--log-level=WARN",
             "--no-input", "--no-prompt", "--ExecutePreprocessor.kernel_name=python3",
             f"--ExecutePreprocessor.timeout={timeout}",
             "--output-dir", tmp, "--output", name, str(nb)],
        ]
        for cmd in steps:
            r = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=paths.REPO)
            if r.returncode != 0:
                tail = (r.stderr or r.stdout).strip().splitlines()[-12:]
                raise FiberdemError(f"report {name}: `{' '.join(cmd[2:4])}` failed:\n" + "\n".join(tail))
            if cmd is steps[0]:  # the page's title: the report's, not the file's name
                doc = json.loads(nb.read_text(encoding="utf-8"))
                doc.setdefault("metadata", {})["title"] = report_title(name, src == paths.notebook(TEMPLATE))
                nb.write_text(json.dumps(doc), encoding="utf-8")
        os.replace(Path(tmp) / f"{name}.html", out)
    return out


# --- what a reader must not see -------------------------------------------------------------------

#: words of a task tracker or a work log, which say nothing to a reader of the study
TRACKER = re.compile(r"\b(issues?|sessions?|tickets?|todo|fixme|xxx)\b|#\d+", re.IGNORECASE)
#: a number standing alone (not part of a word, a version string or a hash)
NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?(?![\w.])")
#: pandas' marks of a cut table
CUT = re.compile(r"^\s*(\.\.\.|\u2026)\s*$|\d+ rows \u00d7 \d+ columns")


def significant_digits(token: str) -> int:
    """Significant digits of a number as printed (``0.00039000000000001125`` -> 17)."""
    mantissa = re.split(r"[eE]", token.lstrip("+-"))[0]
    digits = mantissa.replace(".", "").lstrip("0")
    return len(digits) if "." in mantissa else len(digits.rstrip("0")) or 1


def _is_float(token: str) -> bool:
    return "." in token or "e" in token.lower()


def audit(text: str) -> dict:
    """Counts, in the visible text of a rendered report: ``code_cells`` (code shown as input),
    ``truncated_tables`` (tables pandas cut, with a ``...`` row or column or an "N rows x M columns"
    line), ``raw_floats`` (numbers with a decimal point or exponent of more than 6 significant digits
    inside a table) and ``tracker_words`` (see :data:`TRACKER`), with ``examples`` of each."""
    from html.parser import HTMLParser

    counts = {"code_cells": 0, "truncated_tables": 0, "raw_floats": 0, "tracker_words": 0}
    examples: dict[str, list] = {k: [] for k in counts}

    class P(HTMLParser):
        def __init__(self):
            super().__init__(convert_charrefs=True)
            self.skip = 0          # inside <style> or <script>
            self.tables = []       # a flag per open table: was it cut?
            self.cell = None       # text of the open table cell
            self.text = []         # visible text
            self.cut = 0           # tables with a "..." cell
            self.dims = 0          # "N rows x M columns" lines (pandas prints one under a cut table)

        def handle_starttag(self, tag, attrs):
            cls = (dict(attrs).get("class") or "").split()
            if tag in ("style", "script"):
                self.skip += 1
            if "jp-InputArea-editor" in cls or "input_area" in cls:
                counts["code_cells"] += 1
            if tag == "table":
                self.tables.append(False)
            if tag in ("td", "th"):
                self.cell = []

        def handle_endtag(self, tag):
            if tag in ("style", "script"):
                self.skip = max(self.skip - 1, 0)
            if tag in ("td", "th") and self.cell is not None:
                cell = "".join(self.cell)
                self.cell = None
                if CUT.search(cell) and self.tables:
                    self.tables[-1] = True
                for tok in NUMBER.findall(cell):
                    if _is_float(tok) and significant_digits(tok) > 6:
                        counts["raw_floats"] += 1
                        examples["raw_floats"].append(tok)
            if tag == "table" and self.tables:
                if self.tables.pop():
                    self.cut += 1

        def handle_data(self, data):
            if self.skip:
                return
            if self.cell is not None:
                self.cell.append(data)
            self.text.append(data)
            if CUT.search(data) and "rows" in data:
                self.dims += 1
                examples["truncated_tables"].append(data.strip())

    p = P()
    p.feed(text)
    counts["truncated_tables"] = max(p.cut, p.dims)
    visible = " ".join(p.text)
    for m in TRACKER.finditer(visible):
        counts["tracker_words"] += 1
        examples["tracker_words"].append(visible[max(m.start() - 30, 0):m.end() + 30].strip())
    counts["examples"] = {k: v[:5] for k, v in examples.items() if v}
    return counts


def main(argv=None) -> int:
    """``python -m fiberdem.study.reports FILE.html ...``: the :func:`audit` counts of each file and in
    all."""
    import argparse

    ap = argparse.ArgumentParser(prog="python -m fiberdem.study.reports",
                                 description="count what a reader should not see in rendered reports")
    ap.add_argument("files", nargs="+", type=Path)
    ap.add_argument("--examples", action="store_true", help="print examples of each count")
    args = ap.parse_args(argv)
    keys = ("code_cells", "truncated_tables", "raw_floats", "tracker_words")
    total = dict.fromkeys(keys, 0)
    print(f"{'report':<24}" + "".join(f"{k:>18}" for k in keys))
    for f in args.files:
        a = audit(f.read_text(encoding="utf-8"))
        print(f"{f.name:<24}" + "".join(f"{a[k]:>18}" for k in keys))
        for k in keys:
            total[k] += a[k]
        if args.examples:
            for k, v in a["examples"].items():
                print(f"    {k}: {v}")
    print(f"{'all':<24}" + "".join(f"{total[k]:>18}" for k in keys))
    return 0


if __name__ == "__main__":
    sys.exit(main())
