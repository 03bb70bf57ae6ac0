"""Speed against accuracy (issue 6): error and cost per case, the cheapest setting that reaches an
error target, and the Pareto figures, per benchmark and engine variant.

The sweeps are TOML files in the study's format (:mod:`fiberdem.study.sweeps`) under
``fiberdem/sweeps/tradeoff/`` (a subfolder, so the generic study does not run them): one per
benchmark, the grid over the knobs that cost time (dt as a fraction of the smallest period, N, the
allowed overlap), one engine variant per integrator. External engines run a subset of the grid
(:data:`ENGINE_GRID`: YADE costs 10-60 us/step).

Each case is run by :func:`run_one`: the study runner's :func:`~fiberdem.study.runner.run_one`
(failures are data) plus the **CPU seconds** of the run (this process and its children, so an
external engine's process counts) and, for native cases, after a warm-up run so that loading the
compiled kernels is not charged to the first case. Case files go to the study's layout,
``<root>/raw/tradeoff/<benchmark>/<variant>/<case>.json``, written atomically; a case with a file is
not run again.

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
drawn as a line. Command line::

    python -m fiberdem.tradeoff [--quick] [--engines native,liggghts,yade] [--jobs 2]
"""

from __future__ import annotations

import argparse
import math
import resource
import sys
import time

from . import paths

BENCHMARKS = ("rigid-impact", "taut-string", "hanging-chain")
TARGETS = (1e-2, 1e-3, 1e-4)
SWEEP_DIR = "tradeoff"

#: the grid values external engines run (others are left out), per engine and benchmark
ENGINE_GRID = {
    "liggghts": {
        "taut-string": {"n_particles": [13, 25, 49], "dt_fraction": [0.003, 0.01, 0.03, 0.1, 0.3]},
        "hanging-chain": {"n_particles": [7, 13, 25], "dt_fraction": [0.01, 0.03, 0.1, 0.3]},
        "rigid-impact": {"dt_fraction": [0.001, 0.01, 0.03, 0.1, 0.3]},
    },
    "yade": {
        "taut-string": {"n_particles": [13, 25], "dt_fraction": [0.01, 0.1, 0.3]},
        "hanging-chain": {"n_particles": [7, 13], "dt_fraction": [0.03, 0.1, 0.3]},
        "rigid-impact": {"dt_fraction": [0.01, 0.1, 0.3]},
    },
}
#: the same subsets in QUICK mode (applied after the sweep's [quick.grid])
QUICK_ENGINE_GRID = {
    "liggghts": {"taut-string": {"n_particles": [13]}, "hanging-chain": {"n_particles": [7]},
                 "rigid-impact": {"max_overlap": [0.01]}},
    "yade": {"taut-string": {"n_particles": [13], "dt_fraction": [0.1]},
             "hanging-chain": {"n_particles": [7], "dt_fraction": [0.1]},
             "rigid-impact": {"max_overlap": [0.01], "dt_fraction": [0.1]}},
}
KNOBS = ("n_particles", "dt_fraction", "max_overlap")


def sweep_name(benchmark: str) -> str:
    """The study-format sweep name, ``tradeoff/<benchmark>`` (file ``fiberdem/sweeps/tradeoff/<benchmark>.toml``)."""
    return f"{SWEEP_DIR}/{benchmark}"


def cases(benchmark: str, variants=None, quick: bool = False):
    """The cases of one benchmark's sweep, external engines restricted to :data:`ENGINE_GRID`."""
    from .study.sweeps import load

    sw = load(sweep_name(benchmark))
    out = []
    for c in sw.cases(quick=quick, variants=variants):
        limits = {**ENGINE_GRID.get(c.engine, {}).get(benchmark, {})}
        if quick:
            limits.update(QUICK_ENGINE_GRID.get(c.engine, {}).get(benchmark, {}))
        if all(c.point.get(k) in vals for k, vals in limits.items() if k in c.point):
            out.append(c)
    return out


_WARM = {"done": False}


def _warm_up():
    """Load the native kernels once per process (numba's cache) before any timed case."""
    if not _WARM["done"]:
        from .benchmarks import run_case

        run_case("taut-string", n_particles=5, cycles=3)
        run_case("taut-string", n_particles=5, cycles=3, integrator="velocity-verlet")
        run_case("rigid-impact")
        _WARM["done"] = True


def _cpu() -> float:
    s = resource.getrusage(resource.RUSAGE_SELF)
    c = resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def run_one(spec: dict) -> dict:
    """The study runner's record of one case plus ``cpu_s`` (CPU seconds of this process and its
    children during the case)."""
    from .study.runner import run_one as study_run_one

    if spec["engine"] == "native":
        _warm_up()
    c0 = _cpu()
    rec = study_run_one(spec)
    rec["cpu_s"] = _cpu() - c0
    return rec


def run(variants=None, engines=None, quick: bool = False, jobs: int = 1, stream=None) -> dict:
    """Run every case without a file yet; returns counts."""
    from .study.runner import engine_status, is_done, make_executor, missing_line, write_atomic

    stream = stream or sys.stderr
    todo, summary, status = [], {"ran": 0, "skipped": 0, "failed": 0, "errors": 0, "missing": {}}, {}
    for b in BENCHMARKS:
        for c in cases(b, variants, quick):
            if engines is not None and c.engine not in engines:
                continue
            if c.engine not in status:
                status[c.engine] = engine_status(c.engine)
            if not status[c.engine]["available"]:
                summary["missing"][c.engine] = missing_line(status[c.engine])
                continue
            if is_done(paths.case_file(c.sweep, c.variant, c.case_id, quick)):
                summary["skipped"] += 1
            else:
                todo.append(c)
    for line in summary["missing"].values():
        print(f"[tradeoff] {line}", file=stream)
    print(f"[tradeoff{' quick' if quick else ''}] {len(todo)} cases to run, {summary['skipped']} done",
          file=stream, flush=True)
    if todo:
        ex = make_executor("local", min(jobs, len(todo)))
        t0 = time.perf_counter()
        try:
            for k, (spec, rec) in enumerate(ex.map_unordered(run_one, [c.spec() for c in todo]), 1):
                write_atomic(paths.case_file(spec["sweep"], spec["variant"], spec["case_id"], quick), rec)
                summary["ran"] += 1
                summary["failed"] += rec["status"] == "failed"
                summary["errors"] += rec["status"] == "error"
                if rec["status"] != "ok":
                    print(f"[tradeoff] {spec['sweep']}/{spec['variant']} {spec['case_id']}: {rec['status']}: "
                          f"{rec['message']}", file=stream, flush=True)
                if k % 25 == 0 or k == len(todo):
                    print(f"[tradeoff] {k}/{len(todo)} cases, {time.perf_counter() - t0:.0f} s", file=stream,
                          flush=True)
        finally:
            ex.close()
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

    from .study.runner import read_record

    rows = []
    for b in BENCHMARKS:
        for c in cases(b, variants, quick):
            rec = read_record(paths.case_file(c.sweep, c.variant, c.case_id, quick))
            if rec is None:
                continue
            p = rec.get("params") or {}
            row = {"benchmark": b, "variant": c.variant, "engine": c.engine,
                   "integrator": rec.get("integrator") or p.get("integrator") or "",
                   **{k: p.get(k, "") if k in p else "" for k in KNOBS},
                   "status": rec.get("status"), "message": rec.get("message", ""), "case_id": c.case_id}
            if b != "rigid-impact":
                row["max_overlap"] = ""
            if b == "rigid-impact":
                row["n_particles"] = p.get("n_particles", "")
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

COLOR = {"native": "C0", "native-vv": "C1", "liggghts": "C3", "yade": "C2"}
MARKER = {"rigid-impact": "max_overlap", "taut-string": "n_particles", "hanging-chain": "n_particles"}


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
    for b in BENCHMARKS:
        fig, ax = plt.subplots(figsize=(7, 4.6))
        g = ok[ok["benchmark"] == b]
        knob = MARKER[b]
        levels = sorted(set(g[knob])) if not g.empty else []
        for v, gv in g.groupby("variant", sort=False):
            for k, lev in enumerate(levels):
                s = gv[gv[knob] == lev]
                ax.scatter(s["cpu_s"], s["error"].clip(lower=1e-9), color=COLOR.get(v, "k"),
                           marker=markers[k % len(markers)], s=22, alpha=0.75)
            front = pareto_front(list(gv["cpu_s"]), list(gv["error"]))
            f = gv.iloc[front]
            ax.plot(f["cpu_s"], f["error"].clip(lower=1e-9), "-", color=COLOR.get(v, "k"), lw=1.2,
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
        ax.legend(fontsize=6.5, loc="best")
        fig.tight_layout()
        path = paths.figure(f"tradeoff-{b}", quick)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=120)
        plt.close(fig)
        out.append(path)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fiberdem.tradeoff", description=__doc__.split("\n")[0])
    ap.add_argument("what", nargs="?", default="all", choices=("all", "run", "tables", "figures"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--engines", default="native,liggghts,yade")
    ap.add_argument("--jobs", type=int, default=1)
    args = ap.parse_args(argv)
    engines = args.engines.split(",")
    rc = 0
    if args.what in ("all", "run"):
        s = run(engines=engines, quick=args.quick, jobs=args.jobs)
        rc = 1 if s["errors"] else 0
    if args.what in ("all", "tables"):
        cheapest(table(args.quick), args.quick)
    if args.what in ("all", "figures"):
        figures(args.quick)
    return rc


if __name__ == "__main__":
    sys.exit(main())
