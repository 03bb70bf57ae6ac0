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
# # Taut string vs the Duffing equation (Sec. 3.2, Fig. 10)
#
# A completely flexible fiber of N spheres, fixed at both ends, released from rest on a sine of
# amplitude A. Measured: the period of the first mode from the zero crossings of its modal
# coordinate. Reference: the Duffing equation (Eq. 17, closed form). The frequency error is
# f / f_ref - 1 = T_ref / T - 1. Dotted lines in the amplitude figure: the exact linear beaded
# string against Duffing, the part of the error that is model reduction, not simulation.
#
# This report reads the study's tables; it runs no case.

# %%
import pandas as pd
from IPython.display import Image, Markdown, display

from fiberdem import paths
from fiberdem.study import claims, tables
from fiberdem.study.reports import quick_from_env

QUICK = quick_from_env()
df = tables.read("taut-string", QUICK)
print(f"study root: {paths.study_root(QUICK)}{'  (QUICK=1 subset)' if QUICK else ''}")
print("rows by variant and status:", df.groupby(["variant", "status"]).size().to_dict())

# %% [markdown]
# ## Fig. 10: frequency error vs N, one curve per amplitude

# %%
display(Image(filename=str(paths.figure("fig10-string-frequency", QUICK))))

# %% [markdown]
# ## Frequency error vs amplitude, one curve per N

# %%
display(Image(filename=str(paths.figure("string-error-vs-amplitude", QUICK))))

# %% [markdown]
# ## The paper's claim and what each engine measured
#
# Paper (Sec. 3.2): *"As the number of particles is increased, the errors are monotonically
# decreased and remain less than 2% over two orders of magnitude difference in initial amplitude."*

# %%
c = claims.check("taut-string", df)
for _, r in c.iterrows():
    display(Markdown(f"- **{r['variant']}** ({r['integrator']}), {r['condition']}: {r['claim']}: "
                     f"{r['measured']}: **{claims.verdict(r['holds'])}**"))
c

# %% [markdown]
# ## Frequency error (%) per variant, N and A

# %%
ok = df[df["status"] == "ok"].copy()
ok["freq_error_pct"] = 100 * (ok["reference"] / ok["measured"] - 1)
ok.pivot_table(index=["variant", "n_particles"], columns="amplitude", values="freq_error_pct").round(4)

# %% [markdown]
# ## Failed cases (with their messages)

# %%
bad = df[df["status"] != "ok"][["variant", "case_id", "status", "message"]]
bad if len(bad) else Markdown("No failed case.")
