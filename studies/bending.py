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
# # Bending-stiff fibers: the angle and beam formulations against beam theory
#
# The three bending benchmarks side by side: the pinned stiff string against Fletcher's
# f_n = n c/(2L) sqrt(1 + B n^2), the cantilever's modes 1-3 against Euler-Bernoulli, and the
# cantilever under a tip load against the elastica, each in the angle formulation (three-body
# springs) and the beam formulation (moment-carrying bonds, sphere rotations), in every engine that
# runs them. Which formulation converges faster, and at what cost per step?
#
# ## Findings

# %%
# The HTML a reader opens shows the outputs only; this code stays in the notebook.
import numpy as np
import pandas as pd
from IPython.display import HTML, Image, display

from fiberdem import paths
from fiberdem.benchmarks._bending_claims import observed_orders
from fiberdem.study import claims
from fiberdem.study import present as P
from fiberdem.study.figures import PAPER_FIGURES
from fiberdem.study.reports import quick_from_env

QUICK = quick_from_env()
SWEEPS = ("stiff-string", "cantilever-modes", "cantilever-static")
tables = {s: d for s, d in P.sweep_tables(QUICK).items() if s in SWEEPS}
c = pd.concat([claims.check(s, d) for s, d in tables.items()], ignore_index=True) if tables else pd.DataFrame()
display(P.page_style())
if c.empty:
    display(HTML("<p>No bending sweep has results yet.</p>"))
else:
    display(P.findings(c))
display(P.source_note(list(tables), QUICK, tables))

# %% [markdown]
# ## Which formulation converges faster, and at what cost per step
#
# Per benchmark and engine variant: the largest |relative error| against the continuum reference at
# each N (over the modes, B or loads of the sweep), the observed order of that error between
# consecutive N from 25 on (the median over modes and B), the time step the scene's stability limit
# allows (dt = dt_fraction T_min) and the cost of a step (median us per step of the runs at that N).
# The beam's shear springs and rotations add stiffer modes than the angle's, so its step is smaller
# at the same N.

# %%
rows = []
for sweep, df in tables.items():
    ok = df[df["status"] == "ok"].copy()
    if ok.empty:
        continue
    ok["err"] = ok["rel_error"].abs()
    ok["err_d"] = ok["rel_error_discrete"].abs()
    series = [k for k in ("mode", "bending_stiffness", "tip_load", "quantity") if k in ok and ok[k].nunique() > 1]
    for (variant, model), g in ok.groupby(["variant", "bending_model"], sort=False):
        orders = observed_orders(g[g["n_particles"] >= 25], series or ["variant"])
        for n, h in g.groupby("n_particles"):
            rows.append({"benchmark": sweep, "variant": variant, "formulation": model, "N": int(n),
                         "max |error| vs continuum": h["err"].max(),
                         "max |error| vs discrete model": h["err_d"].max(),
                         "observed order": (orders[orders["n_to"] == n]["order"].median()
                                            if len(orders) else np.nan),
                         "dt (s)": h["dt"].median(), "us per step": h["us_per_step"].median()})
cmp = pd.DataFrame(rows)
if cmp.empty:
    display(HTML("<p>No results yet.</p>"))
else:
    display(P.table(cmp, formats={"max |error| vs continuum": "pct", "max |error| vs discrete model": "sig",
                                  "observed order": "sig", "dt (s)": "sig", "us per step": "sig"},
                    fold_above=60))

# %% [markdown]
# ## Figures

# %%
for name, (owner, draw) in PAPER_FIGURES.items():
    if owner in SWEEPS and paths.figure(name, QUICK).exists():
        display(Image(filename=str(paths.figure(name, QUICK))))
        display(P.caption(f"<b>{name}</b>: " + " ".join((draw.__doc__ or "").split())))

# %% [markdown]
# ## The claims, per engine variant
#
# A mark per engine variant and formulation; a variant's measurement is shown where it differs from
# the first one.

# %%
if not c.empty:
    display(P.claims_table(c))
