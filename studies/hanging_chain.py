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
# # Hanging chain against the Bessel modes (Sec. 3.2, Fig. 12)
#
# A flexible fiber hanging under gravity from its fixed top sphere, started in the shape of mode n:
# is its period within the paper's 5 % of Eq. 21 for enough spheres, with mode 2 better than mode 1
# and every error falling with N?
#
# ## Findings

# %%
# The HTML a reader opens shows the outputs only; this code stays in the notebook.
from IPython.display import Image, display

from fiberdem import paths
from fiberdem.study import claims
from fiberdem.study import present as P
from fiberdem.study.reports import quick_from_env
from fiberdem.study.sweeps import load

QUICK = quick_from_env()
SWEEP = "hanging-chain"
df = P.sweep_tables(QUICK)[SWEEP]
c = claims.check(SWEEP, df)
display(P.page_style())
display(P.findings(c, notes={
    "L = (N-1) a (paper)": "The paper's length, centre of the top sphere to centre of the last, is half a "
    "spacing short of the hanging chain's: a first-order error of about +25/N % in every mode, which is "
    "what falls with N here.",
    "L = (N-1/2) a": "Counting the last sphere's half spacing removes the first-order error; what is left is "
    "second order in 1/N, far smaller, so which mode comes out better is decided by that small remainder.",
}))
display(P.source_note([SWEEP, f"analytic-{SWEEP}"], QUICK, {SWEEP: df}))

# %% [markdown]
# ## Figure

# %%
display(Image(filename=str(paths.figure("fig12-hanging-period", QUICK))))

# %% [markdown]
# **Fig. 12: |period error| against N against Eq. 21**, one line per mode, one column per engine
# variant; top row with the paper's L = (N-1) a, bottom row with L = (N-1/2) a; the dotted line at
# 5 % is the paper's bound; the thin dotted curves are the exact discrete chain against Eq. 21 (the
# error the model has at any time step). What to look at: the solid points on their dotted curves
# (the simulation adds nothing to the model's error), the top row's lines falling as 1/N, the bottom
# row's far lower.

# %% [markdown]
# ## The paper's claims, per engine variant
#
# Paper (Sec. 3.2): *"All errors are monotonically decreased and further are converged certain
# values, as the number of particles is increased. It is interesting that the error of the 2nd mode
# is smaller than that of the 1st mode, however, the errors are all within 5% for a sufficient number
# of particles."* Read as |error| < 5 % for every mode at the largest N of the sweep, |error of
# mode 2| < |error of mode 1| at every N, and |error| strictly decreasing in N for each mode. A mark
# per engine variant; a variant's measurement is shown where it differs from the first one.

# %%
P.claims_table(c)

# %% [markdown]
# ## Tables
#
# Period error against Eq. 21 per engine variant, length reading and N (rows) and mode (columns).

# %%
ok = df[df["status"] == "ok"]
pv = ok.pivot_table(index=["variant", "length_convention", "n_particles"], columns="mode",
                    values="rel_error").reset_index()
pv = P.by_variant(pv, ["length_convention", "n_particles"])
modes = [m for m in pv.columns if m not in ("variant", "length_convention", "n_particles")]
P.table(pv, formats={m: "pct" for m in modes}, fold_above=60,
        summary=f"show all {len(pv)} rows (one per variant, length reading and N)",
        rename={"length_convention": "L", "n_particles": "N", **{m: f"mode {m}" for m in modes}})

# %% [markdown]
# `span`: L = (N-1) a (the paper's); `edge`: L = (N-1/2) a.
#
# Failed cases, with their messages:

# %%
P.failed_cases(df)

# %% [markdown]
# Every case: the period measured (s), Eq. 21's, the exact discrete chain's and the relative errors
# against both.

# %%
P.case_table(df, list(load(SWEEP).grid))

# %% [markdown]
# ## How it was run
#
# N equal spheres hang on a vertical line below the fixed top sphere, spacing a, under gravity; each
# bond's rest length is compensated for the weight it carries, so the chain hangs at exactly spacing
# a. Start: at rest, displaced horizontally by the J0 shape of mode n (Eq. 20) with a small amplitude.
# Measured: the period of the projection of the horizontal displacements on the exact discrete mode
# shape, from its zero crossings. References: Eq. 21, T_n = 4 pi / k_n sqrt(L / g), and the exact
# eigenperiod of the discrete chain.
