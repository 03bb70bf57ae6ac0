"""Reports a reader reads: findings first, no code, every claim visible, tables complete and formatted.

Unit tests of :mod:`fiberdem.study.present` and of the audit (:func:`fiberdem.study.reports.audit`),
then the native-only QUICK=1 study of tests/conftest.py (every sweep, the tradeoff and stability
tables), every report rendered from it (and the benchmark template once), and the index; each
rendered page is audited (no code cell, no truncated table, no number of more than 6 significant
digits in a table, no tracker word) and every link of the index resolves. The study is built once
per test run and shared with tests/test_study.py (about two minutes on two cores).
"""

from __future__ import annotations

import html
import os

import pandas as pd
import pytest

from fiberdem.study import present as P
from fiberdem.study.reports import audit, significant_digits

# --- numbers ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("x, text", [
    (0.7597989999999999, "0.7598"), (0.00039000000000001125, "3.9e-4"), (8.590195282354403e-05, "8.59e-5"),
    (0.5, "0.5"), (200.0, "200"), (13, "13"), (-0.0028299, "-0.00283"), (1e-15, "1e-15"), (0.0, "0"),
    (9.99996, "10"), (float("nan"), ""), (None, ""), ("text", "text"), (True, "yes"),
])
def test_sig(x, text):
    assert P.sig(x) == text


@pytest.mark.parametrize("x, text", [
    (0.0056, "0.56 %"), (0.0204, "2.0 %"), (5.6e-8, "5.6e-6 %"), (-0.00066, "-0.066 %"), (0, "0 %"),
    (0.0145, "1.5 %"),
])
def test_pct(x, text):
    assert P.pct(x) == text


@pytest.mark.parametrize("x, text", [
    (2.45e-6, "2.45 us"), (0.0123, "12.3 ms"), (1.2, "1.20 s"), (0.7597989999999999, "760 ms"), (912.0, "15.2 min"),
    (0.0, "0 s"),
])
def test_seconds(x, text):
    assert P.seconds(x) == text


def test_significant_digits_of_printed_numbers():
    assert significant_digits("0.00039000000000001125") == 17
    assert significant_digits("8.590195282354403e-05") == 16
    assert significant_digits("0.56") == 2
    assert significant_digits("1.20") == 3
    assert significant_digits("-3.1e-14") == 2


# --- tables and verdicts ---------------------------------------------------------------------------


def test_table_is_complete_and_formatted_by_column():
    n = 500  # far beyond pandas' display.max_rows
    df = pd.DataFrame({"variant": ["native"] * n, "n_particles": range(n), "rel_error": [1 / 3e3] * n,
                       "wall_s": [0.7597989999999999] * n, "measured": [0.06330750480702847] * n})
    text = P.table_html(df)
    assert text.count("<tr>") == n + 1
    assert "..." not in text and "rows ×" not in text
    assert "0.033 %" in text and "760 ms" in text and "0.06331" in text
    a = audit(text)
    assert (a["truncated_tables"], a["raw_floats"]) == (0, 0), a


def test_long_table_folds_but_keeps_every_row():
    df = pd.DataFrame({"x": range(100)})
    text = P.table_html(df, fold_above=40)
    assert text.startswith("<details") and text.count("<tr>") == 101


def test_marks():
    assert "holds" in P.mark(True) and "fd-holds" in P.mark(True)
    assert "does not hold" in P.mark(False) and "fd-fails" in P.mark(False)
    assert "undecided" in P.mark(None) and "undecided" in P.mark(float("nan"))
    assert "fd-holds" in P.mark("True") and "fd-fails" in P.mark("False")


def _claims():
    rows = []
    for variant, engine in (("native", "native"), ("yade", "yade")):
        for cond, holds in (("damping_mass = particle", False), ("damping_mass = effective", True)):
            for claim in ("error <= 2.5 %", "error grows with beta"):
                rows.append({"benchmark": "rigid-impact", "variant": variant, "engine": engine,
                             "integrator": "symplectic-euler", "condition": cond, "claim": claim,
                             "measured": f"{claim}: {holds}", "holds": holds, "cases": 3, "failed": 0})
    rows.append({"benchmark": "taut-string", "variant": "native", "engine": "native", "integrator": "x",
                 "condition": "", "claim": "monotone", "measured": "2/2", "holds": True, "cases": 4, "failed": 0})
    rows.append({"benchmark": "taut-string", "variant": "yade", "engine": "yade", "integrator": "x",
                 "condition": "", "claim": "monotone", "measured": "1/2", "holds": False, "cases": 4, "failed": 0})
    return pd.DataFrame(rows)


def test_findings_say_which_reading_fails():
    text = P.findings_html(_claims(), notes={"damping_mass = particle": "The paper's reading."})
    assert "2 of 4 claims hold in every engine variant; 2 in none" in text
    assert "damping_mass = particle: 0 of 2; damping_mass = effective: 2 of 2" in text
    assert text.count(html.escape("The paper's reading.")) == 1  # once per reading, not once per claim
    assert "holds in native" in text and "not in yade" in text  # a split verdict names the variants
    assert "0 of 1 claims hold in every engine variant; 1 in some" in text


def test_claims_matrix_has_one_row_per_claim_and_a_column_per_variant():
    m = P.claims_matrix(_claims())
    assert len(m) == 5 and list(m.columns[-2:]) == ["native", "yade"]
    assert m["benchmark"].tolist()[0] == "rigid-impact"


# --- the audit itself ------------------------------------------------------------------------------


def test_audit_finds_what_a_reader_must_not_see():
    cut = pd.DataFrame({"x": ["0.00039000000000001125"] * 200}).to_html(max_rows=10, show_dimensions=True)
    page = ('<div class="jp-InputArea-editor">import x</div>' + cut
            + "<p>Speed against accuracy (issue 6)</p><style>.a{color:#111}</style>")
    a = audit(page)
    assert a["code_cells"] == 1
    assert a["truncated_tables"] == 1
    assert a["raw_floats"] > 0
    assert a["tracker_words"] == 1  # the CSS colour is not a tracker reference
    clean = audit("<table><tr><td>0.56 %</td><td>fiberdem-native 0.1.0</td><td>7f13b9c</td></tr></table>")
    assert {k: v for k, v in clean.items() if k != "examples"} == dict.fromkeys(
        ("code_cells", "truncated_tables", "raw_floats", "tracker_words"), 0)


# --- rendered from a native QUICK=1 study ----------------------------------------------------------

@pytest.fixture
def study(native_quick_study):
    """The native-only QUICK=1 study of tests/conftest.py (shared with tests/test_study.py), its
    reports and index rendered."""
    return native_quick_study


def test_every_report_is_clean(study):
    bad = {}
    for name, path in {**study["reports"], "index": study["index"]}.items():
        a = audit(path.read_text(encoding="utf-8"))
        counts = {k: v for k, v in a.items() if k != "examples"}
        if any(counts.values()):
            bad[name] = a
    assert bad == {}


def test_index_links_resolve_and_reach_every_report_and_table(study):
    from fiberdem.study.index import broken_links, links

    index = study["index"]
    assert broken_links(index) == []
    hrefs = set(links(index.read_text(encoding="utf-8")))
    for name, path in study["reports"].items():
        if not name.startswith("_"):
            assert path.name in hrefs, name
    for csv in (study["root"] / "quick" / "tables").glob("*.csv"):
        assert f"../tables/{csv.name}" in hrefs
    assert any(h.startswith("../figures/") for h in hrefs)


def test_every_claim_is_visible_in_the_overview_and_the_index(study):
    from fiberdem.study import claims, tables
    from fiberdem.study.sweeps import sweep_names

    pages = {"overview": study["reports"]["overview"].read_text(encoding="utf-8"),
             "index": study["index"].read_text(encoding="utf-8")}
    os.environ["FIBERDEM_RESULTS"], old = str(study["root"]), os.environ.get("FIBERDEM_RESULTS")
    try:
        allc = pd.concat([claims.check(s, tables.read(s, True)) for s in sweep_names()], ignore_index=True)
    finally:
        if old is None:
            del os.environ["FIBERDEM_RESULTS"]
        else:
            os.environ["FIBERDEM_RESULTS"] = old
    assert len(allc)
    for name, text in pages.items():
        shown = html.unescape(text)  # the text a reader sees (nbconvert writes an apostrophe as it is)
        for claim in allc["claim"].unique():
            assert claim in shown, (name, claim)


def test_reports_open_with_their_findings(study):
    """The findings come before the first figure and the first table of every benchmark report."""
    for name, path in study["reports"].items():
        if name in ("overview", "tradeoff", "index"):
            continue
        text = path.read_text(encoding="utf-8")
        body = text[text.index("<body"):]
        first = body.index("fd-findings")
        assert first < body.index("<img"), name
        assert first < body.index('<table class="fd"'), name
