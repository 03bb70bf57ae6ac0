"""How the reports show numbers and verdicts: to the digits that matter, in complete tables.

- :func:`sig`, :func:`pct`, :func:`seconds`: one number as text (``sig(0.7597989999999999)`` ->
  ``0.760``; ``pct(0.0056)`` -> ``0.56 %``; ``seconds(2.45e-6)`` -> ``2.45 us``).
- :func:`table`: a DataFrame as a complete HTML table (every row and column, never cut), each
  column formatted by its kind (relative errors in %, times in s/ms/us, other floats to 4
  significant digits), wide tables scrolled sideways, long ones folded under a summary line.
- :func:`mark`: a verdict (True, False, None) as a coloured mark a reader sees at a glance.
- :func:`findings`, :func:`claims_matrix`: a claims table (:mod:`fiberdem.study.claims`) as the
  few sentences a report opens with, and as one table of claims by engine variant.
- :data:`CSS`: the page style; a report displays :func:`page_style` once, at its top.

Everything returns HTML (``IPython.display.HTML``) or plain strings, so a notebook only displays it.
"""

from __future__ import annotations

import html
import math
import re

import numpy as np
import pandas as pd

from .. import paths
from ..benchmarks import benchmark_names
from . import tables
from .style import order
from .sweeps import load, sweep_names

#: significant digits of a float with no kind of its own
DIGITS = 4

CSS = """
<style>
.fd-table-wrap { overflow-x: auto; margin: 0.4em 0 1.2em 0; }
table.fd, .jp-RenderedHTMLCommon table.fd { border-collapse: collapse; font-size: 12.5px; margin: 0;
  font-variant-numeric: tabular-nums; table-layout: auto; }
table.fd th, table.fd td, .jp-RenderedHTMLCommon table.fd th, .jp-RenderedHTMLCommon table.fd td {
  border: none; border-bottom: 1px solid #ddd; padding: 3px 9px; text-align: left !important;
  vertical-align: top; }
table.fd th, .jp-RenderedHTMLCommon table.fd th { background: #f3f4f6; font-weight: 600; }
table.fd td.num, .jp-RenderedHTMLCommon table.fd td.num { text-align: right !important; white-space: nowrap; }
table.fd caption { caption-side: top; text-align: left; color: #444; padding-bottom: 4px; }
.fd-mark { font-weight: 700; white-space: nowrap; }
.fd-holds { color: #137333; }
.fd-fails { color: #b3261e; }
.fd-undecided { color: #777; }
.fd-findings { border-left: 4px solid #4a6fa5; background: #f6f8fb; padding: 0.5em 1em; margin: 0.6em 0 1em; }
.fd-findings li { margin: 0.25em 0; }
.fd-caption { color: #333; font-size: 13px; margin: 0.2em 0 1.4em 0; max-width: 70em; }
.fd-note { color: #555; font-size: 12px; }
details.fd-details > summary { cursor: pointer; color: #1a4f8b; margin: 0.4em 0; }
</style>
"""


def page_style():
    """The style of the report's tables, marks and captions (display it once, first)."""
    from IPython.display import HTML

    return HTML(CSS)


# --- one number -----------------------------------------------------------------------------------


def _missing(x) -> bool:
    if x is None or x is pd.NA or x is pd.NaT:
        return True
    try:
        return isinstance(x, float) and math.isnan(x)
    except TypeError:
        return False


def sig(x, digits: int = DIGITS) -> str:
    """``x`` to ``digits`` significant digits: fixed notation from 1e-3 to 1e6, scientific outside
    (``5.6e-05`` -> ``5.6e-5``); integers and integral floats below 1e6 as integers; '' for
    missing; strings and booleans unchanged."""
    if _missing(x):
        return ""
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x)) if abs(int(x)) < 10**6 else _sci(float(x), digits)
    if not isinstance(x, (float, np.floating)):
        return str(x)
    x = float(x)
    if not math.isfinite(x):
        return str(x)
    if x == 0:
        return "0"
    a = abs(x)
    if x.is_integer() and a < 10**6:
        return str(int(x))
    if 1e-3 <= a < 1e6:
        decimals = max(digits - 1 - math.floor(math.log10(a)), 0)
        s = f"{x:.{decimals}f}"
        # rounding can carry into a new digit (9.9996 -> 10.000): one decimal fewer then
        if len(s.replace("-", "").replace(".", "").lstrip("0")) > digits and decimals:
            s = f"{x:.{decimals - 1}f}"
        return _strip(s)
    return _sci(x, digits)


def _strip(s: str) -> str:
    """Trailing zeros of a decimal fraction dropped (0.5000 -> 0.5, 2.000 -> 2)."""
    return s.rstrip("0").rstrip(".") if "." in s else s


def _sci(x: float, digits: int) -> str:
    m, e = f"{x:.{max(digits - 1, 0)}e}".split("e")
    return f"{_strip(m)}e{int(e)}"


def pct(x, digits: int = 2) -> str:
    """A relative error (a fraction) in percent, ``digits`` significant, trailing zeros kept:
    0.0056 -> ``0.56 %``, 0.02 -> ``2.0 %``, 5.6e-8 -> ``5.6e-6 %``, 0 -> ``0 %``."""
    if _missing(x):
        return ""
    v = 100 * float(x)
    if v == 0 or not math.isfinite(v):
        return f"{sig(v)} %"
    v = float(f"{v:.{digits}g}")
    if 1e-3 <= abs(v) < 1e6:
        return f"{_fixed(v, digits)} %"
    return f"{_sci(v, digits)} %"


def seconds(x, digits: int = 3) -> str:
    """A time in s to ``digits`` significant digits in the unit that suits it: ``2.45 us``,
    ``12.3 ms``, ``1.20 s``, ``15.2 min``; below 1 ns in scientific seconds."""
    if _missing(x):
        return ""
    x = float(x)
    if x == 0 or not math.isfinite(x):
        return f"{sig(x)} s"
    x = float(f"{x:.{digits}g}")
    a = abs(x)
    if a < 1e-9:
        return f"{_sci(x, digits)} s"
    for unit, scale in (("min", 60.0), ("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9)):
        if a >= scale and not (unit == "min" and a < 600):
            return f"{_fixed(x / scale, digits)} {unit}"
    return f"{_sci(x, digits)} s"  # pragma: no cover


def _fixed(v: float, digits: int) -> str:
    """Fixed notation with ``digits`` significant digits, trailing zeros kept (1.20); a number of
    more integer digits is rounded to ``digits`` (12345 -> 12300)."""
    if v == 0:
        return "0"
    v = float(f"{v:.{digits}g}")
    e = math.floor(math.log10(abs(v)))
    if e >= digits - 1:
        return str(int(round(v)))
    return f"{v:.{digits - 1 - e}f}"


# --- verdicts --------------------------------------------------------------------------------------


MARKS = {True: ("&#10004;", "holds", "fd-holds"), False: ("&#10008;", "does not hold", "fd-fails"),
         None: ("?", "undecided", "fd-undecided")}


def _holds_key(holds):
    if _missing(holds) or holds is None or (isinstance(holds, str) and holds in ("", "None")):
        return None
    if isinstance(holds, str):
        return holds.strip().lower() == "true"
    return bool(holds)


def mark(holds, words: bool = True) -> str:
    """HTML of a verdict: a green tick "holds", a red cross "does not hold", a grey "? undecided"."""
    sym, word, cls = MARKS[_holds_key(holds)]
    return f'<span class="fd-mark {cls}">{sym}{" " + word if words else ""}</span>'


# --- tables ----------------------------------------------------------------------------------------

#: column name -> formatter, by pattern (first match wins); other float columns: :func:`sig`
KINDS = (
    (re.compile(r"(^|[_ ])pct([_ ]|$)|%"), lambda x: "" if _missing(x) else f"{sig(float(x), 3)} %"),
    (re.compile(r"(^|[_ ])(rel_)?error([_ ]|$)|^rel_|difference|tolerance"), pct),
    (re.compile(r"^us_per_step$|_us$"), lambda x: "" if _missing(x) else seconds(float(x) * 1e-6)),
    (re.compile(r"^(param_)?dt$|(^|_)(wall|loop|cpu)(_s)?$|_s$|^cpu at "), seconds),
)


def formatter(column: str, series: pd.Series | None = None):
    """The formatter of one column: by its name (:data:`KINDS`), else by its values (numbers to
    :data:`DIGITS` significant digits, integers whole, text as is)."""
    numeric = series is None or pd.api.types.is_numeric_dtype(series) or _numbers_as_text(series)
    for pattern, f in KINDS:
        if pattern.search(str(column)) and numeric:
            return f
    return sig


def _numbers_as_text(series: pd.Series) -> bool:
    """Is every non-empty value of an object column a number written as text?"""
    vals = [v for v in series if not _missing(v) and v != ""]
    return bool(vals) and all(isinstance(v, (int, float, np.integer, np.floating))
                              or (isinstance(v, str) and FLOAT_TEXT.match(v)) for v in vals)


#: a string that is a float (a table read with ``keep_default_na=False`` keeps a column of numbers
#: with empty cells as strings)
FLOAT_TEXT = re.compile(r"^\s*[-+]?(\d+\.\d*|\.\d+|\d+)([eE][-+]?\d+)?\s*$")


def _cell(value, f, root=None) -> tuple[str, bool]:
    """(escaped text, is it a number); a text's paths under the results folder ``root`` relative to it
    (:func:`fiberdem.paths.results_relative_text`: a failure message's kept run folder)."""
    if isinstance(value, str):
        if FLOAT_TEXT.match(value) and ("." in value or "e" in value.lower()):
            value = float(value)
        else:
            return html.escape(value if root is None else paths.results_relative_text(value, root)), False
    if isinstance(value, (bool, np.bool_)):
        return ("yes" if value else "no"), False
    try:
        text = f(value)
    except (TypeError, ValueError):
        text = str(value)
    return html.escape(text), isinstance(value, (int, float, np.integer, np.floating)) and not _missing(value)


def table(df: pd.DataFrame, formats: dict | None = None, caption: str | None = None, index: bool = False,
          html_columns=(), fold_above: int | None = None, summary: str | None = None, rename: dict | None = None):
    """``df`` as one complete HTML table (every row and column), numbers to the digits that matter.

    ``formats``: column -> callable (value -> text) or one of ``"pct"``, ``"sig"``, ``"seconds"``,
    ``"int"``, ``"text"``, overriding :func:`formatter`. ``html_columns``: columns whose values are
    HTML already (verdict marks). ``fold_above``: a table of more rows is folded under a
    ``<details>`` line (``summary``, default "the N rows"): complete, one click away.
    ``rename``: column -> header text. ``index``: show the index as leading columns."""
    from IPython.display import HTML

    return HTML(table_html(df, formats, caption, index, html_columns, fold_above, summary, rename))


NAMED = {"pct": pct, "sig": sig, "seconds": seconds, "int": lambda x: "" if _missing(x) else str(int(x)),
         "text": lambda x: "" if _missing(x) else str(x)}


def table_html(df: pd.DataFrame, formats: dict | None = None, caption: str | None = None, index: bool = False,
               html_columns=(), fold_above: int | None = None, summary: str | None = None,
               rename: dict | None = None) -> str:
    """The HTML text of :func:`table`."""
    if index:
        df = df.reset_index()
    formats = dict(formats or {})
    rename = dict(rename or {})
    cols = list(df.columns)
    fmt = {}
    for c in cols:
        f = formats.get(c)
        fmt[c] = NAMED[f] if isinstance(f, str) else (f or formatter(c, df[c]))
    root = paths.results()
    out = ['<div class="fd-table-wrap"><table class="fd">']
    if caption:
        out.append(f"<caption>{html.escape(caption)}</caption>")
    out.append("<thead><tr>" + "".join(f"<th>{html.escape(str(rename.get(c, c)))}</th>" for c in cols)
               + "</tr></thead><tbody>")
    for row in df.itertuples(index=False, name=None):
        cells = []
        for c, v in zip(cols, row):
            if c in html_columns:
                cells.append(f"<td>{'' if _missing(v) else v}</td>")
                continue
            text, is_num = _cell(v, fmt[c], root)
            cells.append(f'<td class="num">{text}</td>' if is_num else f"<td>{text}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    if df.empty:
        out.append(f'<tr><td colspan="{max(len(cols), 1)}" class="fd-note">no rows</td></tr>')
    out.append("</tbody></table></div>")
    text = "".join(out)
    if fold_above is not None and len(df) > fold_above:
        label = summary or f"the {len(df)} rows"
        text = f'<details class="fd-details"><summary>{html.escape(label)}</summary>{text}</details>'
    return text


# --- findings from a claims table ------------------------------------------------------------------


def benchmark_order(names) -> list[str]:
    """The distinct benchmark names of ``names`` in the registry's order (the paper's first)."""
    known = {b: i for i, b in enumerate(benchmark_names())}
    names = list(dict.fromkeys(names))
    return sorted(names, key=lambda b: (known.get(b, len(known)), names.index(b)))


def _variant_order(c: pd.DataFrame) -> list[str]:
    v = c[["variant", "engine"]].drop_duplicates()
    v = v.assign(k=v["engine"].map(order)).sort_values(["k", "variant"], kind="stable")
    return list(v["variant"])


def by_variant(df: pd.DataFrame, then=()) -> pd.DataFrame:
    """``df`` sorted by engine variant (native first, the order of the figures), then ``then``."""
    if df.empty:
        return df
    eng = df["engine"] if "engine" in df.columns else df["variant"].str.split("-").str[0]
    return (df.assign(_k=eng.map(order)).sort_values(["_k", "variant", *then], kind="stable")
            .drop(columns="_k").reset_index(drop=True))


def _and(items: list[str]) -> str:
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1] if items else ""


def claim_groups(c: pd.DataFrame):
    """(benchmark, condition, claim, rows of every variant) in the order of the claims table."""
    if c.empty:
        return
    keys = c[["benchmark", "condition", "claim"]].drop_duplicates()
    for b, cond, claim in keys.itertuples(index=False, name=None):
        yield b, cond, claim, c[(c["benchmark"] == b) & (c["condition"] == cond) & (c["claim"] == claim)]


def _outcome(g: pd.DataFrame) -> str:
    keys = [_holds_key(h) for h in g["holds"]]
    if all(k is True for k in keys):
        return "holds"
    if all(k is False for k in keys):
        return "fails"
    if all(k is None for k in keys):
        return "undecided"
    return "mixed"


def _measured_text(g: pd.DataFrame, order: list[str]) -> str:
    """What was measured: once if every variant measured the same text, else each text once with
    the variants that measured it."""
    g = g.assign(k=g["variant"].map({v: i for i, v in enumerate(order)})).sort_values("k")
    texts: dict[str, list[str]] = {}
    for _, r in g.iterrows():
        texts.setdefault(str(r["measured"]), []).append(str(r["variant"]))
    if len(texts) == 1:
        text = next(iter(texts))
        only = html.escape(str(g["variant"].iloc[0]))
        return html.escape(text) + (" in every engine variant" if len(g) > 1 else f" ({only})")
    return "; ".join(f"{html.escape(t)} ({html.escape(_and(vs))})" for t, vs in texts.items())


def findings_html(c: pd.DataFrame, notes: dict | None = None, headline: bool = True, lines: bool = True,
                  links: dict | None = None) -> str:
    """The findings a report opens with, from a claims table: per benchmark a headline (how many
    claims hold in every engine variant, how many in none, how many split), then one line per claim
    and condition with its verdict mark, where it holds and what was measured. ``notes``: condition
    (or claim) -> a sentence saying why, added to its lines. ``lines=False``: the headlines only.
    ``links``: benchmark -> the address of its report (its name becomes a link)."""
    notes = notes or {}
    links = links or {}
    if c.empty:
        return '<div class="fd-findings"><p>No claim to check: the tables have no result yet.</p></div>'
    out = ['<div class="fd-findings">']
    for bench in benchmark_order(c["benchmark"]):
        cb = c[c["benchmark"] == bench]
        order = _variant_order(cb)
        groups = list(claim_groups(cb))
        counts = {k: sum(_outcome(g) == k for *_, g in groups) for k in ("holds", "fails", "mixed", "undecided")}
        if headline:
            parts = [f"{counts['holds']} of {len(groups)} claims hold in every engine variant"]
            if counts["fails"]:
                parts.append(f"{counts['fails']} in none")
            if counts["mixed"]:
                parts.append(f"{counts['mixed']} in some")
            if counts["undecided"]:
                parts.append(f"{counts['undecided']} cannot be decided from these cases")
            # where the claims repeat under several conditions (readings of the paper) and the
            # outcome depends on the reading, say how many hold under each
            conds = list(dict.fromkeys(cb["condition"]))
            by_cond, held = [], []
            if 1 < len(conds) < len(groups):
                for cond in conds:
                    gs = [g for b, cd, _, g in groups if cd == cond]
                    n_hold = sum(_outcome(g) == "holds" for g in gs)
                    held.append(n_hold / len(gs))
                    by_cond.append(f"{html.escape(cond)}: {n_hold} of {len(gs)}")
                if len(set(held)) == 1:
                    by_cond = []
            variants = html.escape(", ".join(order))
            name = html.escape(bench)
            if bench in links:
                name = f'<a href="{html.escape(links[bench])}">{name}</a>'
            out.append(f"<p><b>{name}</b> ({len(order)} engine variants: {variants}): "
                       + "; ".join(parts) + (" (" + "; ".join(by_cond) + ")" if by_cond else "") + ".</p>")
        if not lines:
            continue
        conds = list(dict.fromkeys(cb["condition"]))
        nested = 1 < len(conds) < len(groups)  # the same claims under several readings: one list each
        out.append("<ul>")
        for cond in conds if nested else [None]:
            if nested:
                note = notes.get(cond)
                out.append(f"<li><i>{html.escape(cond)}</i>" + (f": {html.escape(note)}" if note else "") + "<ul>")
            for _, cd, claim, g in groups:
                if nested and cd != cond:
                    continue
                note = None if nested else (notes.get(cd) or notes.get(claim))
                where = f" <i>({html.escape(cd)})</i>" if cd and not nested else ""
                out.append(f"<li>{_outcome_mark(g, order)}: {html.escape(claim)}{where}. Measured: "
                           f"{_measured_text(g, order)}." + (f" {html.escape(note)}" if note else "") + "</li>")
            if nested:
                out.append("</ul></li>")
        out.append("</ul>")
    out.append("</div>")
    return "".join(out)


def _outcome_mark(g: pd.DataFrame, order: list[str]) -> str:
    o = _outcome(g)
    if o != "mixed":
        return {"holds": mark(True), "fails": mark(False), "undecided": mark(None)}[o]
    yes = [v for v in order if any(_holds_key(h) is True for h in g[g["variant"] == v]["holds"])]
    no = [v for v in order if any(_holds_key(h) is False for h in g[g["variant"] == v]["holds"])]
    return (f"{mark(True, words=False)} holds in {html.escape(_and(yes))}, {mark(False, words=False)} "
            f"not in {html.escape(_and(no))}")


def findings(c: pd.DataFrame, notes: dict | None = None, headline: bool = True, lines: bool = True,
             links: dict | None = None):
    """:func:`findings_html` for display."""
    from IPython.display import HTML

    return HTML(findings_html(c, notes, headline, lines, links))


def agreement_sentence(ag: pd.DataFrame) -> str:
    """One sentence on how closely the external engines agree with their native twins: the largest
    difference of one observable in one case, on the scale of the motion it measures (named), overall
    and per engine variant (:func:`agreement_summary`)."""
    s = agreement_summary(ag)
    if s.empty:
        return "No external-engine result to compare with the native engine yet."

    def worst(d):
        r = d.loc[d["max |difference|"].idxmax()]
        return (f"{sig(r['max |difference|'], 2)} {html.escape(str(r['worst scale']))} "
                f"({html.escape(r['benchmark'])}, {html.escape(r['quantity'])})")

    top = s.loc[s["max |difference|"].idxmax()]
    per = "; ".join(f"{html.escape(v)} {worst(d)}" for v, d in s.groupby("variant", sort=False))
    on = ("the scale of the motion the observable measures" if "scaled_difference" in ag
          else "the benchmark's error scale (the agreement table predates the motion's scales)")
    return (f"Each external engine against the native engine with the same integrator, parameters and "
            f"conventions, {int(s['cases'].sum())} comparisons of one observable in one case, each difference "
            f"stated on {on}: the largest is "
            f"{sig(top['max |difference|'], 2)} {html.escape(str(top['worst scale']))} "
            f"({html.escape(top['variant'])} vs {html.escape(top['native twin'])}, {html.escape(top['benchmark'])}, "
            f"{html.escape(top['quantity'])}: {sig(top['worst, in its unit'], 2)} in the observable's unit); "
            f"per engine variant: {per}.")


def claims_matrix(c: pd.DataFrame) -> pd.DataFrame:
    """One row per claim and condition, one column per engine variant (native first): the verdict
    mark, with what that variant measured when it differs from the first variant's (shown in the
    ``measured`` column). HTML cells: pass the variant columns as ``html_columns`` to :func:`table`."""
    if c.empty:
        return pd.DataFrame(columns=["benchmark", "condition", "claim", "measured"])
    order = _variant_order(c)
    rank = {b: i for i, b in enumerate(benchmark_order(c["benchmark"]))}
    c = c.assign(_k=c["benchmark"].map(rank)).sort_values("_k", kind="stable").drop(columns="_k")
    rows = []
    for b, cond, claim, g in claim_groups(c):
        by_v = {r["variant"]: r for _, r in g.iterrows()}
        first = next(by_v[v] for v in order if v in by_v)
        row = {"benchmark": b, "condition": cond, "claim": claim, "measured": str(first["measured"])}
        for v in order:
            if v not in by_v:
                row[v] = '<span class="fd-note" title="no result of this variant for this benchmark">&ndash;</span>'
                continue
            r = by_v[v]
            differs = str(r["measured"]) != row["measured"]
            row[v] = mark(r["holds"], words=False) + (
                f' <span class="fd-note">{html.escape(str(r["measured"]))}</span>' if differs else "")
        rows.append(row)
    return pd.DataFrame(rows, columns=["benchmark", "condition", "claim", "measured", *order])


def claims_table(c: pd.DataFrame, caption: str | None = None):
    """:func:`claims_matrix` as a complete HTML table."""
    m = claims_matrix(c)
    return table(m, html_columns=[v for v in m.columns if v not in ("benchmark", "condition", "claim", "measured")],
                 caption=caption, rename={"measured": f"measured ({_first(c)})"})


def _first(c: pd.DataFrame) -> str:
    order = _variant_order(c) if not c.empty else []
    return order[0] if order else "first variant"


def caption(text: str):
    """A figure's caption (what to look at), as HTML under the figure."""
    from IPython.display import HTML

    return HTML(f'<p class="fd-caption">{text}</p>')


# --- the study's tables, summarised ---------------------------------------------------------------


def sweep_tables(quick: bool = False, benchmark: str | None = None) -> dict:
    """sweep -> its written table (only the sweeps whose table exists; of ``benchmark`` if given)."""
    return {s: tables.read(s, quick) for s in sweep_names()
            if paths.table(s, quick).exists() and (benchmark is None or load(s).benchmark == benchmark)}


def case_counts(sweeps: dict) -> pd.DataFrame:
    """One row per sweep and engine variant: engine, integrator, engine version, cases, ok, failed."""
    rows = []
    for sweep, df in sweeps.items():
        if df.empty:
            continue
        d = df.drop_duplicates(["variant", "case_id"])
        for variant, g in d.groupby("variant", sort=False):
            versions = [v for v in dict.fromkeys(g["engine_version"].astype(str)) if v and v != "nan"]
            rows.append({"sweep": sweep, "variant": variant, "engine": g["engine"].iloc[0],
                         "integrator": g["integrator"].iloc[0], "engine version": ", ".join(versions),
                         "cases": len(g), "ok": int((g["status"] == "ok").sum()),
                         "failed": int((g["status"] != "ok").sum())})
    out = pd.DataFrame(rows, columns=["sweep", "variant", "engine", "integrator", "engine version", "cases", "ok",
                                      "failed"])
    if out.empty:
        return out
    k = out["engine"].map(order)
    return out.assign(_k=k).sort_values(["sweep", "_k", "variant"], kind="stable").drop(columns="_k")


def agreement_summary(ag: pd.DataFrame) -> pd.DataFrame:
    """Per benchmark, external variant, its native twin and quantity: cases compared, the scale the
    differences are stated on (:meth:`fiberdem.benchmarks.Benchmark.motion_scale`; several where it
    changes along the sweep), the median and the worst |difference| on it, the scale of the worst
    case, and that case's |difference| in the observable's own unit. An agreement table written before
    the scales were (no ``scaled_difference``) is stated in the benchmark's error scale."""
    cols = ["benchmark", "variant", "native twin", "quantity", "cases", "scale", "median |difference|",
            "max |difference|", "worst scale", "worst, in its unit"]
    if ag.empty:
        return pd.DataFrame(columns=cols)
    if "scaled_difference" in ag:
        a = ag.assign(d=ag["scaled_difference"].abs(), da=ag["abs_difference"].abs(),
                      what=ag["scale_of"].astype(str))
    else:
        a = ag.assign(d=ag["difference"].abs(), da=(ag["measured"] - ag["measured_native"]).abs(),
                      what="of the error scale")
    rows = []
    for (b, v, nv, q), g in a.groupby(["benchmark", "variant", "native_variant", "quantity"], sort=False):
        w = g.loc[g["d"].idxmax()]
        rows.append({"benchmark": b, "variant": v, "native twin": nv, "quantity": q, "cases": len(g),
                     "scale": "; ".join(dict.fromkeys(g["what"])), "median |difference|": float(g["d"].median()),
                     "max |difference|": float(w["d"]), "worst scale": w["what"],
                     "worst, in its unit": float(w["da"])})
    return pd.DataFrame(rows, columns=cols)


def provenance(sweeps: dict) -> str:
    """fiberdem version and commit(s) the tables' cases were run at, as a phrase."""
    commits, versions = [], []
    for df in sweeps.values():
        if df.empty:
            continue
        commits += [str(c) for c in df["git_commit"].dropna().unique()]
        versions += [str(v) for v in df["fiberdem_version"].dropna().unique()]
    commits = list(dict.fromkeys(c for c in commits if c and c != "nan"))
    versions = list(dict.fromkeys(versions))
    if not commits:
        return "fiberdem " + (", ".join(versions) or "(unknown version)")
    dirty = any(c.endswith("+dirty") for c in commits)
    short = list(dict.fromkeys(c.replace("+dirty", "")[:7] for c in commits))
    what = f"commit {short[0]}" if len(short) == 1 else f"commits {', '.join(short)}"
    return (f"fiberdem {', '.join(versions)} at {what}" + (" (with uncommitted changes)" if dirty else ""))


def source_note(names, quick: bool = False, sweeps: dict | None = None):
    """Where a report's numbers come from: links to its tables (relative to the reports folder),
    which study (full or the QUICK=1 subset) and the fiberdem commit of the cases."""
    from IPython.display import HTML


    links = []
    for n in names:
        p = paths.table(n, quick)
        links.append(f'<a href="../tables/{n}.csv">{html.escape(n)}.csv</a>' if p.exists()
                     else f"{html.escape(n)}.csv (not written)")
    which = "the QUICK=1 subset of the study" if quick else "the full study"
    prov = f"; cases run with {html.escape(provenance(sweeps))}" if sweeps else ""
    return HTML(f'<p class="fd-note">Numbers from {which}, tables {", ".join(links)} under '
                f"{html.escape(paths.results_relative(paths.tables(quick)))}/ of the results folder{prov}. This "
                "report reads the tables; it runs no case.</p>")


def heading(text: str, level: int = 2):
    """A heading as HTML output (for headings whose text comes from the data)."""
    from IPython.display import HTML

    return HTML(f"<h{level}>{html.escape(text)}</h{level}>")


def case_table(df: pd.DataFrame, grid, fold_above: int = 40):
    """Every case of a sweep table: variant, the grid's columns, quantity, measured, references and
    relative errors, status and message; complete, folded when long."""
    cols = ["variant", *[g for g in grid if g in df.columns], "quantity", "measured", "reference", "rel_error",
            "reference_discrete", "rel_error_discrete", "status", "message"]
    d = df[[c for c in cols if c in df.columns]]
    n_cases = d.drop_duplicates(["variant", *[g for g in grid if g in d.columns]]).shape[0] if len(d) else 0
    return table(d, fold_above=fold_above, summary=f"show all {len(d)} rows ({n_cases} cases x quantities)",
                 rename={"rel_error": "error vs reference", "rel_error_discrete": "error vs discrete model",
                         "reference_discrete": "discrete model"})


def failed_cases(df: pd.DataFrame):
    """The failed cases of a table with their messages, or one line saying there is none."""
    from IPython.display import HTML

    if df.empty or (df["status"] == "ok").all():
        return HTML('<p>No case failed.</p>')
    keep = [c for c in ("sweep", "variant", "case_id", "status", "message") if c in df.columns]
    bad = df[df["status"] != "ok"][keep].drop_duplicates()
    return table(bad)
