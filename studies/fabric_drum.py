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
# # A fabric in a drum: many fibers in frictional contact, judged by statistics
#
# The application the paper's fiber models were made for (its Sec. 1: fabrics in a washing machine,
# likened to a ball mill; restitution 0.1). A tumbling bed is chaotic: engines agree on a trajectory
# only up to a divergence time, so each run is judged by time averages over its steady state (each with
# its error from the series' correlation), and engines by ensembles of runs that differ in the fibers'
# placement. Do the engines agree, does the energy balance close, which regime does the bed take
# against the Froude number, and how do the statistics move with the time step and the spheres per
# fiber?
#
# ## Findings

# %%
# The HTML a reader opens shows the outputs only; this code stays in the notebook.
import base64
import tempfile
from pathlib import Path

import pandas as pd
from IPython.display import HTML, Image, display

from fiberdem import paths
from fiberdem.benchmarks import fabric_drum as F
from fiberdem.benchmarks import get_benchmark
from fiberdem.study import claims
from fiberdem.study import present as P
from fiberdem.study.figures import PAPER_FIGURES, statistics_along  # noqa: F401 - the figures' docs
from fiberdem.study.reports import quick_from_env

QUICK = quick_from_env()
bench = get_benchmark("fabric-drum")
tables = P.sweep_tables(QUICK, benchmark=bench.name)
c = pd.concat([claims.check(s, d) for s, d in tables.items()], ignore_index=True) if tables else pd.DataFrame()
display(P.page_style())
if c.empty:
    display(HTML("<p>No fabric-drum sweep has results yet.</p>"))
else:
    display(P.findings(c))
display(P.source_note(list(tables), QUICK, tables))

# %% [markdown]
# ## The engines' verdicts
#
# Per judged pair of engine variants, drum and observable: the two ensembles' means (over the seeds),
# their difference, its error, z and Welch's verdict at 95 % per comparison (the claims above judge
# each pair over all its observables at a family-wise 95 %, Bonferroni). `native-<engine>` is the
# native engine at that engine's conventions (lever arm, history, integrator, drum): against it an
# engine's difference is the engine's own; against `native` it adds the conventions' and the
# integrator's effects.

# %%
main = tables.get("fabric-drum", pd.DataFrame())
if main.empty:
    display(HTML("<p>The fabric-drum sweep has no results yet.</p>"))
else:
    v = F.verdicts(main)
    if v.empty:
        display(HTML("<p>No pair has two members on both sides yet.</p>"))
    else:
        cols = ["variant", "against", "model", "quantity", "mean", "mean_against", "difference", "error", "z",
                "consistent"]
        display(P.table(v[cols], formats={"mean": "sig", "mean_against": "sig", "difference": "sig", "error": "sig",
                                          "z": lambda z: f"{z:+.2f}"}))
    e = F.ensembles(main)
    display(HTML("<p>The ensembles: each variant's mean over its members with the 95 % interval (Student's t "
                 "over the members), and the members' own statistical error on average (the spread of the "
                 "members should match it, times one: the errors are then honest).</p>"))
    display(P.table(e[["variant", "model", "quantity", "members", "mean", "error", "low", "high", "member_error"]],
                    formats={k: "sig" for k in ("mean", "error", "low", "high", "member_error")}))

# %% [markdown]
# ## What 1 % costs
#
# Per engine variant and fiber model of the fabric-drum sweep: the loop's seconds per simulated
# second (median over the members), the ensemble's relative error on the bed's angle and on the power,
# and what 1 % would take at this run length: members needed = members (relative error / 0.01)^2, and
# the loop's CPU for them. Along M (the fabric-drum-m sweep, native): each M's ensemble mean against the
# finest M's, with its error, so that the M needed for 1 % is read where the difference and its error
# both fall below 1 %.

# %%
def cost_table(df, by):
    ok = df[df["status"] == "ok"]
    if ok.empty:
        return pd.DataFrame()
    e = F.ensembles(ok)
    rows = []
    for key, g in ok.groupby(by, sort=False):
        key = key if isinstance(key, tuple) else (key,)
        first = g.drop_duplicates("case_id")
        per_s = float((first["loop_s"] / (first["steps"] * first["dt"])).median())
        row = dict(zip(by, key), members=len(first), loop_s_per_simulated_s=per_s,
                   us_per_step=float(first["us_per_step"].median()))
        sel = e
        for k, v in zip(by, key):
            sel = sel[sel[k] == v]
        for q in ("bed_angle", "power"):
            r = sel[sel["quantity"] == q]
            if len(r) and abs(float(r["mean"].iloc[0])) > 0 and pd.notna(r["error"].iloc[0]):
                rel = float(r["error"].iloc[0]) / abs(float(r["mean"].iloc[0]))
                need = len(first) * (rel / 0.01) ** 2
                row[f"{q} rel. error"] = rel
                row[f"members for 1 % ({q})"] = need
                row[f"loop CPU s for 1 % ({q})"] = need * per_s * float((first["steps"] * first["dt"]).median())
        rows.append(row)
    return pd.DataFrame(rows)


if not main.empty:
    display(P.table(cost_table(main, ["variant", "model"]),
                    formats={"loop_s_per_simulated_s": "sig", "us_per_step": "sig", "bed_angle rel. error": "pct",
                             "power rel. error": "pct", "members for 1 % (bed_angle)": "sig",
                             "members for 1 % (power)": "sig", "loop CPU s for 1 % (bed_angle)": "seconds",
                             "loop CPU s for 1 % (power)": "seconds"}))
m_sweep = tables.get("fabric-drum-m", pd.DataFrame())
if not m_sweep.empty:
    ens = F.ensembles(m_sweep[m_sweep["status"] == "ok"])
    rows = []
    for (model, q), g in ens[ens["quantity"].isin(["bed_angle", "power"])].groupby(["model", "quantity"], sort=False):
        g = g.sort_values("n_particles")
        fine = g.iloc[-1]
        for _, r in g.iterrows():
            rows.append({"model": model, "quantity": q, "M": int(r["n_particles"]), "mean": r["mean"],
                         "error": r["error"], "vs finest M": (r["mean"] - fine["mean"]) / abs(fine["mean"]),
                         "its error": (r["error"] ** 2 + fine["error"] ** 2) ** 0.5 / abs(fine["mean"])
                         if r["n_particles"] != fine["n_particles"] else float("nan")})
    display(HTML("<p>Along M (fabric-drum-m): each M's ensemble mean against the finest M's, relative.</p>"))
    display(P.table(pd.DataFrame(rows), formats={"mean": "sig", "error": "sig", "vs finest M": "pct",
                                                 "its error": "pct"}))
    cost = cost_table(m_sweep, ["model", "n_particles"])
    if not cost.empty:
        display(HTML("<p>Its cost per simulated second against M (native).</p>"))
        display(P.table(cost[["model", "n_particles", "members", "loop_s_per_simulated_s", "us_per_step"]],
                        formats={"loop_s_per_simulated_s": "sig", "us_per_step": "sig"}))

# %% [markdown]
# ## Figures

# %%
for name in ("fabric-drum-ensembles", "fabric-drum-regimes"):
    if paths.figure(name, QUICK).exists():
        display(Image(filename=str(paths.figure(name, QUICK))))
        display(P.caption(f"<b>{name}</b>: " + (PAPER_FIGURES[name][1].__doc__ or "")))
for sweep in tables:
    name = f"statistics-{sweep}"
    if sweep != "fabric-drum" and paths.figure(name, QUICK).exists():
        display(Image(filename=str(paths.figure(name, QUICK))))
        display(P.caption(f"<b>{name}</b>: " + (statistics_along.__doc__ or "")))

# %% [markdown]
# ## What the bed looks like
#
# One member per fiber model (seed 0 of the fabric-drum sweep's drum, native engine; QUICK: the flexible
# fibers only), run here: three snapshots over its revolutions and an animation (fibers coloured one by one, the drum's rim with a
# tick turning with it; `fiberdem draw` on the trajectory that `fiberdem simulate` would write).

# %%
from fiberdem import draw as D  # noqa: E402
from fiberdem import trajectory as T  # noqa: E402
from fiberdem.engines import get_engine  # noqa: E402
from fiberdem.run import make_plan, run  # noqa: E402

pictures = paths.figure("fabric-drum-pictures", QUICK).with_suffix("")
pictures.mkdir(parents=True, exist_ok=True)
eng = get_engine("native")
revolutions = 1.0 if QUICK else 2.0
n_fibers = 8 if QUICK else 30
for model in ("flexible",) if QUICK else ("rigid", "flexible", "bending"):
    p = bench.resolve({"model": model, "n_fibers": n_fibers, "revolutions": revolutions, "settle_revolutions": 0.0},
                      engine=eng)
    scene = bench.build(p)
    plan = bench.plan(scene, p)
    every = max(1, plan["steps"] // 60)
    result = run(scene, eng, make_plan(scene, eng, dt=plan["dt"], steps=plan["steps"], record_every=every,
                                       integrator=p["integrator"]))
    with tempfile.TemporaryDirectory() as tmp:
        dump = T.write_dump(Path(tmp) / f"fabric-drum-{model}.dump", scene, result)
        out = pictures / model
        drawn = D.draw(dump, out, scene=scene, snapshots=3, frames=40 if QUICK else 60, fps=12.0, dpi=50,
                       stream=open("/dev/null", "w"))
    display(HTML(f"<h3>{model} fibers ({n_fibers} of {p['n_particles']} spheres, Fr = {p['froude']:g}, "
                 f"{revolutions:g} revolutions)</h3>"))
    cells = "".join(f'<img src="data:image/png;base64,{base64.b64encode(Path(s).read_bytes()).decode()}" '
                    f'style="width:32%">' for s in drawn["snapshots"])
    display(HTML(f"<div>{cells}</div>"))
    if drawn["animation"] is not None:
        gif = base64.b64encode(Path(drawn["animation"]).read_bytes()).decode()
        display(HTML(f'<img src="data:image/gif;base64,{gif}" style="width:40%" alt="animation, {model}">'))

# %% [markdown]
# ## Every case

# %%
for sweep, df in tables.items():
    display(HTML(f"<p>{sweep}: failed cases, with their messages:</p>"))
    display(P.failed_cases(df))
    display(HTML(f"<p>{sweep}: every case and observable, measured with its statistical error.</p>"))
    ok = df[df["status"] == "ok"]
    keys = [k for k in ("variant", "model", "froude", "n_particles", "dt_fraction", "seed") if k in ok]
    display(P.table(ok[[*keys, "quantity", "measured", "statistical_error", "inefficiency", "n_effective"]],
                    formats={"measured": "sig", "statistical_error": "sig", "inefficiency": "sig", "n_effective": "sig"},
                    fold_above=40))

# %% [markdown]
# ## About the benchmark

# %%
from IPython.display import Markdown  # noqa: E402

display(Markdown((F.__doc__ or "").replace("``", "`")))
