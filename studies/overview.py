# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # fiberdem cross-validation study: overview
#
# The paper's benchmarks run in every engine from one scene description, against exact references:
# which of the paper's claims hold, in which engine, and how closely the engines agree. Each
# benchmark has its own report (linked from its name below), with its figures and every case.
#
# ## Findings

# %%
# The HTML a reader opens shows the outputs only; this code stays in the notebook.
import pandas as pd
from IPython.display import HTML, Image, display

from fiberdem import paths
from fiberdem.study import claims, tables
from fiberdem.study import present as P
from fiberdem.study.reports import quick_from_env, report_names

QUICK = quick_from_env()
sweeps = P.sweep_tables(QUICK)
allc = pd.concat([claims.check(s, d) for s, d in sweeps.items()], ignore_index=True)
reports = set(report_names())
links = {b: f"{b.replace('-', '_')}.html" for b in dict.fromkeys(allc["benchmark"]) if b.replace("-", "_") in reports}
ag = tables.read("agreement", QUICK) if paths.table("agreement", QUICK).exists() else pd.DataFrame()
display(P.page_style())
display(P.findings(allc, links=links))
display(HTML(f"<p><b>Engines agree</b>: {P.agreement_sentence(ag)}</p>"))
display(P.source_note([*sweeps, "agreement", "engines"], QUICK, sweeps))

# %% [markdown]
# ## Every claim, per engine variant
#
# One row per claim of the paper and reading of it (the condition), one column per engine variant:
# a green tick holds, a red cross does not, a grey question mark cannot be decided from the cases
# run. The measurement shown is the first variant's; another variant's is shown where it differs.

# %%
P.claims_table(allc)

# %% [markdown]
# ## Cross-engine agreement

# %%
display(Image(filename=str(paths.figure("cross-engine-agreement", QUICK))))

# %% [markdown]
# **Each external engine against the native engine** with the same integrator and parameters: the
# difference of one observable per case over the scale of the motion it measures (the table's
# *scale* column says what that is: |V-| for the rigid impact's V+, the distance travelled or the
# body's length for the incline's slip, the reference period for a period), on a log axis
# (dotted: double-precision epsilon; exact zeros are drawn at the bottom). What to look at: points
# near or below the dotted line are round-off, which means the two engines run the same model; a point
# far above it would be a real difference between engines.

# %%
P.table(P.agreement_summary(ag), formats={"median |difference|": lambda x: P.sig(x, 2),
                                          "max |difference|": lambda x: P.sig(x, 2),
                                          "worst, in its unit": lambda x: P.sig(x, 2)})

# %% [markdown]
# ## Engines and cases

# %%
eng = tables.read("engines", QUICK)
for _, r in eng[~eng["available"].astype(bool)].iterrows():
    display(HTML(f"<p><b>{r['engine']}: missing</b>, {r['reason']}; install with <code>{r['install']}</code></p>"))
P.table(eng[["engine", "available", "version", "install"]])

# %%
P.table(P.case_counts(sweeps))

# %% [markdown]
# Failed cases, with their messages:

# %%
P.failed_cases(pd.concat(sweeps.values(), ignore_index=True) if sweeps else pd.DataFrame())
