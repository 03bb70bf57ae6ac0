"""Helpers for a benchmark's :meth:`~fiberdem.benchmarks.Benchmark.claims`: the paper's words
checked on a sweep table, one row per claim and engine variant.

A claims row holds ``benchmark, variant, engine, integrator, condition, claim, measured, holds``
(``holds`` is True, False, or None when the table has too few cases to tell), ``cases`` and
``failed`` (how many rows of that variant were judged, ``status == ok``, and how many were not).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # in annotations only: a benchmark's module imports without pandas
    import pandas as pd

COLUMNS = ["benchmark", "variant", "engine", "integrator", "condition", "claim", "measured", "holds", "cases",
           "failed"]

def groups(df: pd.DataFrame, by=()):
    for key, g in df.groupby(["variant", *by], sort=False):
        key = key if isinstance(key, tuple) else (key,)
        yield key[0], dict(zip(by, key[1:])), g


def row(bench, g_all, variant, condition, claim, measured, holds):
    g = g_all[g_all["variant"] == variant]
    first = g.iloc[0]
    return {"benchmark": bench, "variant": variant, "engine": first["engine"], "integrator": first["integrator"],
            "condition": condition, "claim": claim, "measured": measured, "holds": holds,
            "cases": int((g["status"] == "ok").sum()), "failed": int((g["status"] != "ok").sum())}


def monotone_decreasing(x: pd.Series, y: pd.Series):
    """True if y strictly decreases with x (sorted by x), None with fewer than two points."""
    order = x.argsort().to_numpy()
    v = y.to_numpy()[order]
    return None if len(v) < 2 else bool((v[1:] < v[:-1]).all())
