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
# # Taut string against the Duffing equation (Sec. 3.2, Fig. 10)
#
# A flexible fiber of N spheres, fixed at both ends and released from rest on a sine of amplitude A:
# does its frequency stay within the paper's 2 % of the Duffing equation (Eq. 17), and does the error
# fall as N grows?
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
SWEEP = "taut-string"
df = P.sweep_tables(QUICK)[SWEEP]
c = claims.check(SWEEP, df)
display(P.page_style())
display(P.findings(c, notes={
    "|frequency error| decreases monotonically with N": "The error is the beaded string's dispersion (it "
    "falls as 1/N^2) plus the Duffing model's own error at large amplitude, which N does not remove.",
}))
display(P.source_note([SWEEP, f"analytic-{SWEEP}"], QUICK, {SWEEP: df}))

# %% [markdown]
# ## Figures

# %%
display(Image(filename=str(paths.figure("fig10-string-frequency", QUICK))))

# %% [markdown]
# **Fig. 10: |frequency error| against N**, one line per amplitude, one panel per engine variant; the
# dotted line is the paper's 2 %. What to look at: every point under the dotted line and every line
# falling to the right is the paper's claim; panels that look alike are engines that agree.

# %%
display(Image(filename=str(paths.figure("string-error-vs-amplitude", QUICK))))

# %% [markdown]
# **Frequency error against amplitude**, one line per N. Dotted: the exact linear beaded string
# against Duffing, the part of the error that is model reduction (discrete string against the
# continuum) rather than time stepping. Where a solid line sits on its dotted one, the simulation adds
# nothing to the error; the rise at large A is the Duffing equation's own approximation.

# %% [markdown]
# ## The paper's claim, per engine variant
#
# Paper (Sec. 3.2): *"As the number of particles is increased, the errors are monotonically
# decreased and remain less than 2% over two orders of magnitude difference in initial amplitude."*
# Read as |frequency error| < 2 % at every N and A, and |error| strictly decreasing in N at each A.
# A mark per engine variant; a variant's measurement is shown where it differs from the first one.

# %%
P.claims_table(c)

# %% [markdown]
# ## Tables
#
# Frequency error f / f_ref - 1 = T_ref / T - 1 against Duffing (Eq. 17), per engine variant, N
# (rows) and amplitude A / L (columns).

# %%
ok = df[df["status"] == "ok"].copy()
ok["freq_error"] = ok["reference"] / ok["measured"] - 1
pv = ok.pivot_table(index=["variant", "n_particles"], columns="amplitude", values="freq_error").reset_index()
pv = P.by_variant(pv, ["n_particles"])
amps = [a for a in pv.columns if a not in ("variant", "n_particles")]
P.table(pv, formats={a: "pct" for a in amps}, rename={"n_particles": "N", **{a: f"A = {a:g} L" for a in amps}})

# %% [markdown]
# Failed cases, with their messages:

# %%
P.failed_cases(df)

# %% [markdown]
# Every case: the period measured, Duffing's (the reference), the exact linear beaded string's (the
# discrete model) and the relative errors of the period against both.

# %%
P.case_table(df, list(load(SWEEP).grid))

# %% [markdown]
# ## How it was run
#
# N spheres from x = 0 to L, the two ends fixed, the free ones of mass rho a; bonds with the axial
# stiffness EA and the pre-tension T0; no dashpots, no gravity, no contacts. Start: at rest on
# y = A sin(pi x / L). Measured: the period of the first mode, from the zero crossings of its modal
# coordinate over many cycles. Reference: the Duffing equation (Eq. 17) in closed form; the exact
# linear period of the beaded string tells the discrete model's own error apart.
