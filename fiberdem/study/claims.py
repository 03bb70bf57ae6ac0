"""The paper's claims, checked on the tables, per engine variant.

Each function takes a sweep table (as written, :func:`fiberdem.study.tables.read`) and returns a
DataFrame with one row per claim and variant: ``benchmark, variant, engine, integrator, condition,
claim, measured, holds`` (``holds`` is True, False, or None when the table has too few cases to tell).
Only ``status == ok`` rows are judged; ``cases`` and ``failed`` say how many rows that was.

The paper's words and how they are read:

- Sec. 3.1 (Fig. 7, 8): "The error generally increases with increasing bar angle and reaches a
  maximum of approximately 2%." Read as max |error| <= 2.5 % (approximately: a quarter of 2 %) for
  V+ (relative to |V-|) and for omega+; "increases with the angle" as a positive Spearman rank
  correlation between beta and |error|.
- Sec. 3.2 (Fig. 10): "As the number of particles is increased, the errors are monotonically
  decreased and remain less than 2% over two orders of magnitude difference in initial amplitude."
  Read as |frequency error| < 2 % at every N and A, and |error| strictly decreasing in N at each A.
- Sec. 3.2 (Fig. 12): "All errors are monotonically decreased [...] the error of the 2nd mode is
  smaller than that of the 1st mode, however, the errors are all within 5% for a sufficient number
  of particles." Read as |error| < 5 % for every mode at the largest N of the sweep; |error of
  mode 2| < |error of mode 1| at every N; |error| strictly decreasing in N for each mode.
"""

from __future__ import annotations

import pandas as pd

COLUMNS = ["benchmark", "variant", "engine", "integrator", "condition", "claim", "measured", "holds", "cases",
           "failed"]

#: "approximately 2 %" (Sec. 3.1) read as at most this, in %
RIGID_MAX_ERROR = 2.5
#: Sec. 3.2, Fig. 10: "less than 2%"
STRING_MAX_ERROR = 2.0
#: Sec. 3.2, Fig. 12: "within 5%"
CHAIN_MAX_ERROR = 5.0


def _groups(df: pd.DataFrame, by=()):
    for key, g in df.groupby(["variant", *by], sort=False):
        key = key if isinstance(key, tuple) else (key,)
        yield key[0], dict(zip(by, key[1:])), g


def _row(bench, g_all, variant, condition, claim, measured, holds):
    g = g_all[g_all["variant"] == variant]
    first = g.iloc[0]
    return {"benchmark": bench, "variant": variant, "engine": first["engine"], "integrator": first["integrator"],
            "condition": condition, "claim": claim, "measured": measured, "holds": holds,
            "cases": int((g["status"] == "ok").sum()), "failed": int((g["status"] != "ok").sum())}


def _monotone_decreasing(x: pd.Series, y: pd.Series):
    """True if y strictly decreases with x (sorted by x), None with fewer than two points."""
    order = x.argsort().to_numpy()
    v = y.to_numpy()[order]
    return None if len(v) < 2 else bool((v[1:] < v[:-1]).all())


def rigid_impact(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    names = {"velocity_after": "V+", "angular_velocity_after": "omega+"}
    for variant, cond, g in _groups(df, ("damping_mass",)):
        ok = g[g["status"] == "ok"]
        condition = f"damping_mass = {cond['damping_mass']}"
        if ok.empty:
            rows.append(_row("rigid-impact", df, variant, condition, "error up to about 2 %", "no results", None))
            continue
        for q, qname in names.items():
            s = ok[ok["quantity"] == q]
            err = 100 * s["rel_error"].abs()
            k = err.idxmax()
            rows.append(_row("rigid-impact", df, variant, condition,
                             f"{qname}: error reaches at most about 2 % (read: <= {RIGID_MAX_ERROR} %)",
                             f"max |error| {err[k]:.2f} % at beta = {s.loc[k, 'angle_deg']:g} deg",
                             bool(err.max() <= RIGID_MAX_ERROR)))
            rho = s["angle_deg"].corr(err, method="spearman") if len(s) > 2 else float("nan")
            rows.append(_row("rigid-impact", df, variant, condition,
                             f"{qname}: error generally increases with beta",
                             f"rank correlation of |error| with beta {rho:+.2f}",
                             None if rho != rho else bool(rho > 0)))
    return pd.DataFrame(rows, columns=COLUMNS)


def taut_string(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for variant, _, g in _groups(df):
        ok = g[g["status"] == "ok"].copy()
        if ok.empty:
            rows.append(_row("taut-string", df, variant, "", "error < 2 %", "no results", None))
            continue
        ok["err"] = 100 * (ok["reference"] / ok["measured"] - 1.0).abs()  # frequency error
        k = ok["err"].idxmax()
        rows.append(_row("taut-string", df, variant, f"N {ok['n_particles'].min()}..{ok['n_particles'].max()}, "
                         f"A {ok['amplitude'].min():g}..{ok['amplitude'].max():g} L",
                         f"frequency error < {STRING_MAX_ERROR:g} % for every N and A",
                         f"max |error| {ok.loc[k, 'err']:.3f} % at N = {ok.loc[k, 'n_particles']}, "
                         f"A = {ok.loc[k, 'amplitude']:g} L", bool(ok["err"].max() < STRING_MAX_ERROR)))
        verdicts, bad = [], []
        for amp, a in ok.groupby("amplitude"):
            m = _monotone_decreasing(a["n_particles"], a["err"])
            verdicts.append(m)
            if m is False:
                bad.append(f"{amp:g}")
        known = [v for v in verdicts if v is not None]
        rows.append(_row("taut-string", df, variant, "each amplitude",
                         "|frequency error| decreases monotonically with N",
                         f"monotone at {sum(known)}/{len(known)} amplitudes"
                         + (f" (not at A = {', '.join(bad)} L)" if bad else ""),
                         None if not known else all(known)))
    return pd.DataFrame(rows, columns=COLUMNS)


def hanging_chain(df: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for variant, cond, g in _groups(df, ("length_convention",)):
        ok = g[g["status"] == "ok"].copy()
        condition = f"L = {'(N-1) a (paper)' if cond['length_convention'] == 'span' else '(N-1/2) a'}"
        if ok.empty:
            rows.append(_row("hanging-chain", df, variant, condition, "within 5 %", "no results", None))
            continue
        ok["err"] = 100 * ok["rel_error"].abs()
        nmax = ok["n_particles"].max()
        at_max = ok[ok["n_particles"] == nmax]
        # the smallest N from which on every mode stays within 5 %
        per_n = ok.groupby("n_particles")["err"].max().sort_index()
        within = per_n < CHAIN_MAX_ERROR
        suff = next((n for n in per_n.index if within.loc[n:].all()), None)
        rows.append(_row("hanging-chain", df, variant, condition,
                         f"every mode within {CHAIN_MAX_ERROR:g} % for sufficient N (read: at N = {nmax})",
                         f"max |error| {at_max['err'].max():.3f} % at N = {nmax}; "
                         + (f"within 5 % from N = {suff}" if suff is not None else "never within 5 %"),
                         bool(at_max["err"].max() < CHAIN_MAX_ERROR)))
        m1 = ok[ok["mode"] == 1].set_index("n_particles")["err"]
        m2 = ok[ok["mode"] == 2].set_index("n_particles")["err"]
        common = m1.index.intersection(m2.index)
        better = (m2.loc[common] < m1.loc[common])
        rows.append(_row("hanging-chain", df, variant, condition, "mode 2 has a smaller error than mode 1",
                         f"at {int(better.sum())}/{len(common)} N"
                         + (f" (mode 1 / mode 2 at N = {common.max()}: {m1.loc[common.max()]:.3f} / "
                            f"{m2.loc[common.max()]:.3f} %)" if len(common) else ""),
                         None if not len(common) else bool(better.all())))
        verdicts, bad = [], []
        for mode, a in ok.groupby("mode"):
            m = _monotone_decreasing(a["n_particles"], a["err"])
            verdicts.append(m)
            if m is False:
                bad.append(str(mode))
        known = [v for v in verdicts if v is not None]
        rows.append(_row("hanging-chain", df, variant, condition, "|error| decreases monotonically with N",
                         f"monotone in {sum(known)}/{len(known)} modes"
                         + (f" (not in mode {', '.join(bad)})" if bad else ""),
                         None if not known else all(known)))
    return pd.DataFrame(rows, columns=COLUMNS)


CLAIMS = {"rigid-impact": rigid_impact, "taut-string": taut_string, "hanging-chain": hanging_chain}


def check(sweep: str, df: pd.DataFrame) -> pd.DataFrame:
    """The claims of ``sweep``'s benchmark checked on its table ``df``."""
    if df.empty:
        return pd.DataFrame(columns=COLUMNS)
    return CLAIMS[df["benchmark"].iloc[0]](df)


def verdict(holds) -> str:
    return {True: "holds", False: "does not hold"}.get(holds, "undecided")
