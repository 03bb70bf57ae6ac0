"""The study on one page: ``reports/index.html``, built from the tables, figures and reports present.

What a reader sees, in order: what was run and when (engines and their versions, the fiberdem
commit of the cases, the date), the findings (per benchmark, how many of the paper's claims hold
in every engine variant and under which reading, and how closely the engines agree), every claim with
its verdict per engine variant (one complete table), the reports, the figures as thumbnails, the
case counts per engine variant, and a link to every table. Every link is relative to the reports
folder and points at a file that exists (what is not there yet is named, not linked).

Nothing here names a benchmark, an engine, a figure or a report: they come from the registries
(:func:`fiberdem.study.reports.report_names`, the files of the figures and tables folders).
``fiberdem study index`` builds it (``make study`` does, after the reports).
"""

from __future__ import annotations

import html
import os
import re
import time
from pathlib import Path

import pandas as pd

from .. import paths
from ..benchmarks import benchmark_names
from . import claims, present as P, tables
from .reports import report_names, report_title


def _figure_caption(name: str) -> str:
    """A short caption of a figure from its name (the figures carry their own titles)."""
    from .figures import PAPER_FIGURES, SUMMARY_FIGURES

    if name in PAPER_FIGURES:
        m = re.match(r"fig(\d+)-(.*)", name)
        what = name.replace("-", " ")
        return f"Fig. {int(m.group(1))}: {m.group(2).replace('-', ' ')}" if m else what
    if name in SUMMARY_FIGURES:
        return name.replace("-", " ")
    if name.startswith("error-"):
        return f"{name[len('error-'):]}: error along the sweep"
    return name.replace("-", " ").replace("_", " ")


def _figures(quick: bool) -> list[str]:
    """Every figure drawn: the registry's first, in its order, then any other PNG of the folder."""
    from .figures import figure_names

    folder = paths.figures(quick)
    present = {p.stem for p in folder.glob("*.png")} if folder.exists() else set()
    known = [n for n in figure_names() if n in present]
    return known + sorted(present - set(known))


def _tables(quick: bool) -> list[tuple[str, int]]:
    """(name, rows) of every CSV table written."""
    folder = paths.tables(quick)
    out = []
    for p in sorted(folder.glob("*.csv")) if folder.exists() else []:
        with p.open(encoding="utf-8") as f:
            rows = max(sum(1 for _ in f) - 1, 0)
        out.append((p.stem, rows))
    return out


def _li_link(href: str, text: str, exists: bool, extra: str = "") -> str:
    if exists:
        return f'<li><a href="{html.escape(href)}">{html.escape(text)}</a>{extra}</li>'
    return f"<li>{html.escape(text)} <span class=\"fd-note\">(not built yet)</span>{extra}</li>"


PAGE_CSS = """
<style>
body { font-family: -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; color: #1f2328;
  max-width: 1240px; margin: 1.5em auto; padding: 0 1.5em; line-height: 1.45; }
h1 { font-size: 1.8em; margin-bottom: 0.2em; }
h2 { font-size: 1.3em; margin-top: 1.6em; border-bottom: 1px solid #e5e7eb; padding-bottom: 0.2em; }
a { color: #1a4f8b; }
.lede { color: #333; margin-top: 0.2em; }
.thumbs { display: flex; flex-wrap: wrap; gap: 14px; }
.thumbs figure { margin: 0; width: 290px; }
.thumbs img { width: 290px; height: 190px; object-fit: contain; border: 1px solid #ddd; background: #fff; }
.thumbs figcaption { font-size: 12px; color: #444; }
ul.reports li { margin: 0.2em 0; }
ul.facts { list-style: none; padding-left: 0; margin: 0.4em 0; }
ul.facts li { margin: 0.15em 0; }
</style>
"""


def build_html(quick: bool = False) -> str:
    """The index page's HTML for the study root of ``quick``."""
    sweeps = P.sweep_tables(quick)
    parts = [c for c in (claims.check(s, d) for s, d in sweeps.items()) if not c.empty]
    allc = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame(columns=claims.COLUMNS)
    order = {b.replace("-", "_"): i for i, b in enumerate(benchmark_names())}
    # the overview first, then the benchmarks' reports in the registry's order, then the others
    names = sorted(report_names(), key=lambda n: (n != "overview", order.get(n, len(order)), n))
    built = {n for n in names if paths.report(n, quick).exists()}
    links = {b: f"{b.replace('-', '_')}.html" for b in benchmark_names() if b.replace("-", "_") in built}
    ag = tables.read("agreement", quick) if paths.table("agreement", quick).exists() else pd.DataFrame()
    eng = tables.read("engines", quick) if paths.table("engines", quick).exists() else pd.DataFrame()
    counts = P.case_counts(sweeps)

    which = "the QUICK=1 subset (a few cases of every sweep; a smoke test, not the study's numbers)" if quick \
        else "the full study"
    n_cases = int(counts["cases"].sum()) if len(counts) else 0
    n_failed = int(counts["failed"].sum()) if len(counts) else 0
    engines = []
    for _, r in eng.iterrows():
        ok = str(r["available"]).strip().lower() == "true"
        engines.append(f"{html.escape(str(r['engine']))} ({html.escape(str(r['version']))})" if ok
                       else f"{html.escape(str(r['engine']))} (missing: {html.escape(str(r['reason']))})")
    built_at = time.strftime("%Y-%m-%d %H:%M %Z")
    out = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\">"
           f"<title>fiberdem cross-validation study{' (QUICK=1)' if quick else ''}</title>",
           P.CSS, PAGE_CSS, "</head><body>",
           "<h1>fiberdem cross-validation study</h1>",
           "<p class=\"lede\">The paper's fiber benchmarks run in every engine from one scene description and "
           "checked against exact references: which of the paper's claims hold, in which engine, and how "
           "closely the engines agree.</p>",
           "<ul class=\"facts\">",
           f"<li><b>Results</b>: {which}; {n_cases} cases over {len(counts)} pairs of sweep and engine "
           "variant.</li>",
           f"<li><b>Engines</b>: {', '.join(engines) or '(none recorded)'}.</li>",
           f"<li><b>Code</b>: cases run with {html.escape(P.provenance(sweeps))}.</li>",
           f"<li><b>Page built</b>: {built_at}.</li></ul>"]

    out.append("<h2>Findings</h2>")
    out.append(P.findings_html(allc, lines=False, links=links))
    out.append(f"<p><b>Engines agree</b>: {P.agreement_sentence(ag)}</p>")
    out.append("<p><b>Failures</b>: " + (f"{n_failed} of {n_cases} cases failed; their messages are in the "
                                           "reports and in the tables' <code>message</code> column."
                                           if n_failed else f"none of the {n_cases} cases failed.") + "</p>")

    out.append("<h2>Every claim, per engine variant</h2>")
    out.append("<p>One row per claim of the paper and reading of it (the condition), one column per engine "
               "variant: a green tick holds, a red cross does not, a grey question mark cannot be decided from "
               "the cases run, a dash: no result of that variant. The measurement shown is the first variant's; "
               "another variant's is shown where it differs. Each benchmark's report says why.</p>")
    m = P.claims_matrix(allc)
    out.append(P.table_html(m, html_columns=[c for c in m.columns if c not in ("benchmark", "condition", "claim",
                                                                                    "measured")]))

    out.append("<h2>Reports</h2><ul class=\"reports\">")
    for n in names:
        out.append(_li_link(f"{n}.html", report_title(n), n in built, f' <span class="fd-note">({n}.html)</span>'))
    out.append("</ul>")

    out.append("<h2>Figures</h2><div class=\"thumbs\">")
    for f in _figures(quick):
        href = f"../figures/{f}.png"
        out.append(f'<figure><a href="{href}"><img src="{href}" alt="{html.escape(_figure_caption(f))}"></a>'
                   f"<figcaption>{html.escape(_figure_caption(f))}</figcaption></figure>")
    out.append("</div>")

    out.append("<h2>Engines and cases</h2>")
    if len(eng):
        out.append(P.table_html(eng[[c for c in ("engine", "available", "version", "reason", "install")
                                     if c in eng.columns]]))
    out.append(P.table_html(counts))
    if len(ag):
        out.append("<p>Cross-engine agreement: each external engine against the native engine with the same "
                   "integrator, parameters and conventions: the difference of one observable in one case over "
                   "the scale of the motion it measures (column <i>scale</i>: what that is; several where it "
                   "changes along the sweep), and the worst case's difference in the observable's own unit "
                   "(table <code>tables/agreement.csv</code>: <code>scaled_difference</code>, "
                   "<code>abs_difference</code>, <code>scale_of</code>).</p>")
        fmt = {"median |difference|": lambda x: P.sig(x, 2), "max |difference|": lambda x: P.sig(x, 2),
               "worst, in its unit": lambda x: P.sig(x, 2)}
        out.append(P.table_html(P.agreement_summary(ag), formats=fmt))

    out.append("<h2>Tables</h2><ul>")
    for name, rows in _tables(quick):
        out.append(_li_link(f"../tables/{name}.csv", f"{name}.csv", True, f' <span class="fd-note">({rows} rows)'
                            "</span>"))
    out.append("</ul>")
    out.append(f'<p class="fd-note">Tables under {html.escape(paths.results_relative(paths.tables(quick)))}/ and '
               f"figures under {html.escape(paths.results_relative(paths.figures(quick)))}/ of the results folder; "
               "every number on this page is read from its tables.</p></body></html>")
    return "\n".join(out)


def build(quick: bool = False) -> Path:
    """Write ``reports/index.html`` (atomically) and return its path."""
    out = paths.report("index", quick)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".index.{os.getpid()}.tmp")
    tmp.write_text(build_html(quick), encoding="utf-8")
    os.replace(tmp, out)
    return out


def links(text: str) -> list[str]:
    """The ``href`` and ``src`` addresses of an HTML page."""
    return re.findall(r'(?:href|src)="([^"]+)"', text)


def broken_links(path: Path) -> list[str]:
    """The relative links of the page at ``path`` that point at no file."""
    path = Path(path)
    bad = []
    for url in links(path.read_text(encoding="utf-8")):
        if re.match(r"^[a-z]+:|^#", url):
            continue
        target = (path.parent / url.split("#")[0]).resolve()
        if not target.exists():
            bad.append(url)
    return bad
