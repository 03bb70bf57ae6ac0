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
# # Benchmark report
#
# The report of one benchmark that has no notebook of its own: its claims per engine variant, the
# generic error figure of each of its sweeps, and the complete tables. `fiberdem study report`
# renders this template once per such benchmark (the benchmark is passed in the environment).
# This report reads the study's tables; it runs no case.

# %%
import pandas as pd
from IPython.display import Image, Markdown, display

from fiberdem import paths
from fiberdem.benchmarks import get_benchmark
from fiberdem.study import claims, tables
from fiberdem.study.reports import benchmark_from_env, quick_from_env
from fiberdem.study.sweeps import load, sweep_names
from fiberdem.study.tables import param_column

QUICK = quick_from_env()
bench = get_benchmark(benchmark_from_env())
sweeps = [s for s in sweep_names() if load(s).benchmark == bench.name]
display(Markdown(f"## {bench.name}: {bench.title}\n\n" + (bench.__doc__ or type(bench).__module__)))
print(f"study root: {paths.study_root(QUICK)}{'  (QUICK=1 subset)' if QUICK else ''}")

# %% [markdown]
# ## Claims, per engine variant

# %%
for sweep in sweeps:
    df = tables.read(sweep, QUICK)
    c = claims.check(sweep, df)
    if c.empty:
        display(Markdown(f"*{sweep}: the benchmark states no claim.*"))
    for _, r in c.iterrows():
        display(Markdown(f"- **{r['variant']}** ({r['integrator']}), {r['condition']}: {r['claim']}: "
                         f"{r['measured']}: **{claims.verdict(r['holds'])}**"))

# %% [markdown]
# ## Error along the sweep's axis

# %%
for sweep in sweeps:
    display(Image(filename=str(paths.figure(f"error-{sweep}", QUICK))))

# %% [markdown]
# ## Every case: measured, references and relative errors

# %%
with pd.option_context("display.max_rows", None, "display.max_columns", None):
    for sweep in sweeps:
        df = tables.read(sweep, QUICK)
        grid = [param_column(k) for k in load(sweep).grid]
        display(df[["variant", *grid, "quantity", "measured", "reference", "rel_error", "rel_error_discrete",
                    "status", "message"]])
