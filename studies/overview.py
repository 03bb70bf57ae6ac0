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
# The paper's three benchmarks run in the native engine, LIGGGHTS and YADE from one scene, against
# exact references. Per benchmark: [rigid impact](rigid_impact.html) (Fig. 7, 8),
# [taut string](taut_string.html) (Fig. 10), [hanging chain](hanging_chain.html) (Fig. 12).
#
# This report reads the study's tables (`results/tables/*.csv`); it runs no case.

# %%
import pandas as pd
from IPython.display import Image, Markdown, display

from fiberdem import paths
from fiberdem.study import claims, tables
from fiberdem.study.reports import quick_from_env
from fiberdem.study.sweeps import sweep_names

QUICK = quick_from_env()
print(f"study root: {paths.study_root(QUICK)}{'  (QUICK=1 subset)' if QUICK else ''}")

# %% [markdown]
# ## Engines

# %%
eng = tables.read("engines", QUICK)
for _, r in eng.iterrows():
    if not r["available"]:
        display(Markdown(f"- **{r['engine']}: missing**, {r['reason']}; install: `{r['install']}`"))
eng

# %% [markdown]
# ## Cases per sweep, variant and status

# %%
sweeps = {s: tables.read(s, QUICK) for s in sweep_names() if paths.table(s, QUICK).exists()}
counts = pd.concat([d.drop_duplicates(["variant", "case_id"]) for d in sweeps.values()])
counts.pivot_table(index=["sweep", "variant", "engine", "integrator"], columns="status", values="case_id",
                   aggfunc="count", fill_value=0)

# %% [markdown]
# ## The paper's claims, per engine variant

# %%
allc = pd.concat([claims.check(s, d) for s, d in sweeps.items()], ignore_index=True)
allc["verdict"] = allc["holds"].map(claims.verdict)
for bench, g in allc.groupby("benchmark", sort=False):
    n_ok = (g["holds"] == True).sum()  # noqa: E712
    display(Markdown(f"**{bench}**: {n_ok} of {len(g)} checks hold"))
allc[["benchmark", "variant", "integrator", "condition", "claim", "measured", "verdict"]]

# %% [markdown]
# ## Cross-engine agreement
#
# Each LIGGGHTS and YADE row against the native row with the same integrator and parameters:
# the difference of their errors, in % of the benchmark's error scale.

# %%
display(Image(filename=str(paths.figure("cross-engine-agreement", QUICK))))
ag = tables.read("agreement", QUICK)
if len(ag):
    ag = ag.assign(abs_diff_pct=100 * ag["difference"].abs())
    display(ag.groupby(["benchmark", "variant", "native_variant", "quantity"])["abs_diff_pct"]
            .agg(["count", "median", "max"]))
else:
    display(Markdown("No external-engine rows to compare yet."))

# %% [markdown]
# ## Failed cases

# %%
bad = pd.concat([d[d["status"] != "ok"] for d in sweeps.values()])
bad = bad[["sweep", "variant", "case_id", "status", "message"]].drop_duplicates()
bad if len(bad) else Markdown("No failed case.")
