"""Speed against accuracy: error and cost per case, the cheapest setting that reaches an error
target, and the Pareto figures, per benchmark and engine variant.

The sweeps are TOML files in the study's format (:mod:`fiberdem.study.sweeps`) under
``fiberdem/sweeps/tradeoff/`` (a subfolder, so the generic study does not run them): one per
benchmark (:func:`benchmarks`: the files present), the grid over the knobs that cost time (dt as a
fraction of the smallest period, N, the allowed overlap), one engine variant per integrator;
an expensive external engine runs a subset of the grid, its ``[variants.<engine>.grid]``.

The cases run through the study runner (:func:`fiberdem.study.runner.run_sweep`: its executors,
one atomic file per case at ``<root>/raw/tradeoff/<benchmark>/<variant>/<case>.json``, resume,
failures as data). The sweeps set ``cpu_time = true``, so each record also holds ``cpu_s``, the CPU
seconds of the case (this process and its children, so an external engine's process counts; native
cases after an untimed warm-up, so that loading the compiled kernels is not charged to them).

Tables (``<root>/tables/``):

- ``tradeoff.csv``: one row per case: benchmark, variant, engine, integrator, the knobs
  (n_particles, dt_fraction, max_overlap), ``error`` (the worst |relative error| of the case's
  observables against the paper's reference: Eq. 17, Eq. 21, Eq. 14-15), ``error_discrete``
  (against the exact discrete model where the benchmark has one), ``cpu_s``, ``steps``, ``dt``,
  ``loop_s``, ``wall_s``, ``us_per_step``, ``status``, ``message``.
- ``tradeoff_cheapest.csv``: per benchmark, variant and error target (1 %, 0.1 %, 0.01 %), the
  case of least CPU time whose error is within the target and stays within it at every smaller dt
  of the sweep with the same other knobs (the rigid impact's error is not monotone in dt; a lucky
  cancellation at one coarse dt is not recommended); ``reached`` False, with the best error of the
  sweep, when no case is.

Figures: ``figures/tradeoff-<benchmark>.png``, error against CPU seconds (log-log), every variant
on one figure, each variant's Pareto front (the cases no other case of that variant beats in both)
drawn as a line, the marker shape by the sweep's first grid axis other than dt. Command line::

    fiberdem tradeoff [all|run|tables|figures] [--quick] [--engines native,liggghts,yade] [--jobs 2]
"""

from __future__ import annotations

import math
import sys

from . import paths
from .benchmarks import benchmark_names
from .errors import engine_list
from .study.runner import read_record, run_sweep
from .study.style import style
from .study.sweeps import load

TARGETS = (1e-2, 1e-3, 1e-4)
SWEEP_DIR = "tradeoff"
#: the table's knob columns (a benchmark without one leaves it empty)
KNOBS = ("n_particles", "dt_fraction", "max_overlap")


def benchmarks() -> list[str]:
    """The benchmarks with a tradeoff sweep file, in the benchmarks' listing order."""
    present = {p.stem for p in (paths.SWEEPS / SWEEP_DIR).glob("*.toml")}
    listed = [b for b in benchmark_names() if b in present]
    return listed + sorted(present - set(listed))


def sweep_name(benchmark: str) -> str:
    """The study-format sweep name, ``tradeoff/<benchmark>`` (file ``fiberdem/sweeps/tradeoff/<benchmark>.toml``)."""
    return f"{SWEEP_DIR}/{benchmark}"


def cases(benchmark: str, variants=None, quick: bool = False):
    """The cases of one benchmark's sweep (each variant within its grid restriction)."""
    return load(sweep_name(benchmark)).cases(quick=quick, variants=variants)


def run(variants=None, engines=None, quick: bool = False, jobs: int = 1, executor: str = "local",
        scheduler=None, retry_failed: bool = False, stream=None) -> dict:
    """Run every case without a file yet, one sweep after the other; returns the runner's counts,
    summed."""
    summary = {"ran": 0, "skipped": 0, "failed": 0, "errors": 0, "missing": {}}
    for b in benchmarks():
        sw = load(sweep_name(b))
        if not any((variants is None or v in variants) and (engines is None or var.engine in engines)
                   for v, var in sw.variants.items()):
            continue
        s = run_sweep(sweep_name(b), variants=variants, engines=engines, quick=quick, jobs=jobs,
                      executor=executor, scheduler=scheduler, retry_failed=retry_failed, stream=stream)
        for k in ("ran", "skipped", "failed", "errors"):
            summary[k] += s[k]
        summary["missing"].update(s["missing"])
    return summary


# --- tables ------------------------------------------------------------------------------------------

COLUMNS = ["benchmark", "variant", "engine", "integrator", *KNOBS, "error", "error_discrete", "worst_quantity",
           "cpu_s", "steps", "dt", "loop_s", "wall_s", "us_per_step", "status", "message", "case_id"]
CHEAPEST_COLUMNS = ["benchmark", "variant", "engine", "integrator", "target", "reached", *KNOBS, "error", "cpu_s",
                    "steps", "dt", "best_error", "case_id"]


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def table(quick: bool = False, variants=None):
    """tables/tradeoff.csv from the case files (cases without a file are left out)."""
    import pandas as pd

    rows = []
    for b in benchmarks():
        for c in cases(b, variants, quick):
            rec = read_record(paths.case_file(c.sweep, c.variant, c.case_id, quick))
            if rec is None:
                continue
            p = rec.get("params") or {}
            row = {"benchmark": b, "variant": c.variant, "engine": c.engine,
                   "integrator": rec.get("integrator") or p.get("integrator") or "",
                   **{k: p.get(k, "") for k in KNOBS},
                   "status": rec.get("status"), "message": rec.get("message", ""), "case_id": c.case_id}
            if rec.get("status") == "ok":
                err = rec.get("rel_error") or {}
                disc = rec.get("rel_error_discrete") or {}
                if err and all(_finite(v) for v in err.values()):
                    q = max(err, key=lambda k: abs(err[k]))
                    row.update(error=abs(err[q]), worst_quantity=q,
                               error_discrete=max(abs(v) for v in disc.values()) if disc else "")
                else:
                    row.update(status="failed", message="non-finite result")
                for k in ("steps", "dt", "loop_s", "wall_s", "us_per_step", "cpu_s"):
                    v = rec.get(k)
                    row[k] = v if _finite(v) else ""
            rows.append(row)
    df = pd.DataFrame(rows, columns=COLUMNS, dtype=object)
    df = df.where(df.notna(), "")
    path = paths.table("tradeoff", quick)
    path.parent.mkdir(parents=True, exist_ok=True)
    df.to_csv(path, index=False)
    return df


def cheapest(df=None, quick: bool = False):
    """tables/tradeoff_cheapest.csv: the least CPU time reaching each target, per benchmark and variant."""
    import pandas as pd

    if df is None:
        df = pd.read_csv(paths.table("tradeoff", quick), keep_default_na=False)
    ok = df[df["status"] == "ok"].copy()
    for k in ("error", "cpu_s"):
        ok[k] = pd.to_numeric(ok[k])
    rows = []
    for (b, v), g in ok.groupby(["benchmark", "variant"], sort=False):
        others = [k for k in KNOBS if k != "dt_fraction"]
        for t in TARGETS:
            # robust: the case and every case of a smaller dt with the same other knobs reach the
            # target (the impact's error is not monotone in dt: a lucky cancellation at one coarse dt
            # is not a setting to recommend)
            robust = [all(s["error"] <= t for _, s in g[(g[others] == r[others]).all(axis=1)
                                                      & (g["dt_fraction"] <= r["dt_fraction"])].iterrows())
                      for _, r in g.iterrows()]
            hit = g[(g["error"] <= t) & pd.Series(robust, index=g.index)]
            base = {"benchmark": b, "variant": v, "engine": g["engine"].iloc[0],
                    "integrator": g["integrator"].iloc[0], "target": t, "best_error": g["error"].min()}
            if hit.empty:
                rows.append({**base, "reached": False})
                continue
            r = hit.loc[hit["cpu_s"].idxmin()]
            rows.append({**base, "reached": True, **{k: r[k] for k in KNOBS}, "error": float(r["error"]),
                         "cpu_s": float(r["cpu_s"]), "steps": int(r["steps"]), "dt": r["dt"], "case_id": r["case_id"]})
    out = pd.DataFrame(rows, columns=CHEAPEST_COLUMNS, dtype=object)
    out = out.where(out.notna(), "")
    out.to_csv(paths.table("tradeoff_cheapest", quick), index=False)
    return out


# --- figures -----------------------------------------------------------------------------------------

def marker_knob(benchmark: str) -> str:
    """The knob that sets a point's marker shape: the sweep's first grid axis other than dt."""
    grid = load(sweep_name(benchmark)).grid
    return next((k for k in grid if k != "dt_fraction"), "dt_fraction")


def pareto_front(cost, err):
    """Indices of the points no other point beats in both cost and error, by increasing cost."""
    order = sorted(range(len(cost)), key=lambda i: (cost[i], err[i]))
    front, best = [], math.inf
    for i in order:
        if err[i] < best:
            front.append(i)
            best = err[i]
    return front


def figures(quick: bool = False) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    df = pd.read_csv(paths.table("tradeoff", quick), keep_default_na=False)
    ok = df[df["status"] == "ok"].copy()
    for k in ("error", "cpu_s"):
        ok[k] = pd.to_numeric(ok[k])
    out = []
    markers = "osD^vP*X"
    for b in benchmarks():
        fig, ax = plt.subplots(figsize=(7, 4.6))
        g = ok[ok["benchmark"] == b]
        knob = marker_knob(b)
        levels = sorted(set(g[knob])) if not g.empty else []
        for v, gv in g.groupby("variant", sort=False):
            color = style(v, gv["engine"].iloc[0])["color"]
            for k, lev in enumerate(levels):
                s = gv[gv[knob] == lev]
                ax.scatter(s["cpu_s"], s["error"].clip(lower=1e-9), color=color,
                           marker=markers[k % len(markers)], s=22, alpha=0.75)
            front = pareto_front(list(gv["cpu_s"]), list(gv["error"]))
            f = gv.iloc[front]
            ax.plot(f["cpu_s"], f["error"].clip(lower=1e-9), "-", color=color, lw=1.2,
                    label=f"{v} ({gv['integrator'].iloc[0]}): Pareto front")
        for k, lev in enumerate(levels):
            ax.scatter([], [], color="0.4", marker=markers[k % len(markers)], label=f"{knob} = {lev}")
        for t in TARGETS:
            ax.axhline(t, color="0.7", ls=":", lw=0.8)
        if g.empty:
            ax.text(0.5, 0.5, "no results yet", transform=ax.transAxes, ha="center")
        else:
            ax.set_xscale("log")
            ax.set_yscale("log")
        ax.set_xlabel("cost: CPU seconds of the run")
        ax.set_ylabel("|relative error| vs the paper's reference")
        ax.set_title(f"{b}: error against cost (dt, integrator, {knob}); dotted: 1, 0.1, 0.01 %", fontsize=9)
        if ax.get_legend_handles_labels()[0]:  # a table with no finite point draws no labelled artist
            ax.legend(fontsize=6.5, loc="best")
        fig.tight_layout()
        path = paths.figure(f"tradeoff-{b}", quick)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=120)
        plt.close(fig)
        out.append(path)
    return out


def main(args) -> int:
    engines = engine_list(args.engines)
    rc = 0
    if args.what in ("all", "run"):
        s = run(engines=engines, quick=args.quick, jobs=args.jobs, executor=args.executor,
                scheduler=args.scheduler, retry_failed=args.retry_failed)
        for line in s["missing"].values():
            print(f"[tradeoff] {line}", file=sys.stderr)
        rc = 1 if s["errors"] else 0
    if args.what in ("all", "tables"):
        cheapest(table(args.quick), args.quick)
    if args.what in ("all", "figures"):
        figures(args.quick)
    return rc


def add_cli(subparsers) -> None:
    """``fiberdem tradeoff [all|run|tables|figures]``."""
    p = subparsers.add_parser("tradeoff", help="speed against accuracy: the sweeps of fiberdem/sweeps/tradeoff/ "
                              "with CPU times, tables/tradeoff*.csv, figures/tradeoff-<benchmark>.png")
    p.add_argument("what", nargs="?", default="all", choices=("all", "run", "tables", "figures"))
    p.add_argument("--quick", action="store_true", help="the QUICK=1 subset, under results/quick/")
    p.add_argument("--engines", default=None, help="comma-separated engine names (default: every engine)")
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--executor", default="local", choices=("local", "dask"))
    p.add_argument("--scheduler", default=None, help="a dask scheduler address (with --executor dask)")
    p.add_argument("--retry-failed", action="store_true", help="run failed cases again")
    p.set_defaults(func=main)
