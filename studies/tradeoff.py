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
# # Speed against accuracy, and stability at the extremes
#
# Users choose settings by trading speed for accuracy. The knobs that cost time are the time step
# (here a fraction of the smallest period T_min = 2 pi / omega_max; the paper uses 1/10, the
# stability limit omega_max dt = 2 is 1/pi = 0.318), the integrator, the number of particles N and,
# for the rigid impact, the allowed overlap of Eq. 7 (which sets the contact stiffness, hence
# T_min). Error: the worst |relative error| of a case's observables against the paper's reference
# (Eq. 17, Eq. 21, Eq. 14-15). Cost: CPU seconds of the run (an external engine's process
# included, so YADE's and LIGGGHTS' start-up counts).
#
# This report reads the tables of `fiberdem.tradeoff` and `fiberdem.stability`; it runs no case.

# %% [markdown]
# ## Findings
#
# (The numbers behind them are in the cheapest-setting table and the spreads below.)
#
# - **Taut string: dt barely matters anywhere in the stable range.** The mode-1 period is hundreds
#   of steps long even at the stability limit (the axial springs set T_min), so the time-stepping
#   error, (omega_1 dt)^2/24, stays below 1e-5; the error is the beaded string's dispersion,
#   about (pi / (2 (N-1)))^2 / 6 (0.29 % at N = 13, 0.07 % at N = 25, 0.018 % at N = 49), plus the
#   Duffing reduction at A = 0.01 L. **N buys accuracy; a larger dt buys speed for free.** The
#   cheapest native setting of almost every target uses the largest dt of the sweep (0.3 T_min);
#   where it does not, the CPU times of the candidates differ by less than their noise.
# - **Hanging chain: the same**, more so: the pendulum modes are far slower than the axial springs.
#   The error is the discrete-vs-continuous one (second order in 1/N with L = (N - 1/2) a).
# - **Rigid impact: dt and the overlap both matter.** A contact lasts only a few steps at the
#   paper's dt (1-2 % error at T_min/10), and the overlap sets a floor (the bar turns during a
#   contact of finite duration): reaching 0.1 % needs both a smaller dt and a smaller overlap,
#   0.01 % needs T_min/1000 and 0.01 % overlap. The error is not monotone in dt (a contact of a few
#   steps can cancel its errors by luck), so the cheapest-setting table only counts a setting whose
#   every smaller dt also reaches the target. T_min itself shrinks with the overlap (the stiffness
#   of Eq. 7 grows as 1/overlap^2), so a smaller overlap costs proportionally more steps.
# - **Engines**: YADE's contact law cuts the tensile force off, so its impact error keeps a floor of
#   about 0.1 % against Eq. 14-15 (Eq. 6's restitution is exact only with the tensile tail).
#   An external engine's CPU time is dominated by its start-up (LIGGGHTS about 0.07 s, YADE about
#   1 s) for all but the longest runs.
# - **Integrators**: for the linear modes of the strings, symplectic Euler and velocity Verlet give
#   the same positions (both are the leapfrog map), so their errors coincide; they differ only in
#   the contact (dashpot) and at large amplitude.
# - **Incline (a rigid fiber sliding at 30 deg): the acceleration is exact at every dt and N**
#   (round-off, Coulomb's law holds step by step once the springs slide), so the error is the slip
#   against the exact motion 1/2 g (sin a - mu cos a) t^2: the start-up (the springs' build-up and the
#   fiber's tilt under the friction below its axis), which falls with N (0.22 % at N = 2, 0.03 % at
#   N = 5, 0.005 % at N = 13 at T_min/1000) and, with symplectic Euler, with dt; velocity Verlet
#   reaches 0.01 % at T_min/10 with N = 13.
# - **Sliding impact (an elastic rigid fiber in gross sliding): the overlap sets the floor, as for
#   the rigid impact**: 0.41 % at 1 %, 0.042 % at 0.1 %, 0.004 % at 0.01 % overlap (the fiber turns
#   during a contact whose duration is proportional to the overlap); dt hardly moves it up to
#   0.2 T_min, and at 0.3 T_min (a contact of 7 steps) it is 0.8-1.1 % at every overlap. The sweep is elastic (e = 1) because only then is the impulse-momentum solution exact
#   for the contact law: with e < 1 the law's own restitution and the tensile friction set a floor of
#   0.2-0.8 % that no dt removes (the benchmark reports).
# - **The stable dt with friction** (table below, `point` the case): for the rolling sphere the
#   estimate of `Scene.stable_dt` (the stick-roll mode, omega_t^2 = k_s (1/m + r^2/I)) is the limit
#   (0.98-1.00); for the sticking fiber it is conservative (1.41-1.75: the whole body's tangential
#   mode is slower than one sphere's); but where a soft tangential spring leaves the normal mode the
#   fastest (k_s = 0.1 k_n), the normal dashpot lowers the limit to omega_n dt = 2 (sqrt(1 + zeta^2) -
#   zeta), 0.808 of the estimate at e = 0.5 (zeta = 0.215), which the estimate ignores.

# %%
import pandas as pd
from IPython.display import Image, Markdown, display

from fiberdem import paths, tradeoff
from fiberdem.study import present as P
from fiberdem.study.reports import quick_from_env

QUICK = quick_from_env()
pd.set_option("display.width", 160)
t = pd.read_csv(paths.table("tradeoff", QUICK), keep_default_na=False)
ok = t[t["status"] == "ok"].copy()
for k in ("error", "cpu_s", "dt_fraction"):
    ok[k] = pd.to_numeric(ok[k])
display(P.page_style())
display(P.source_note(["tradeoff", "tradeoff_cheapest", "stable_dt", "stability_map", "stability"], QUICK))
failed = t[t["status"] != "ok"]
if len(failed):
    display(P.table(failed[["benchmark", "variant", "n_particles", "dt_fraction", "max_overlap", "message"]]))

# %% [markdown]
# ## The cheapest setting that reaches 1 %, 0.1 % and 0.01 %
#
# Per benchmark and engine variant, the case of least CPU time whose error is within the target
# (`reached = False`: no case of the sweep gets there; `best_error` is the best it got).

# %%
c = pd.read_csv(paths.table("tradeoff_cheapest", QUICK), keep_default_na=False)
display(P.table(c[["benchmark", "variant", "target", "reached", "n_particles", "dt_fraction", "max_overlap",
                   "error", "cpu_s", "steps", "best_error"]], formats={"target": "pct", "max_overlap": "pct"}))

# %% [markdown]
# ## Pareto figures: error against cost
#
# One figure per benchmark, all engine variants; a variant's line joins the cases that no other case
# of that variant beats in both error and cost. Marker shape: N (strings) or the overlap (impact).

# %%
for b in tradeoff.benchmarks():
    display(Image(filename=str(paths.figure(f"tradeoff-{b}", QUICK))))

# %% [markdown]
# ## Which knob buys accuracy where
#
# The error against dt at fixed N (or overlap), per variant: where a curve is flat, dt has stopped
# mattering and only N (the strings) or the overlap (the impact) moves the error.

# %%
def spread(df, knob):
    """Per variant and knob value: the error at the smallest and at the largest dt of the sweep."""
    rows = []
    for (v, k), g in df.groupby(["variant", knob]):
        g = g.sort_values("dt_fraction")
        rows.append({"variant": v, knob: k, "dt_fraction min": g["dt_fraction"].iloc[0],
                     "error at min dt": g["error"].iloc[0], "dt_fraction max": g["dt_fraction"].iloc[-1],
                     "error at max dt": g["error"].iloc[-1],
                     "max/min": g["error"].iloc[-1] / max(g["error"].iloc[0], 1e-300)})
    return pd.DataFrame(rows)


for b in tradeoff.benchmarks():
    knob = tradeoff.marker_knob(b)
    display(Markdown(f"**{b}**: error at the smallest and the largest dt, per {knob}"))
    display(P.table(spread(ok[ok["benchmark"] == b], knob)))

# %% [markdown]
# ## What the paper's dt rule costs against the stability limit
#
# The paper steps at T_min/10 (dt_fraction 0.1); the stability limit is T_min/pi (0.318), so the
# rule spends about 3.2 times the steps of the limit. Per benchmark and variant: the error and CPU
# time at 0.1 against the largest stable dt of the sweep (0.3).

# %%
rows = []
for (b, v), g in ok.groupby(["benchmark", "variant"]):
    knob = tradeoff.marker_knob(b)
    for k, gk in g.groupby(knob):
        a = gk[gk["dt_fraction"].round(6) == 0.1]
        z = gk[gk["dt_fraction"].round(6) == 0.3]
        if len(a) and len(z):
            rows.append({"benchmark": b, "variant": v, "knob": f"{knob} = {k}",
                         "error at T_min/10": a["error"].iloc[0], "error at 0.3 T_min": z["error"].iloc[0],
                         "cpu at T_min/10": a["cpu_s"].iloc[0], "cpu at 0.3 T_min": z["cpu_s"].iloc[0],
                         "cpu ratio": a["cpu_s"].iloc[0] / max(z["cpu_s"].iloc[0], 1e-9)})
display(P.table(pd.DataFrame(rows)))

# %% [markdown]
# For the strings the rule buys nothing: the error at 0.3 T_min equals the error at T_min/10 to
# the digits that matter, for about three times less CPU time (less where a run is so short that
# start-up dominates, as in the external engines). For the rigid impact the rule is a real
# trade: 0.3 T_min leaves a contact only a few steps, and the error grows several-fold.

# %% [markdown]
# ## Stability: the largest stable dt
#
# Bisection on dt / (2 / omega_max), each trial started beyond the predicted limit with
# `check_stability=False`; a trial is unstable when the engine stops it, a state is non-finite, or
# the energy (computed from the records) grows by more than ten times its scale.

# %%
s = pd.read_csv(paths.table("stable_dt", QUICK), keep_default_na=False)
display(P.table(s[["benchmark", "axial_stiffness_ratio", "point", "variant", "integrator", "fraction", "resolution",
                   "agrees_within_5pct", "steps_per_trial", "note"]],
                formats={"fraction": lambda v: P.sig(v, 6), "resolution": lambda v: P.sig(v, 2)}))
display(Image(filename=str(paths.figure("stability_map", QUICK))))

# %% [markdown]
# The limit omega_max dt = 2 is exact for both integrators: the measured fractions sit at 1 within
# the bisection's resolution, for every stiffness ratio EA/T0 from 1 to 1e6 (the axial springs set
# omega_max; the linearised eigenproblem of `Scene.max_frequency` includes the geometric stiffness
# T/l). An engine that shares the scene's masses and springs (LIGGGHTS, YADE) has the same limit.
#
# With friction (the incline; a trial is also unstable when the contact point slips ten times the
# spring-block's creep, as beyond its limit the tangential spring chatters at Coulomb's limit with
# the energy bounded): the rolling sphere's fraction sits at 1 (the estimate's tangential mode is
# exact for one sphere), the sticking fiber's above it (conservative), the sliding bodies' far above
# it (no tangential mode left), and the soft-spring rows (k_s = 0.1 k_n) at 0.808: the normal
# dashpot's limit omega_n dt = 2 (sqrt(1 + zeta^2) - zeta), below the undamped estimate.

# %% [markdown]
# ## The extremes
#
# One row per extreme and engine variant; `outcome`: `correct` (within `tolerance` of an exact
# reference of the discrete model: `ref`), `clear error` (refused, naming the parameter), `engine
# error` (an external engine's own failure), `wrong` (a finite answer outside the tolerance, or a
# NaN), `crash` (a bug), `not run` (skipped for cost; `note` says why).

# %%
x = pd.read_csv(paths.table("stability", QUICK), keep_default_na=False)
display(P.table(x[["id", "variant", "outcome", "ref", "error", "tolerance", "rel_error_paper", "steps", "message",
                   "note"]]))
display(P.table(x.pivot_table(index="id", columns="variant", values="outcome", aggfunc="first"), index=True))

# %% [markdown]
# Notes on the extremes:
#
# - **N = 2** (string and chain) has no free particle in the string (and no oscillation to time in the
#   chain): the benchmark refuses it before any engine runs (`n_particles >= 3`).
# - **beta within 0.5 deg of 90 deg**: at 1 % overlap the next sphere's gap d cos(beta) (1.9e-5 m at
#   89.9 deg) is within the contact's reach (5.3e-5 m), so two or more spheres share the first
#   contact and Eq. 14-15 (one contact point) do not apply: the benchmark now refuses such a run
#   after it, naming `angle_deg` and `max_overlap`. At 0.01 % overlap the same angle agrees with
#   Eq. 14-15.
# - **A = 0.3 L**: Eq. 17 (the Kirchhoff-Duffing reduction) is off by about +9 % there; the engine is
#   checked against itself at a ten times smaller dt (second-order convergence), which is what an
#   engine can be held to where no closed form exists.
# - **1e7 steps**: the secular energy drift of the undamped string (the linear trend of the energy over
#   the run, relative to its initial value) is the `error` column; `note` gives the bounded
#   oscillation (symplectic Euler's is O(dt), velocity Verlet's O(dt^2)).
