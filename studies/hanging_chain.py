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
# # Hanging chain vs Bessel modes (Sec. 3.2, Fig. 12)
#
# A completely flexible fiber hanging under gravity from its fixed top sphere, started in the J0
# shape of mode n (Eq. 20). Measured: the period of the projection on the discrete mode shape.
# Reference: Eq. 21, T_n = 4 pi / k_n sqrt(L / g). Two readings of the length L: `span` = (N-1) a,
# the paper's (a first-order error of about +25/N %), and `edge` = (N-1/2) a (second order; see
# NOTES.md). Dotted lines: the exact discrete chain against Eq. 21, the error the model has at any dt.
#
# This report reads the study's tables; it runs no case.

# %%
import pandas as pd
from IPython.display import Image, Markdown, display

from fiberdem import paths
from fiberdem.study import claims, tables
from fiberdem.study.reports import quick_from_env

QUICK = quick_from_env()
df = tables.read("hanging-chain", QUICK)
print(f"study root: {paths.study_root(QUICK)}{'  (QUICK=1 subset)' if QUICK else ''}")
print("rows by variant and status:", df.groupby(["variant", "status"]).size().to_dict())

# %% [markdown]
# ## Fig. 12: period error vs N, one curve per mode

# %%
display(Image(filename=str(paths.figure("fig12-hanging-period", QUICK))))

# %% [markdown]
# ## The paper's claim and what each engine measured
#
# Paper (Sec. 3.2): *"All errors are monotonically decreased and further are converged certain
# values, as the number of particles is increased. It is interesting that the error of the 2nd mode
# is smaller than that of the 1st mode, however, the errors are all within 5% for a sufficient number
# of particles."*

# %%
c = claims.check("hanging-chain", df)
for _, r in c.iterrows():
    display(Markdown(f"- **{r['variant']}** ({r['integrator']}), {r['condition']}: {r['claim']}: "
                     f"{r['measured']}: **{claims.verdict(r['holds'])}**"))
c

# %% [markdown]
# ## Period error (%) per variant, length reading, N and mode

# %%
ok = df[df["status"] == "ok"].copy()
ok["period_error_pct"] = 100 * ok["rel_error"]
ok.pivot_table(index=["variant", "length_convention", "n_particles"], columns="mode",
               values="period_error_pct").round(4)

# %% [markdown]
# ## Failed cases (with their messages)

# %%
bad = df[df["status"] != "ok"][["variant", "case_id", "status", "message"]]
bad if len(bad) else Markdown("No failed case.")
