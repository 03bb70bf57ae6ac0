"""The paper's claims, checked on the tables, per engine variant.

Each benchmark states its own claims beside its references
(:meth:`fiberdem.benchmarks.Benchmark.claims`: the paper's words, how they are read, the bound);
this module applies them to a sweep table (as written, :func:`fiberdem.study.tables.read`). A claims
table has one row per claim and variant: ``benchmark, variant, engine, integrator, condition, claim,
measured, holds`` (``holds`` is True, False, or None when the table has too few cases to tell). Only
``status == ok`` rows are judged; ``cases`` and ``failed`` say how many rows that was.
"""

from __future__ import annotations

import pandas as pd

from ..benchmarks import get_benchmark
from ..benchmarks._claims import COLUMNS


def check(sweep: str, df: pd.DataFrame) -> pd.DataFrame:
    """The claims of ``sweep``'s benchmark checked on its table ``df`` (empty when the benchmark
    makes none)."""
    if df.empty:
        return pd.DataFrame(columns=COLUMNS)
    out = get_benchmark(df["benchmark"].iloc[0]).claims(df)
    return pd.DataFrame(columns=COLUMNS) if out is None else out


def verdict(holds) -> str:
    return {True: "holds", False: "does not hold"}.get(holds, "undecided")


__all__ = ["COLUMNS", "check", "verdict"]
