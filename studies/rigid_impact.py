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
# A rigid fiber of 5 spheres (Table 1) falls at V- = -2 m/s on a frictionless plate, tilted by beta
# from the vertical: do its velocity V+ and angular velocity omega+ after the impact come within the
# paper's "approximately 2 %" of Eq. 14-15, with the error growing with beta?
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
SWEEP = "rigid-impact"
df = P.sweep_tables(QUICK)[SWEEP]
c = claims.check(SWEEP, df)
display(P.page_style())
display(P.findings(c, notes={
    "damping_mass = particle": "The paper's reading of Eq. 6: the dashpot sized with one sphere's mass, while "
    "the contact decelerates the bar's effective mass at the contact point; the bar's restitution is then "
    "0.954 instead of 0.9 at beta = 0, an error of the contact law rather than of the integration.",
    "damping_mass = effective": "Eq. 6 with the bar's effective mass 1/(1/M + h^2/I) at the lever arm h makes "
    "the restitution exact; what is left is the bar turning during a contact of finite duration.",
}))
display(P.source_note([SWEEP, f"analytic-{SWEEP}"], QUICK, {SWEEP: df}))

# %% [markdown]
# ## Figures

# %%
display(Image(filename=str(paths.figure("fig07-velocity", QUICK))))

# %% [markdown]
# **Fig. 7: V+ after the impact against beta** (top: measured points on the exact Eq. 14-15 line;
# bottom: the error in % of |V-|, dotted at the paper's +-2 %), left with the paper's particle-mass
# damping, right with the effective mass. What to look at: on the right the errors stay inside the
# dotted band and grow with beta (the paper's claim); on the left they are largest at small beta.

# %%
display(Image(filename=str(paths.figure("fig08-angular-velocity", QUICK))))

# %% [markdown]
# **Fig. 8: omega+ after the impact against beta**, the same layout (error relative to |omega+| of
# Eq. 14-15). omega+ is zero at beta = 0 by symmetry; its error there is taken relative to
# |V-| / (L/2).

# %% [markdown]
# ## The paper's claim, per engine variant
#
# Paper (Sec. 3.1): *"The error generally increases with increasing bar angle and reaches a maximum
# of approximately 2%."* Read as max |error| <= 2.5 % for V+ (relative to |V-|) and for omega+, and
# "increases with the angle" as a positive rank correlation between beta and |error|. A mark per
# engine variant; a variant's measurement is shown where it differs from the first one.

# %%
P.claims_table(c)

# %% [markdown]
# ## Tables
#
# Largest |error| per engine variant and damping mass, over every beta of the sweep.

# %%
ok = df[df["status"] == "ok"].copy()
ok["abs_error"] = ok["rel_error"].abs()
worst = ok.pivot_table(index=["variant", "damping_mass"], columns="quantity", values="abs_error",
                       aggfunc="max").reset_index()
worst = P.by_variant(worst, ["damping_mass"])
P.table(worst, formats={q: "pct" for q in ("velocity_after", "angular_velocity_after")},
        rename={"velocity_after": "max |error| of V+", "angular_velocity_after": "max |error| of omega+",
                "damping_mass": "damping mass"})

# %% [markdown]
# Error of V+ (in % of |V-|) and of omega+ per beta, per engine variant and damping mass:

# %%
pv = ok.pivot_table(index=["variant", "damping_mass", "angle_deg"], columns="quantity",
                    values="rel_error").reset_index()
pv = P.by_variant(pv, ["damping_mass", "angle_deg"])
P.table(pv, formats={q: "pct" for q in ("velocity_after", "angular_velocity_after")}, fold_above=40,
        summary=f"show all {len(pv)} rows (one per variant, damping mass and beta)",
        rename={"velocity_after": "error of V+", "angular_velocity_after": "error of omega+",
                "damping_mass": "damping mass", "angle_deg": "beta (deg)"})

# %% [markdown]
# Failed cases, with their messages:

# %%
P.failed_cases(df)

# %% [markdown]
# Every case: V+ (m/s) and omega+ (rad/s) measured, Eq. 14-15's values and the relative errors
# (the reference and the discrete model coincide here: Eq. 14-15 use the model's own inertia).

# %%
P.case_table(df, list(load(SWEEP).grid))

# %% [markdown]
# ## How it was run
#
# Five touching spheres of diameter d = 0.0106 m and mass 0.0886 kg each (Table 1) form a rigid
# fiber whose axis makes the angle beta with the vertical; no gravity, a frictionless plate at y = 0.
# The contact is Eq. 2's spring and dashpot, the stiffness from Eq. 7 for 1 % allowed overlap, the
# dashpot from Eq. 6 for the restitution 0.9 with the sphere's mass (the paper) or the bar's
# effective mass. Measured: V+ and omega+ at the end of the first contact. Reference: Eq. 14-15 with
# the fiber's own inertia. Variants: `native-vv` is native with LIGGGHTS' velocity Verlet,
# `native-cutoff` native with YADE's contact law, which cuts the tensile force off.
