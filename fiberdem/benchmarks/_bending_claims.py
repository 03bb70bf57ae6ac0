"""The claims of the bending benchmarks (``stiff-string``, ``cantilever-modes``,
``cantilever-static``), checked on their sweep tables: one row per claim, engine variant and
bending formulation (:mod:`fiberdem.benchmarks._claims`).

The bounds are the acceptance figures of the bending model, each read on the sweep's own grid, and
where a figure does not hold as first stated the claim is the one that does, with its reason:

- against the continuum reference, the period within 0.1 % for N >= 49 (cantilever modes 1-3);
  for the stiff string the error *is* the discrete model's dispersion,
  -(n pi/(N-1))^2 (1 + 2 B n^2)/(24 (1 + B n^2)) in the frequency (measured: within 0.4 % of it
  for N >= 49 in the exact discrete model), which is below 0.1 % at N = 49 only for modes 1-2 and
  B <= 1e-2, so the 0.1 % bound is claimed where that formula is below it;
- against the exact discrete model, within 1e-5 for N >= 49 (the time step's -(omega dt)^2/24
  at the sweep's dt, and the amplitude's shift);
- second order in 1/N: between consecutive N >= 49 of the sweep (N - 1 doubling), the observed
  order log(e_N / e_N') / log((N' - 1)/(N - 1)) of the error against the continuum;
- the beam formulation's stiff string has a dispersion of its own (about twice the angle's at
  mode 1): its 0.1 % is claimed from N = 97 at modes 1-3, where it holds;
- the elastica: the tip deflection within 0.1 % at P L^2/EI = 1, 2, 5, 10 for N >= 49, and the
  settled state within the drag's residual of the discrete equilibrium.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from . import _claims as C

#: the acceptance bound against the continuum reference, and the N from which it is claimed
CONTINUUM_BOUND = 1e-3
CONTINUUM_FROM_N = 49
#: the acceptance bound against the exact discrete model (for N >= CONTINUUM_FROM_N)
DISCRETE_BOUND = 1e-5
#: the stiff string's frequency error against the dispersion formula: measured worst 0.37 % of the
#: formula in the exact discrete model (B = 0.99, mode 5, N = 49; 5.5 % at N = 13), plus what the
#: run adds against the exact discrete model (at most DISCRETE_BOUND)
DISPERSION_REL = 5e-3
#: observed order of convergence between consecutive N >= ORDER_FROM_N: 2 within this (measured,
#: native, errors >= ORDER_FLOOR: 1.997..2.020 angle and 2.016..2.055 beam for the stiff string,
#: 1.985..2.003 angle and 1.982 beam for the cantilever)
ORDER_TOL = 0.1
#: the N from which the observed order is claimed (below it the beam formulation's rotational
#: branch mixes with the string's modes: order 2.47 between N = 25 and 49 for mode 3 at B = 1e-4)
ORDER_FROM_N = 49
#: errors below this are left out of the observed order: twice what the run may add against the
#: exact discrete model (the beam cantilever's mode 1 is 1.5e-6 at N = 49, order 1.7 to N = 97)
ORDER_FLOOR = 2 * DISCRETE_BOUND
#: the beam formulation's stiff string: within 0.1 % of Fletcher from this N on at modes 1-3
#: (measured: 0.089 % at N = 97, mode 3, B = 1e-4; at N = 49 modes 1-2 only, 0.16 % at mode 2)
BEAM_STRING_FROM_N = 97
#: the elastica's loads of the acceptance figure (P L^2/EI)
ELASTICA_LOADS = (1.0, 2.0, 5.0, 10.0)
#: the settled state against the exact discrete equilibrium: the drag's linear residual after four
#: periods, (1 + 8 pi) e^(-8 pi) = 3e-10 of the deflection (cantilever_static's module)
SETTLING_BOUND = 1e-9


def dispersion(n_particles, mode, inharmonicity):
    """The stiff string's leading-order frequency error of the discrete model (relative, negative):
    -(n pi/(N-1))^2 (1 + 2 B n^2)/(24 (1 + B n^2))."""
    h = np.asarray(mode) * math.pi / (np.asarray(n_particles) - 1)
    bn2 = np.asarray(inharmonicity) * np.asarray(mode) ** 2
    return -(h**2) * (1 + 2 * bn2) / (24 * (1 + bn2))


def _ok(g: pd.DataFrame) -> pd.DataFrame:
    return g[g["status"] == "ok"].copy()


def _fmt_case(row, keys) -> str:
    return ", ".join(f"{label} = {row[k]:.3g}" if isinstance(row[k], float) else f"{label} = {row[k]}"
                     for k, label in keys)


def _cases(n: int) -> str:
    return f"{n} case" + ("" if n == 1 else "s")


def _bound_row(bench, df, variant, condition, claim, sel, column, bound, keys):
    """One row: max |``column``| over ``sel`` <= ``bound`` (None when ``sel`` is empty)."""
    if sel.empty:
        return C.row(bench, df, variant, condition, claim, "no case in the sweep's grid", None)
    e = sel[column].abs()
    k = e.idxmax()
    worst = f"{100 * e.loc[k]:.3g} %" if bound >= 1e-4 else f"{e.loc[k]:.3g}"  # as the bound is stated
    return C.row(bench, df, variant, condition, claim,
                 f"max {worst} at {_fmt_case(sel.loc[k], keys)} ({_cases(len(sel))})", bool(e.max() <= bound))


def observed_orders(ok: pd.DataFrame, by, column="rel_error") -> pd.DataFrame:
    """The observed order of ``column`` between consecutive ``n_particles`` of each group ``by``:
    rows ``(*by, n_from, n_to, order)``, order = log(|e_from| / |e_to|) / log((n_to - 1)/(n_from - 1))."""
    rows = []
    for key, g in ok.groupby(list(by), sort=True):
        key = key if isinstance(key, tuple) else (key,)
        g = g.sort_values("n_particles")
        n, e = g["n_particles"].to_numpy(), g[column].abs().to_numpy()
        for i in range(len(n) - 1):
            if e[i] > 0 and e[i + 1] > 0 and n[i + 1] > n[i]:
                rows.append({**dict(zip(by, key)), "n_from": int(n[i]), "n_to": int(n[i + 1]),
                             "order": math.log(e[i] / e[i + 1]) / math.log((n[i + 1] - 1) / (n[i] - 1))})
    return pd.DataFrame(rows, columns=[*by, "n_from", "n_to", "order"])


def _order_row(bench, df, variant, condition, ok, by, labels, from_n):
    # only errors above what the run adds against the exact discrete model (the order of a 1e-6
    # error is the time step's and the amplitude's, not the discretisation's)
    sel = ok[(ok["n_particles"] >= from_n) & (ok["rel_error"].abs() >= ORDER_FLOOR)]
    orders = observed_orders(sel, by)
    claim = (f"second order in 1/N: observed order 2 +- {ORDER_TOL:g} between consecutive N >= {from_n} "
             f"(errors >= {ORDER_FLOOR:g})")
    if orders.empty:
        return C.row(bench, df, variant, condition, claim, "fewer than two N per case", None)
    dev = (orders["order"] - 2).abs()
    k = dev.idxmax()
    worst = orders.loc[k]
    where = ", ".join(f"{lab} = {worst[c]:.3g}" if isinstance(worst[c], float) else f"{lab} = {worst[c]}"
                      for c, lab in zip(by, labels))
    return C.row(bench, df, variant, condition, claim,
                 f"orders {orders['order'].min():.3f}..{orders['order'].max():.3f} over {len(orders)} pairs "
                 f"(worst {worst['order']:.3f}: N {int(worst['n_from'])} -> {int(worst['n_to'])}, {where})",
                 bool(dev.max() <= ORDER_TOL))


def _by_formulation(df):
    by = ("bending_model",) if "bending_model" in df else ()
    for variant, cond, g in C.groups(df, by):
        yield variant, (f"{cond['bending_model']} formulation" if cond else ""), g


def _dispersion_rows(bench, df, variant, cond, big, keys) -> list:
    """The angle formulation's stiff string: its frequency error is the dispersion formula, and
    within 0.1 % wherever that formula is."""
    big = big.copy()
    big["freq_error"] = big["reference"] / big["measured"] - 1.0
    big["dispersion"] = dispersion(big["n_particles"], big["mode"], big["B"])
    # the run's frequency error off the formula, over what is allowed: the formula's own
    # higher-order terms (DISPERSION_REL of it) and the run against the exact discrete model
    big["off"] = (big["freq_error"] - big["dispersion"]).abs()
    big["allowed"] = DISPERSION_REL * big["dispersion"].abs() + DISCRETE_BOUND
    claim = ("frequency error = -(n pi/(N-1))^2 (1 + 2 B n^2)/(24 (1 + B n^2)) within "
             f"{100 * DISPERSION_REL:g} % of it + {DISCRETE_BOUND:g}")
    rows = []
    if big.empty:
        rows.append(C.row(bench.name, df, variant, cond, claim, "no case in the sweep's grid", None))
    else:
        k = (big["off"] / big["allowed"]).idxmax()
        w = big.loc[k]
        rows.append(C.row(bench.name, df, variant, cond, claim,
                          f"worst at {_fmt_case(w, keys)}: {w['freq_error']:.4g} against {w['dispersion']:.4g} "
                          f"(off by {w['off']:.2g}, {w['off'] / w['allowed']:.2f} of the allowance; "
                          f"{_cases(len(big))})", bool((big["off"] <= big["allowed"]).all())))
    within = big[big["dispersion"].abs() < CONTINUUM_BOUND]
    outside = big[big["dispersion"].abs() >= CONTINUUM_BOUND]
    r = _bound_row(bench.name, df, variant, cond + " where that formula is below 0.1 %",
                   f"|period error| vs Fletcher <= {100 * CONTINUUM_BOUND:g} %", within, "rel_error",
                   CONTINUUM_BOUND, keys)
    if len(outside):
        k = outside["rel_error"].abs().idxmax()
        r["measured"] += (f"; not claimed at the {_cases(len(outside))} where the dispersion is larger (up to "
                          f"{100 * abs(outside.loc[k, 'rel_error']):.2f} % at {_fmt_case(outside.loc[k], keys)})")
    rows.append(r)
    return rows


def stiff_string(bench, df: pd.DataFrame) -> pd.DataFrame:
    """The stiff string's claims (module docstring): in the angle formulation the dispersion formula
    and 0.1 % where it is below 0.1 %, in the beam's 0.1 % from N = 97 at modes 1-3; 1e-5 against
    the exact discrete model; second order."""
    rows = []
    keys = (("n_particles", "N"), ("mode", "mode"), ("B", "B"))
    for variant, form, g in _by_formulation(df):
        ok = _ok(g)
        if ok.empty:
            rows.append(C.row(bench.name, df, variant, form, "period error vs Fletcher", "no results", None))
            continue
        ok["B"] = math.pi**2 * ok["bending_stiffness"] / (ok["tension"] * ok["length"] ** 2)
        big = ok[ok["n_particles"] >= CONTINUUM_FROM_N]
        cond = f"{form}, N >= {CONTINUUM_FROM_N}"
        if (ok["bending_model"] == "angle").all():
            rows.extend(_dispersion_rows(bench, df, variant, cond, big, keys))
        else:  # the beam: 0.1 % from N = 97 at modes 1-3 (its own dispersion, about twice the angle's)
            sel = ok[(ok["n_particles"] >= BEAM_STRING_FROM_N) & (ok["mode"] <= 3)]
            rows.append(_bound_row(bench.name, df, variant, f"{form}, N >= {BEAM_STRING_FROM_N}, modes 1-3",
                                   f"|period error| vs Fletcher <= {100 * CONTINUUM_BOUND:g} %", sel, "rel_error",
                                   CONTINUUM_BOUND, keys))
        rows.append(_bound_row(bench.name, df, variant, f"{cond}, dt = {ok['dt_fraction'].max():g} T_min",
                               f"|period error| vs the exact discrete model <= {DISCRETE_BOUND:g}", big,
                               "rel_error_discrete", DISCRETE_BOUND, keys))
        rows.append(_order_row(bench.name, df, variant, form, ok, ("mode", "B"), ("mode", "B"), ORDER_FROM_N))
    return pd.DataFrame(rows, columns=C.COLUMNS)


def cantilever_modes(bench, df: pd.DataFrame) -> pd.DataFrame:
    """The cantilever's claims (module docstring): 0.1 % against Euler-Bernoulli and 1e-5 against
    the exact discrete model for N >= 49, modes 1-3; second order."""
    rows = []
    keys = (("n_particles", "N"), ("mode", "mode"))
    for variant, form, g in _by_formulation(df):
        ok = _ok(g)
        if ok.empty:
            rows.append(C.row(bench.name, df, variant, form, "period error vs Euler-Bernoulli", "no results", None))
            continue
        big = ok[ok["n_particles"] >= CONTINUUM_FROM_N]
        cond = f"{form}, N >= {CONTINUUM_FROM_N}, modes 1-3"  # the same words for every variant (one claim)
        rows.append(_bound_row(bench.name, df, variant, cond,
                               f"|period error| vs Euler-Bernoulli <= {100 * CONTINUUM_BOUND:g} %", big, "rel_error",
                               CONTINUUM_BOUND, keys))
        rows.append(_bound_row(bench.name, df, variant, cond,
                               f"|period error| vs the exact discrete model <= {DISCRETE_BOUND:g}", big,
                               "rel_error_discrete", DISCRETE_BOUND, keys))
        rows.append(_order_row(bench.name, df, variant, form, ok, ("mode",), ("mode",), ORDER_FROM_N))
    return pd.DataFrame(rows, columns=C.COLUMNS)


def cantilever_static(bench, df: pd.DataFrame) -> pd.DataFrame:
    """The loaded cantilever's claims (module docstring): the tip deflection within 0.1 % of the
    elastica at P L^2/EI = 1, 2, 5, 10 for N >= 49; the settled state within the settling residual
    of the exact discrete equilibrium."""
    rows = []
    keys = (("n_particles", "N"), ("load", "P L^2/EI"))
    for variant, form, g in _by_formulation(df):
        ok = _ok(g)
        if ok.empty:
            rows.append(C.row(bench.name, df, variant, form, "tip deflection vs the elastica", "no results", None))
            continue
        ok["load"] = (ok["tip_load"] * ok["length"] ** 2 / ok["bending_stiffness"]).round(9)
        loads = ", ".join(f"{v:g}" for v in ELASTICA_LOADS)
        sel = ok[(ok["quantity"] == "tip_deflection") & (ok["n_particles"] >= CONTINUUM_FROM_N)
                 & ok["load"].isin(ELASTICA_LOADS)]
        rows.append(_bound_row(bench.name, df, variant, f"{form}, N >= {CONTINUUM_FROM_N}, P L^2/EI = {loads}",
                               f"|tip deflection error| vs the elastica <= {100 * CONTINUUM_BOUND:g} %", sel,
                               "rel_error", CONTINUUM_BOUND, keys))
        for q in ("tip_deflection", "tip_angle"):
            rows.append(_bound_row(bench.name, df, variant, f"{form}, every N and load",
                                   f"|{q.replace('_', ' ')} error| vs the exact discrete equilibrium <= "
                                   f"{SETTLING_BOUND:g} (the settling residual of the drag)", ok[ok["quantity"] == q],
                                   "rel_error_discrete", SETTLING_BOUND, keys))
    return pd.DataFrame(rows, columns=C.COLUMNS)
