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
# # Rigid fiber hitting a plate (Sec. 3.1, Fig. 7 and 8)
#
# A rigid fiber of 5 spheres (Table 1) falls at V- = -2 m/s on a frictionless plate at the angle
# beta from the vertical. Measured: the centre-of-mass velocity V+ and the angular velocity omega+
# at the end of the first contact, against Eq. 14-15 with the model's own inertia. Errors of V+ are
# relative to |V-| (V+ changes sign near 43 deg). Two readings of Eq. 6: the damping computed from
# the sphere's mass (the paper) or from the bar's effective mass at the contact (exact restitution).
#
# This report reads the study's tables (`fiberdem study tables`); it runs no case.

# %%
import pandas as pd
from IPython.display import Image, Markdown, display

from fiberdem import paths
from fiberdem.study import claims, tables
from fiberdem.study.reports import quick_from_env

QUICK = quick_from_env()
df = tables.read("rigid-impact", QUICK)
print(f"study root: {paths.study_root(QUICK)}{'  (QUICK=1 subset)' if QUICK else ''}")
print(f"{df['case_id'].nunique()} cases x variants, rows by status:", df.groupby(["variant", "status"]).size().to_dict())

# %% [markdown]
# ## Fig. 7: V+ and its error vs beta

# %%
display(Image(filename=str(paths.figure("fig07-velocity", QUICK))))

# %% [markdown]
# ## Fig. 8: omega+ and its error vs beta

# %%
display(Image(filename=str(paths.figure("fig08-angular-velocity", QUICK))))

# %% [markdown]
# ## The paper's claim and what each engine measured
#
# Paper (Sec. 3.1): *"The error generally increases with increasing bar angle and reaches a maximum
# of approximately 2%."* The reading used here is in `fiberdem/study/claims.py`.

# %%
c = claims.check("rigid-impact", df)
for _, r in c.iterrows():
    display(Markdown(f"- **{r['variant']}** ({r['integrator']}), {r['condition']}: {r['claim']}: "
                     f"{r['measured']}: **{claims.verdict(r['holds'])}**"))
c

# %% [markdown]
# ## Largest errors per variant (%)

# %%
ok = df[df["status"] == "ok"].copy()
ok["abs_error_pct"] = 100 * ok["rel_error"].abs()
ok.pivot_table(index=["variant", "damping_mass"], columns="quantity", values="abs_error_pct", aggfunc="max").round(3)

# %% [markdown]
# ## Failed cases (with their messages)

# %%
bad = df[df["status"] != "ok"][["variant", "case_id", "status", "message"]].drop_duplicates()
bad if len(bad) else Markdown("No failed case.")
