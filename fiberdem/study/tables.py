"""Tidy tables derived from the case files (never edited by hand, never recomputing a case).

``tables/<sweep>.csv``: one row per case, engine variant and measured quantity (``quantity`` is
``period`` for the strings, ``velocity_after`` and ``angular_velocity_after`` for the rigid impact):
the columns of :data:`LEADING`, every parameter of the benchmark, then :data:`VALUES` and
:data:`TRAILING`. A failed case keeps its row(s), with ``status = "failed"``, the message, its
references and empty measured values, so a missing number always says why. Rows come in the order
of the sweep file (variants, then the grid, last axis fastest), so two runs give identical tables
apart from :data:`TIMING`.

``tables/analytic-<sweep>.csv``: the benchmark's references on the sweep's fine ``[analytic.grid]``
(``reference_discrete`` there is the discrete model's closed-form limit, ``reference_linear``).
``tables/agreement.csv``: each external-engine row next to the native row with identical parameters
(integrator included). ``tables/engines.csv``: which engines ran, which are missing and why.
"""

from __future__ import annotations

import json
import sys

import pandas as pd

from .. import paths
from ..benchmarks import get_benchmark
from ..engines import ENGINES
from .runner import engine_status, read_record
from .sweeps import load, sweep_names

LEADING = ("sweep", "variant", "case_id", "benchmark", "engine", "engine_version", "integrator", "status",
           "message")
VALUES = ("quantity", "measured", "reference", "rel_error", "reference_discrete", "rel_error_discrete",
          "reference_linear", "rel_error_linear")
#: the error budget of a case (``error_budget`` of :func:`fiberdem.benchmarks.run_case`): columns
#: ``error_<part>``, relative and signed, adding up to ``rel_error`` (empty where a benchmark has none)
BUDGET = ("time_step", "discretisation", "model", "measurement", "interaction")
TRAILING = ("dt", "steps", "wall_s", "loop_s", "us_per_step", "fiberdem_version", "git_commit")
#: a time average's estimate (a benchmark measured by statistics, ``Benchmark.statistical``): the
#: standard error of ``measured``, the series' statistical inefficiency g and its effective samples
STATISTICS = ("statistical_error", "inefficiency", "n_effective")
#: columns that differ between two runs of the same cases
TIMING = ("wall_s", "loop_s", "us_per_step")


def param_names(benchmark: str) -> list[str]:
    """The benchmark's parameters (``integrator`` is a leading column: the one actually used)."""
    return [p.name for p in get_benchmark(benchmark).all_params() if p.name != "integrator"]


def param_column(name: str) -> str:
    """The column of parameter ``name``: its name, or ``param_<name>`` where a result column has
    that name (``param_dt`` is the requested step, empty when dt_fraction set it; ``dt`` the one used)."""
    return f"param_{name}" if name in (*LEADING, *VALUES, *budget_columns(), *TRAILING) else name


def budget_columns() -> list[str]:
    return [f"error_{part}" for part in BUDGET]


def columns(benchmark: str) -> list[str]:
    stats = STATISTICS if get_benchmark(benchmark).statistical else ()
    return [*LEADING, *map(param_column, param_names(benchmark)), *VALUES, *stats, *budget_columns(), *TRAILING]


def _quantities(rec: dict) -> list[str]:
    for part in ("measured", "reference"):
        if rec.get(part):
            return list(rec[part])
    return [""]


def sweep_table(sweep: str, quick: bool = False, stream=None) -> pd.DataFrame:
    """The tidy table of one sweep from its case files (cases without a file are left out and
    counted on ``stream``)."""
    stream = stream or sys.stderr
    sw = load(sweep)
    names = param_names(sw.benchmark)
    stats = get_benchmark(sw.benchmark).statistical
    rows, absent = [], {}
    for case in sw.cases(quick=quick):
        rec = read_record(paths.case_file(sweep, case.variant, case.case_id, quick))
        if rec is None:
            absent[case.variant] = absent.get(case.variant, 0) + 1
            continue
        params = rec.get("params") or {}
        for q in _quantities(rec):
            row = {k: rec.get(k) for k in (*LEADING, *TRAILING)}
            row.update(sweep=sweep, variant=case.variant, case_id=case.case_id)
            row.update({param_column(k): params.get(k) for k in names})
            row["quantity"] = q
            for part in VALUES[1:]:
                row[part] = (rec.get(part) or {}).get(q)
            if stats:
                est = (rec.get("statistics") or {}).get(q) or {}
                row.update(statistical_error=est.get("error"), inefficiency=est.get("inefficiency"),
                           n_effective=est.get("n_effective"))
            budget = (rec.get("error_budget") or {}).get(q) or {}
            for part in BUDGET:
                row[f"error_{part}"] = budget.get(part)
            rows.append(row)
    for variant, n in absent.items():
        print(f"[tables {sweep}] {variant}: {n} cases have no result (engine missing or not run yet)",
              file=stream)
    df = pd.DataFrame(rows, columns=columns(sw.benchmark))
    df["message"] = df["message"].fillna("")
    for col in (*VALUES[1:], *(STATISTICS if stats else ()), *budget_columns(), *TRAILING[:-2]):
        df[col] = pd.to_numeric(df[col])
    return df


def analytic_table(sweep: str) -> pd.DataFrame:
    """The references of the benchmark on the sweep's ``[analytic.grid]`` (no engine runs)."""
    sw = load(sweep)
    bench = get_benchmark(sw.benchmark)
    names = param_names(sw.benchmark)
    rows = []
    for point in sw.analytic_points():
        p = bench.resolve(point)
        # on a fine grid the discrete model's closed-form limit (the discretisation part of the error
        # budget), not its exact solution at the amplitude (a solve per point)
        closed = hasattr(bench, "reference_paper") and hasattr(bench, "reference_linear")
        ref, disc = (bench.reference_paper(p), bench.reference_linear(p)) if closed else bench.references(p)
        errs = bench.rel_error(disc, ref, p)
        for q in ref:
            rows.append({"benchmark": sw.benchmark, **{param_column(k): p[k] for k in names}, "quantity": q,
                         "reference": ref[q], "reference_discrete": disc[q], "discrete_vs_reference": errs[q]})
    return pd.DataFrame(rows, columns=["benchmark", *map(param_column, names), "quantity", "reference", "reference_discrete",
                                       "discrete_vs_reference"])


def row_params(bench, row) -> dict:
    """The resolved parameters of a case from its table row (empty cells: unset; integers as integers)."""
    out = {}
    for q in bench.all_params():
        v = row.get(param_column(q.name)) if q.name != "integrator" else row.get("integrator")
        if v is None or (isinstance(v, float) and v != v):
            v = None
        elif q.kind is int and not isinstance(v, str):
            v = int(v)
        elif q.kind is float and not isinstance(v, str):
            v = float(v)
        out[q.name] = v
    return out


def _motion_scales(bench, m: pd.DataFrame) -> tuple[list, list]:
    """(scale, what) of every row of ``m``: :meth:`fiberdem.benchmarks.Benchmark.motion_scale` of its
    case's parameters and the reference of its quantity."""
    scales, whats = [], []
    for _, row in m.iterrows():
        scale, what = bench.motion_scale(row["quantity"], row_params(bench, row), float(row["reference"]))
        scales.append(float(scale))
        whats.append(what)
    return scales, whats


def agreement_table(quick: bool = False) -> pd.DataFrame:
    """External-engine rows beside the native row with identical parameters (integrator and the
    variant's overrides included), from the sweep tables. ``difference`` = rel_error - rel_error of
    native: the two engines' difference in the benchmark's own error scale. ``abs_difference`` =
    measured - measured of native, in the observable's unit; ``motion_scale`` and ``scale_of``: the
    scale of the motion the observable measures and what it is
    (:meth:`~fiberdem.benchmarks.Benchmark.motion_scale`); ``scaled_difference`` = abs_difference /
    motion_scale, the difference stated on that scale. Sweeps of a benchmark judged by statistics
    (``Benchmark.statistical``) are left out."""
    out = []
    for sweep in sweep_names():
        path = paths.table(sweep, quick)
        # a benchmark judged by statistics has no reference per case: its engines are compared by their
        # ensembles (the benchmark's claims), not case by case
        if not path.exists() or get_benchmark(load(sweep).benchmark).statistical:
            continue
        df = pd.read_csv(path, keep_default_na=False, na_values=[""])
        m = agreement_rows(df)
        if not m.empty:
            out.append(m)
    cols = AGREEMENT_COLUMNS
    return pd.concat(out, ignore_index=True)[cols] if out else pd.DataFrame(columns=cols)


def agreement_rows(df: pd.DataFrame) -> pd.DataFrame:
    """The rows of :func:`agreement_table` from one sweep table ``df``: each finished external-engine
    row beside the native row with identical parameters, integrator and quantity."""
    df = df[df["status"] == "ok"]
    if df.empty:
        return pd.DataFrame(columns=AGREEMENT_COLUMNS)
    bench = df["benchmark"].iloc[0]
    keys = [*map(param_column, param_names(bench)), "integrator", "quantity"]
    native = df[df["engine"] == "native"]
    other = df[df["engine"] != "native"]
    if native.empty or other.empty:
        return pd.DataFrame(columns=AGREEMENT_COLUMNS)
    nat = native[[*keys, "variant", "measured", "rel_error"]].rename(
        columns={"variant": "native_variant", "measured": "measured_native", "rel_error": "rel_error_native"})
    m = other.merge(nat, on=keys, how="inner")
    if m.empty:
        return pd.DataFrame(columns=AGREEMENT_COLUMNS)
    m["difference"] = m["rel_error"] - m["rel_error_native"]
    m["abs_difference"] = m["measured"] - m["measured_native"]
    m["motion_scale"], m["scale_of"] = _motion_scales(get_benchmark(bench), m)
    m["scaled_difference"] = m["abs_difference"] / m["motion_scale"]
    m["case"] = m["case_id"].str.rsplit("__", n=1).str[0]
    return m[AGREEMENT_COLUMNS]


AGREEMENT_COLUMNS = ["sweep", "benchmark", "engine", "variant", "native_variant", "integrator", "case", "quantity",
                     "measured", "measured_native", "reference", "rel_error", "rel_error_native", "difference",
                     "abs_difference", "motion_scale", "scale_of", "scaled_difference"]


def engines_table(quick: bool = False) -> pd.DataFrame:
    """The engine status files (written by ``fiberdem study probe``), one row per engine."""
    rows = []
    for engine in ENGINES:
        path = paths.engine_status(engine, quick)
        try:
            rows.append(json.loads(path.read_text()))
        except (OSError, json.JSONDecodeError):
            rows.append(engine_status(engine))
    return pd.DataFrame(rows, columns=["engine", "available", "version", "reason", "install"])


def write_csv(df: pd.DataFrame, path) -> None:
    """Write ``df`` to ``path`` atomically (temporary file, then rename)."""
    import os
    import tempfile

    path = paths.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".tmp")
    os.close(fd)
    try:
        df.to_csv(tmp, index=False, lineterminator="\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def table_names() -> list[str]:
    sweeps = sweep_names()
    return [*sweeps, *[f"analytic-{s}" for s in sweeps if load(s).analytic_grid], "agreement", "engines"]


def build(name: str, quick: bool = False) -> pd.DataFrame:
    """Build and write the table ``name`` (see :func:`table_names`); returns it."""
    if name == "agreement":
        df = agreement_table(quick)
    elif name == "engines":
        df = engines_table(quick)
    elif name.startswith("analytic-"):
        df = analytic_table(name[len("analytic-"):])
    else:
        df = sweep_table(name, quick)
    write_csv(df, paths.table(name, quick))
    return df


def read(name: str, quick: bool = False) -> pd.DataFrame:
    """A written table (empty strings stay strings, empty numbers are NaN)."""
    df = pd.read_csv(paths.table(name, quick))
    for col in ("message", "reason", "version", "install"):
        if col in df:
            df[col] = df[col].astype(object).fillna("")
    return df
