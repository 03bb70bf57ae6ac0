# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %%
# The report of a benchmark that has no notebook of its own: `fiberdem study report` renders this
# template once per such benchmark (named in the environment, FIBERDEM_REPORT_BENCHMARK). Everything
# a reader sees is output: the title and the findings from the benchmark's claims, the generic error
# figure of each of its sweeps, the tables, and the benchmark's own description last. The HTML shows
# the outputs only; this code stays in the notebook.
import sys

import pandas as pd
from IPython.display import HTML, Image, Markdown, display

from fiberdem import paths
from fiberdem.benchmarks import get_benchmark
from fiberdem.study import claims
from fiberdem.study import present as P
from fiberdem.study.figures import PAPER_FIGURES, sweep_axis
from fiberdem.study.reports import benchmark_from_env, quick_from_env
from fiberdem.study.sweeps import load

QUICK = quick_from_env()
bench = get_benchmark(benchmark_from_env())
sweeps = P.sweep_tables(QUICK, benchmark=bench.name)
c = pd.concat([claims.check(s, d) for s, d in sweeps.items()], ignore_index=True) if sweeps else pd.DataFrame()
display(P.page_style())
display(P.heading(bench.title or bench.name, 1))
display(HTML(f"<p>The benchmark <code>{bench.name}</code> in every engine that ran it: which of its claims "
             "hold, in which engine, and how its error moves along the sweep.</p>"))
display(P.heading("Findings"))
if c.empty:
    display(HTML("<p>This benchmark states no claim; its errors are in the figures and tables below.</p>"))
else:
    display(P.findings(c))
display(P.source_note([*sweeps, *[f"analytic-{s}" for s in sweeps if paths.table(f"analytic-{s}", QUICK).exists()]],
                      QUICK, sweeps))

# %%
display(P.heading("Figures"))
for name, (owner, draw) in PAPER_FIGURES.items():  # the figures registered with this benchmark first
    if owner == bench.name and paths.figure(name, QUICK).exists():
        display(Image(filename=str(paths.figure(name, QUICK))))
        display(P.caption(f"<b>{name}</b>: " + (draw.__doc__ or "the measured quantity of every engine variant "
                                                "against the benchmark's exact curve (black line).")))
for sweep in sweeps:
    display(Image(filename=str(paths.figure(f"error-{sweep}", QUICK))))
    axis = sweep_axis(load(sweep))
    display(P.caption(
        f"<b>{sweep}: |relative error| against {axis}</b>, one panel per measured quantity, one line per "
        "engine variant, the worst case over the sweep's other parameters; solid against the benchmark's "
        "reference, dotted against the exact discrete model. What to look at: where solid and dotted lines "
        "part, the error is the model's (discretisation), not the engine's; lines of different engines on "
        "top of each other mean the engines agree."))

# %%
if not c.empty:
    display(P.heading("The claims, per engine variant"))
    display(HTML("<p>A mark per engine variant; a variant's measurement is shown where it differs from the "
                 "first one.</p>"))
    display(P.claims_table(c))

# %%
display(P.heading("Tables"))
for sweep, df in sweeps.items():
    ok = df[df["status"] == "ok"]
    if len(ok):
        worst = ok.assign(e=ok["rel_error"].abs(), d=ok["rel_error_discrete"].abs())
        worst = worst.groupby(["variant", "engine", "integrator", "quantity"], sort=False)[["e", "d"]].max()
        display(HTML(f"<p>{sweep}: the largest |relative error| per engine variant and quantity, over every "
                     "case.</p>"))
        display(P.table(P.by_variant(worst.reset_index()).drop(columns="engine"), formats={"e": "pct", "d": "pct"},
                        rename={"e": "max |error| vs reference", "d": "max |error| vs discrete model"}))
    display(HTML(f"<p>{sweep}: failed cases, with their messages:</p>"))
    display(P.failed_cases(df))
    display(HTML(f"<p>{sweep}: every case, measured, references and relative errors.</p>"))
    display(P.case_table(df, list(load(sweep).grid)))

# %%
display(P.heading("About the benchmark"))
doc = sys.modules[type(bench).__module__].__doc__ or type(bench).__doc__ or ""
display(Markdown(doc.replace("``", "`")))
