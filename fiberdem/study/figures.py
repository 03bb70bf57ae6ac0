"""The study's figures, drawn from the tables only (matplotlib, Agg backend).

Two kinds, both found by :func:`figure_names` (``fiberdem study figures`` draws them all; the
Makefile knows none by name):

- **generic**: ``error-<sweep>`` for every sweep (``statistics-<sweep>`` for a benchmark judged by
  statistics: each observable's ensemble mean with its 95 % interval along the axis): |relative error| against the benchmark's reference
  (solid) and against the exact discrete model (dotted) along the axis the sweep declares
  (``[figure] x = "<grid key>"``; default: the grid axis with the most values), the worst case over
  the other axes, one line per engine variant, one panel per measured quantity. A new benchmark gets
  it with no edit.
- **paper figures**: :data:`PAPER_FIGURES`, each registered with the benchmark whose table it reads
  (drawn only when that benchmark's sweep exists), plus the cross-engine agreement.

Every engine variant that has rows is drawn, in the colours and markers of
:mod:`fiberdem.study.style` (one table for every figure).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from .. import analytic, paths  # noqa: E402
from ..benchmarks import benchmark_names, get_benchmark  # noqa: E402
from ..benchmarks.fabric_drum import OBSERVABLES, ensembles  # noqa: E402
from ..errors import UnknownNameError  # noqa: E402
from . import tables as _tables  # noqa: E402
from .style import order as _engine_order  # noqa: E402
from .style import style  # noqa: E402
from .sweeps import expand_axis, load, sweep_names  # noqa: E402
from .tables import param_column  # noqa: E402


class Tables:
    """Lazy access to the written tables of one study root."""

    def __init__(self, quick: bool = False):
        self.quick = quick
        self._cache: dict[str, pd.DataFrame] = {}

    def __getitem__(self, name: str) -> pd.DataFrame:
        if name not in self._cache:
            path = paths.table(name, self.quick)
            self._cache[name] = _tables.read(name, self.quick) if path.exists() else pd.DataFrame()
        return self._cache[name]

    def ok(self, name: str) -> pd.DataFrame:
        df = self[name]
        return df[df["status"] == "ok"] if not df.empty else df


def _variants(df: pd.DataFrame):
    """(variant, engine, integrator) in a stable order: native first."""
    if df.empty:
        return []
    v = df[["variant", "engine", "integrator"]].drop_duplicates()
    v = v.assign(k=v["engine"].map(_engine_order)).sort_values(["k", "variant"])
    return list(v[["variant", "engine", "integrator"]].itertuples(index=False, name=None))


def _label(variant, engine, integrator) -> str:
    return f"{variant} ({integrator})"


def _empty_note(ax, what: str):
    ax.text(0.5, 0.5, f"no {what} yet", transform=ax.transAxes, ha="center", va="center", color="0.4")


def _failed_note(fig, df: pd.DataFrame):
    if not df.empty and (df["status"] != "ok").any():
        bad = df[df["status"] != "ok"]
        n = bad[["variant", "case_id"]].drop_duplicates().shape[0]
        fig.text(0.01, 0.005, f"{n} failed cases not drawn (see the table's status/message)", fontsize=7,
                 color="C3")


def freq_error(df: pd.DataFrame) -> pd.Series:
    """Relative frequency error f/f_ref - 1 = T_ref/T - 1, from the period columns."""
    return df["reference"] / df["measured"] - 1.0


# --- Fig. 7 and 8: rigid impact -------------------------------------------------------------------


def _rigid(t: Tables, quantity: str, ylabel: str, figno: int):
    df = t["rigid-impact"]
    ok = t.ok("rigid-impact")
    ana = t["analytic-rigid-impact"]
    masses = ["particle", "effective"]
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), sharex=True, height_ratios=[3, 2])
    for j, dm in enumerate(masses):
        top, bot = axes[0, j], axes[1, j]
        if not ana.empty:
            a = ana[ana["quantity"] == quantity].sort_values("angle_deg")
            top.plot(a["angle_deg"], a["reference"], "k-", lw=1, label="Eq. 14-15 (exact)")
        sel = ok[(ok["quantity"] == quantity) & (ok["damping_mass"] == dm)] if not ok.empty else ok
        if sel.empty:
            _empty_note(bot, "results")
        for variant, engine, integ in _variants(sel):
            s = sel[sel["variant"] == variant].sort_values("angle_deg")
            st = style(variant, engine)
            top.plot(s["angle_deg"], s["measured"], ls="none", ms=5, label=_label(variant, engine, integ), **st)
            bot.plot(s["angle_deg"], 100 * s["rel_error"], ls="-", lw=0.8, ms=4, **st)
        top.set_title(f"damping mass in Eq. 6: {dm}")
        top.set_ylabel(ylabel)
        bot.axhline(0, color="0.6", lw=0.5)
        for lim in (2, -2):
            bot.axhline(lim, color="0.6", lw=0.5, ls=":")
        bot.set_xlabel(r"initial angle $\beta$ (deg)")
        bot.set_ylabel("error (%)" + (r" of $|V^-|$" if quantity == "velocity_after" else ""))
        top.grid(alpha=0.3)
        bot.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"Fig. {figno}: rigid fiber after the impact (dotted: the paper's 2 %)")
    _failed_note(fig, df)
    fig.tight_layout()
    return fig


def fig07_velocity(t: Tables):
    return _rigid(t, "velocity_after", r"$V^+_{y,CM}$ (m/s)", 7)


def fig08_angular_velocity(t: Tables):
    return _rigid(t, "angular_velocity_after", r"$\dot\theta^+_z$ (rad/s)", 8)


# --- Fig. 10 and error vs amplitude: taut string ---------------------------------------------------


def _panels(n: int, **kw):
    fig, axes = plt.subplots(1, max(n, 1), figsize=(3.6 * max(n, 1) + 1, 4), sharey=True, squeeze=False, **kw)
    return fig, axes[0]


def fig10_string_frequency(t: Tables):
    df = t["taut-string"]
    ok = t.ok("taut-string")
    vs = _variants(ok)
    fig, axes = _panels(len(vs))
    if not vs:
        _empty_note(axes[0], "results")
    amps = sorted(ok["amplitude"].unique()) if not ok.empty else []
    cmap = plt.get_cmap("viridis")
    for ax, (variant, engine, integ) in zip(axes, vs):
        s = ok[ok["variant"] == variant]
        for i, amp in enumerate(amps):
            a = s[s["amplitude"] == amp].sort_values("n_particles")
            ax.plot(a["n_particles"], 100 * freq_error(a).abs(), "-", marker=style(variant, engine)["marker"],
                    color=cmap(i / max(len(amps) - 1, 1)), ms=4, label=f"A = {amp:g} L")
        ax.axhline(2, color="0.5", ls=":", lw=0.8)
        ax.set_yscale("log")
        ax.set_xlabel("particles N")
        ax.set_title(_label(variant, engine, integ), fontsize=9)
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("|frequency error| vs Duffing, Eq. 17 (%)")
    axes[0].legend(fontsize=7)
    fig.suptitle("Fig. 10: taut string, frequency error vs N (dotted: the paper's 2 %)")
    _failed_note(fig, df)
    fig.tight_layout()
    return fig


def string_error_vs_amplitude(t: Tables):
    df = t["taut-string"]
    ok = t.ok("taut-string")
    ana = t["analytic-taut-string"]
    vs = _variants(ok)
    fig, axes = _panels(len(vs))
    if not vs:
        _empty_note(axes[0], "results")
    ns = sorted(ok["n_particles"].unique()) if not ok.empty else []
    cmap = plt.get_cmap("plasma")
    for ax, (variant, engine, integ) in zip(axes, vs):
        s = ok[ok["variant"] == variant]
        for i, n in enumerate(ns):
            c = cmap(0.85 * i / max(len(ns) - 1, 1))
            a = s[s["n_particles"] == n].sort_values("amplitude")
            ax.plot(a["amplitude"], 100 * freq_error(a).abs(), "-", marker=style(variant, engine)["marker"],
                    color=c, ms=4, label=f"N = {n}")
            if not ana.empty:
                r = ana[ana["n_particles"] == n].sort_values("amplitude")
                # the beaded string's exact linear frequency vs Duffing: the model reduction alone
                ax.plot(r["amplitude"], 100 * (r["reference"] / r["reference_discrete"] - 1).abs(), ":", color=c,
                        lw=0.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("initial amplitude A / L")
        ax.set_title(_label(variant, engine, integ), fontsize=9)
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("|frequency error| vs Duffing, Eq. 17 (%)")
    axes[0].legend(fontsize=7)
    fig.suptitle("Taut string: frequency error vs amplitude (dotted: linear beaded string vs Duffing)")
    _failed_note(fig, df)
    fig.tight_layout()
    return fig


# --- Fig. 12: hanging chain ------------------------------------------------------------------------


def fig12_hanging_period(t: Tables):
    df = t["hanging-chain"]
    ok = t.ok("hanging-chain")
    ana = t["analytic-hanging-chain"]
    vs = _variants(ok)
    convs = ["span", "edge"]
    fig, axes = plt.subplots(2, max(len(vs), 1), figsize=(3.6 * max(len(vs), 1) + 1, 7), sharey=True,
                             sharex=True, squeeze=False)
    if not vs:
        _empty_note(axes[0, 0], "results")
    for j, (variant, engine, integ) in enumerate(vs):
        for i, conv in enumerate(convs):
            ax = axes[i, j]
            s = ok[(ok["variant"] == variant) & (ok["length_convention"] == conv)]
            for mode in sorted(ok["mode"].unique()):
                c = f"C{int(mode) - 1}"
                a = s[s["mode"] == mode].sort_values("n_particles")
                ax.plot(a["n_particles"], 100 * a["rel_error"].abs(), "-", marker=style(variant, engine)["marker"],
                        color=c, ms=4, label=f"mode {mode}")
                if not ana.empty:
                    r = ana[(ana["mode"] == mode) & (ana["length_convention"] == conv)].sort_values("n_particles")
                    ax.plot(r["n_particles"], 100 * r["discrete_vs_reference"].abs(), ":", color=c, lw=0.8)
            ax.axhline(5, color="0.5", ls=":", lw=0.8)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_title(f"{_label(variant, engine, integ)}, L = {'(N-1) a' if conv == 'span' else '(N-1/2) a'}",
                         fontsize=8)
            ax.grid(alpha=0.3, which="both")
            if i == 1:
                ax.set_xlabel("particles N")
        for i in range(2):
            axes[i, 0].set_ylabel("|period error| vs Eq. 21 (%)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Fig. 12: hanging chain, period error vs N (dotted: exact discrete chain vs Eq. 21; 5 % line)")
    _failed_note(fig, df)
    fig.tight_layout()
    return fig


# --- cross-engine agreement ------------------------------------------------------------------------


#: where an exact agreement (difference 0) is drawn on the log scale
FLOOR = 1e-18


def cross_engine_agreement(t: Tables):
    ag = t["agreement"]
    benches = [b for b in _study_benchmarks() if ag.empty or b in set(ag["benchmark"])] or ["(none)"]
    fig, axes = plt.subplots(1, len(benches), figsize=(4.3 * len(benches) + 0.1, 4.2), sharey=True,
                             squeeze=False)
    axes = axes[0]
    for ax, bench in zip(axes, benches):
        a = ag[ag["benchmark"] == bench] if not ag.empty else ag
        ax.set_title(bench)
        if a.empty:
            _empty_note(ax, "external-engine results")
            continue
        for (variant, native_variant, quantity), g in a.groupby(["variant", "native_variant", "quantity"],
                                                                sort=True):
            engine = g["engine"].iloc[0]
            st = style(variant, engine)
            if quantity == "angular_velocity_after":
                st["markerfacecolor"] = "none"
            d = (g["scaled_difference"] if "scaled_difference" in g else g["difference"]).abs().to_numpy()
            x = np.arange(len(g))
            ax.plot(x, np.maximum(d, FLOOR), ls="none", ms=4, label=f"{variant} vs {native_variant}: {quantity}",
                    **st)
        ax.axhline(np.finfo(float).eps, color="0.5", ls=":", lw=0.8)
        ax.set_yscale("log")
        ax.set_ylim(FLOOR / 3, None)
        ax.set_xlabel("case (sweep order)")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=6)
    axes[0].set_ylabel("|engine - native| / the motion's scale")
    fig.suptitle("Cross-engine agreement: each external engine vs native with the same integrator and "
                 f"parameters, on the scale of the motion each observable measures (tables/agreement.csv "
                 f"scale_of; dotted: double epsilon; exact zeros drawn at {FLOOR:g})", fontsize=10)
    fig.tight_layout()
    return fig


# --- friction: measured against the exact curve ------------------------------------------------


def _against_curve(t: Tables, sweep: str, x: str, quantity: str, panel: str, ylabel: str, title: str,
                   scale=None):
    """``quantity`` against ``x``, one panel per value of ``panel``: every engine variant's points
    and the benchmark's exact reference on the sweep's fine analytic grid (black line). ``scale``:
    a function of a table that divides both (a ratio such as v_t+/v_t-), or None."""
    df, ok, ana = t[sweep], t.ok(sweep), t[f"analytic-{sweep}"]
    values = sorted(ok[panel].unique()) if not ok.empty else [None]
    fig, axes = _panels(len(values))
    for ax, val in zip(axes, values):
        if val is None:
            _empty_note(ax, "results")
            continue
        if not ana.empty:
            # the fine grid varies the panel's parameter or leaves it at the default (one curve for all)
            same = (ana[panel] == val) if ana[panel].notna().any() else True
            a = ana[(ana["quantity"] == quantity) & same].sort_values(x)
            y = a["reference"] / (scale(a) if scale else 1.0)
            ax.plot(a[x], y, "k-", lw=1, label="exact")
        sel = ok[(ok["quantity"] == quantity) & (ok[panel] == val)]
        for variant, engine, integ in _variants(sel):
            v = sel[sel["variant"] == variant].sort_values(x)
            ax.plot(v[x], v["measured"] / (scale(v) if scale else 1.0), ls="none", ms=5,
                    label=_label(variant, engine, integ), **style(variant, engine))
        ax.set_title(f"{panel} = {val}", fontsize=9)
        ax.set_xlabel(x)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(ylabel)
    axes[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    _failed_note(fig, df)
    fig.tight_layout()
    return fig


def incline_acceleration(t: Tables):
    """The acceleration along the slope of every engine variant against Coulomb's law (black line):
    zero while the fiber sticks (tan a <= mu), g (sin a - mu cos a) once it slides; the sphere rolls at
    5/7 g sin a up to tan a = 7 mu / 2. What to look at: the points on the line on both sides of
    each threshold, in every engine."""
    return _against_curve(t, "incline", "angle_deg", "acceleration", "body", "acceleration along the slope (m/s$^2$)",
                          "Incline: acceleration vs angle\n(line: Coulomb's law exactly; the fiber sticks below "
                          "atan mu, the sphere rolls at 5/7 g sin a below atan 7 mu / 2)")


def sliding_impact_tangential(t: Tables):
    """The tangential velocity after the impact over the one before, every engine variant, against
    the impulse-momentum solution with Coulomb friction and the nominal restitution (black line).
    What to look at: above the gross-sliding threshold the points lie on the line; below it the rigid
    theory has the sphere leave rolling (the flat part of the line) while the DEM's tangential spring
    decides (Maw, Barber & Fawcett 1976), and the engines' springs are compared with each other."""
    return _against_curve(t, "sliding-impact", "tangential_velocity", "tangential_velocity_after", "tensile",
                          r"$v_t^+ / v_t^-$", "Sliding impact: tangential velocity ratio vs the incident one\n"
                          "(line: impulse-momentum with Coulomb friction, nominal e)",
                          scale=lambda d: d["tangential_velocity"].where(d["tangential_velocity"] != 0))


def oblique_impact_rebound(t: Tables):
    """The tangential restitution of two spheres colliding obliquely (beta = -u_t+ / u_t-, the contact
    point's tangential velocity after over before) against the incidence, every engine variant, over
    impulse-momentum with Coulomb friction (black line: -1 + 7/2 mu (1 + e) / tan a in gross sliding,
    0 below the threshold, where the rigid theory has the contact point stop). What to look at: above
    the threshold (51.6 deg) the points on the line, closer at the smaller overlap (the normal turns
    during a contact); below it the tangential spring reverses the contact point (beta > 0, Maw's
    regime) alike in every engine."""
    return _against_curve(t, "oblique-impact", "incidence_deg", "tangential_restitution", "max_overlap",
                          r"$\beta = -u_t^+ / u_t^-$", "Oblique impact of two spheres: tangential restitution vs "
                          "incidence\n(line: impulse-momentum with Coulomb friction, nominal e)")


def drum_rolling_period(t: Tables):
    """The period of a sphere rolling in a rotating drum against the drum's angular velocity, one
    panel per drum radius, every engine variant, over the exact period (black line:
    4 K(sin^2(theta_0/2)) sqrt((R - r)(1 + 2/5) / g), the same at every omega). What to look at: the
    points on the flat line in both engines."""
    return _against_curve(t, "drum-single", "angular_velocity", "period", "drum_radius", "period (s)",
                          "Drum: period of a rolling sphere vs the drum's angular velocity\n(line: the exact "
                          "pendulum of length (R - r)(1 + 2/5), independent of omega)")


def drum_carry_threshold(t: Tables):
    """The rigid fiber's carry threshold Fr_c = omega^2 R_cm / g against the friction coefficient, one
    panel per fiber length, every engine variant's bisection in omega, over the closed form (black
    line: sqrt(1 + W^2), the force and moment balance of the fiber turning with the wall) and the
    point body's sqrt(1 + 1 / mu^2) (grey dashed). What to look at: the points on the black line in
    both engines (within 1 %), below the point body's curve."""
    fig = _against_curve(t, "drum-single-carry", "friction", "carry_threshold", "n_particles",
                         r"$Fr_c = \omega^2 R_{cm} / g$", "Drum: the rigid fiber's carry threshold vs friction\n"
                         "(line: the force and moment balance, sqrt(1 + W^2); dashed: a point body, "
                         "sqrt(1 + 1/mu^2))")
    ana = t["analytic-drum-single-carry"]
    if not ana.empty:
        mu = np.linspace(float(ana["friction"].min()), float(ana["friction"].max()), 81)
        for ax in fig.axes:
            ax.plot(mu, [analytic.drum_carry_threshold_point(m) for m in mu], color="0.5", ls="--", lw=1,
                    label="point body")
        fig.axes[0].legend(fontsize=7)
    return fig


# --- bending: error vs N per mode (or load) and per formulation -----------------------------------

#: the acceptance bounds drawn on the bending figures: against the continuum (0.1 %) and against the
#: exact discrete model (1e-5)
BENDING_BOUNDS = (1e-3, 1e-5)


def _bending_models(ok: pd.DataFrame, ana: pd.DataFrame) -> list:
    have = set(ok["bending_model"]) if "bending_model" in ok else set()
    have |= set(ana["bending_model"]) if "bending_model" in ana else set()
    return sorted(have) or ["angle"]


def _formulation_free(variant: str, ok: pd.DataFrame) -> str:
    """A variant's label without its formulation suffix (``native-vv-beam`` -> ``native-vv``), where
    the formulation is a column of the table (the bending figures draw it as a row of panels)."""
    for model in (set(ok["bending_model"]) if "bending_model" in ok else ()):
        if variant.endswith(f"-{model}"):
            return variant[: -len(model) - 1]
    return variant


def _bending_style(variant: str, engine: str, ok: pd.DataFrame, colour) -> dict:
    base = _formulation_free(variant, ok)
    return {"marker": style(base, engine)["marker"], "color": colour,
            "markerfacecolor": "none" if "-" in base or engine != "native" else colour}


def _second_order_guide(ax, ns, err):
    """A dash-dotted line proportional to (N - 1)^-2 through three times the largest error at the
    smallest N (above the data, so that it hides none of it)."""
    ns = np.asarray(sorted(ns), float)
    if len(ns) < 2 or not np.isfinite(err) or err <= 0:
        return
    ax.plot(ns, 3 * err * ((ns - 1) / (ns[0] - 1)) ** -2, "-.", color="0.45", lw=0.8)


def _bending_convergence(t: Tables, sweep: str, series: str, series_label, columns, title: str):
    """|relative error| vs N, log-log: one row of panels per bending formulation, one panel per
    entry of ``columns`` (``(label, select)``: ``select`` picks the rows of a table for the panel),
    one colour per value of ``series`` (``series_label(value, rows)`` names it), the marker by engine
    variant (its formulation suffix left out: the row says it). Solid: against the benchmark's (continuum) reference; dotted: against the exact
    discrete model; thin dashed: the exact discrete model against the reference, on the sweep's fine
    analytic grid (where it varies N); dash-dotted: a (N - 1)^-2 guide; grey dotted: 0.1 % and 1e-5."""
    df, ok, ana = t[sweep], t.ok(sweep), t[f"analytic-{sweep}"]
    models = _bending_models(ok, ana)
    fig, axes = plt.subplots(len(models), len(columns), figsize=(3.9 * len(columns) + 1, 3.6 * len(models) + 0.6),
                             sharex=True, sharey=True, squeeze=False)
    values = sorted(ok[series].unique()) if not ok.empty else []
    colour = {v: f"C{i}" for i, v in enumerate(values)}
    vs = _variants(ok)
    for i, model in enumerate(models):
        for j, (col_label, select) in enumerate(columns):
            ax = axes[i, j]
            s = select(ok[ok["bending_model"] == model]) if not ok.empty else ok
            if s.empty:
                _empty_note(ax, f"{model} results")
            for v in values:
                a = s[s[series] == v]
                for variant, engine, _integ in vs:
                    r = a[a["variant"] == variant].sort_values("n_particles")
                    if r.empty:
                        continue
                    st = {**_bending_style(variant, engine, ok, colour[v]), "ms": 4}
                    ax.plot(r["n_particles"], r["rel_error"].abs(), "-", lw=0.9, **st)
                    d = r["rel_error_discrete"].abs()
                    ax.plot(r["n_particles"][d > 0], d[d > 0], ":", lw=0.9, **st)
                if not ana.empty and ana["n_particles"].nunique() > 1:
                    c = select(ana[(ana["bending_model"] == model) & (ana[series] == v)]).sort_values("n_particles")
                    ax.plot(c["n_particles"], c["discrete_vs_reference"].abs(), "--", color=colour[v], lw=0.6,
                            alpha=0.7)
            if not s.empty:
                n0 = s["n_particles"].min()
                _second_order_guide(ax, sorted(s["n_particles"].unique()), s[s["n_particles"] == n0]["rel_error"].abs().max())
            for bound in BENDING_BOUNDS:
                ax.axhline(bound, color="0.5", ls=":", lw=0.8)
            ax.set_xscale("log")
            ax.set_yscale("log")
            if not ok.empty:  # the sweep's N as the ticks (a log axis over about one decade labels its minor ticks)
                ns = sorted(ok["n_particles"].unique())
                ax.set_xticks(ns, [str(n) for n in ns])
                ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
            ax.set_title(f"{model}: {col_label}" if col_label else model, fontsize=9)
            ax.grid(alpha=0.3, which="both")
            if i == len(models) - 1:
                ax.set_xlabel("particles N")
        axes[i, 0].set_ylabel("|relative error|")
    handles = [plt.Line2D([], [], color=colour[v], lw=1.2, label=series_label(v, ok[ok[series] == v]))
               for v in values]
    seen = {}
    for variant, engine, integ in vs:  # one marker per engine variant, whichever formulation
        seen.setdefault(_label(_formulation_free(variant, ok), engine, integ), _bending_style(variant, engine, ok, "k"))
    handles += [plt.Line2D([], [], ls="none", label=lab, **st) for lab, st in seen.items()]
    handles += [plt.Line2D([], [], color="k", ls="-", label="vs the continuum"),
                plt.Line2D([], [], color="k", ls=":", label="vs the exact discrete model")]
    if not ana.empty and ana["n_particles"].nunique() > 1:
        handles.append(plt.Line2D([], [], color="k", ls="--", lw=0.6, label="discrete model vs continuum (exact)"))
    handles.append(plt.Line2D([], [], color="0.45", ls="-.", label="(N - 1)$^{-2}$"))
    axes[0, -1].legend(handles=handles, fontsize=6.5, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    fig.suptitle(title + "\n(grey dotted: 0.1 % and 1e-5)", fontsize=9)
    _failed_note(fig, df)
    fig.tight_layout()
    return fig


def bending_stiff_string(t: Tables):
    """|period error| of the stiff string against N, one colour per mode, one panel per
    B = pi^2 EI/(T0 L^2) and per bending formulation; solid against Fletcher's f_n = n c/(2L)
    sqrt(1 + B n^2), dotted against the exact discrete model, thin dashed the exact discrete model
    against Fletcher. What to look at: the solid lines on the dashed ones (the error is the discrete
    model's dispersion, -(n pi/(N-1))^2 (1 + 2 B n^2)/(24 (1 + B n^2)) in the frequency) and parallel
    to the (N - 1)^-2 guide (second order); the dotted lines (time step and amplitude) below 1e-5
    from N = 49 on; every engine's markers on top of each other."""
    ok = t.ok("stiff-string")
    ana = t["analytic-stiff-string"]
    eis = sorted(set(ok["bending_stiffness"]) if not ok.empty else set(ana.get("bending_stiffness", [])))

    def label_b(ei):
        p = ok[ok["bending_stiffness"] == ei] if not ok.empty else ana[ana["bending_stiffness"] == ei]
        b = np.pi**2 * ei / (p["tension"].iloc[0] * p["length"].iloc[0] ** 2) if len(p) else np.nan
        return f"B = {b:.2g}"

    columns = [(label_b(ei), lambda d, ei=ei: d[d["bending_stiffness"] == ei]) for ei in eis] or [("", lambda d: d)]
    return _bending_convergence(t, "stiff-string", "mode", lambda v, _r: f"mode {v}", columns,
                                "Stiff string: period error vs N, per mode, B and bending formulation")


def bending_cantilever_modes(t: Tables):
    """|period error| of the cantilever's modes 1-3 against N, one colour per mode, one row per
    bending formulation; solid against Euler-Bernoulli, dotted against the exact discrete
    eigenperiod, thin dashed the discrete eigenperiod against Euler-Bernoulli. What to look at: the
    solid lines parallel to the (N - 1)^-2 guide (second order, with L = (N - 1) a) and below 0.1 %
    from N = 49 on; the dotted ones (time step and amplitude) below 1e-5."""
    return _bending_convergence(t, "cantilever-modes", "mode", lambda v, _r: f"mode {v}", [("", lambda d: d)],
                                "Cantilever: period error vs N, per mode and bending formulation")


def bending_cantilever_static(t: Tables):
    """|relative error| of the tip deflection and tip angle of the loaded cantilever against N, one
    colour per load P L^2/EI, one row per bending formulation; solid against the elastica, dotted
    against the exact discrete equilibrium. What to look at: second order at the small loads; at
    P L^2/EI = 10 the error levels off near P/EA = 1e-3 (the bonds' extension, which the inextensible
    elastica leaves out); the dotted lines are the settling residual, about 1e-11."""
    def label_p(v, rows):
        return f"P L$^2$/EI = {v * rows['length'].iloc[0] ** 2 / rows['bending_stiffness'].iloc[0]:.3g}" if len(rows) \
            else f"P = {v:g} N"

    columns = [(q.replace("_", " "), lambda d, q=q: d[d["quantity"] == q]) for q in ("tip_deflection", "tip_angle")]
    return _bending_convergence(t, "cantilever-static", "tip_load", label_p, columns,
                                "Cantilever under a tip load: error vs N, per load and bending formulation")


def cantilever_elastica(t: Tables):
    """The tip deflection of the loaded cantilever against the tip load P (the sweep's EI = 1e-3
    N m^2 and L = 1 m: P L^2/EI = 1000 P), every engine variant and N, against the elastica (black
    line; Bisshopp & Drucker 1945: 0.30172 L at P L^2/EI = 1), one panel per bending formulation.
    What to look at: every point on the line, which bends away from the linear P L^3/(3 EI) at the
    large loads."""
    return _against_curve(t, "cantilever-static", "tip_load", "tip_deflection", "bending_model",
                          "tip deflection (m)", "Cantilever under a tip load: tip deflection vs the load\n"
                          "(line: the elastica, scipy solve_bvp)")


def _study_benchmarks() -> list[str]:
    """The benchmarks that have a study sweep, in listing order."""
    have = {load(s).benchmark for s in sweep_names()}
    return [b for b in benchmark_names() if b in have]


def _own_axes(n: int, columns: int):
    """A figure of ``n`` panels in rows of ``columns``, each with its own y axis."""
    rows = -(-n // columns)
    fig, axes = plt.subplots(rows, columns, figsize=(3.6 * columns + 1, 3.4 * rows + 0.6), squeeze=False)
    return fig, list(axes.ravel())[:n]


def fabric_drum_ensembles(t: Tables):
    """Each observable of the fabric in a drum per engine variant and fiber model: every member's time
    average (small points, with its own statistical error) and the ensemble's mean with its 95 %
    confidence interval (large marker and bar; :func:`fiberdem.benchmarks.fabric_drum.ensembles`).
    What to look at: the bars of the engines overlapping at each model; the members' spread matching
    their own error bars (then the errors are honest)."""
    ok = t.ok("fabric-drum")
    fig, axes = _own_axes(len(OBSERVABLES), 3)
    if ok.empty:
        _empty_note(axes[0], "results")
        return fig
    ens = ensembles(ok)
    variants = _variants(ok)
    models = list(dict.fromkeys(ok["model"]))
    labelled = set()
    for ax, q in zip(axes, OBSERVABLES):
        for k, (variant, engine, integ) in enumerate(variants):
            st = style(variant, engine)
            for j, model in enumerate(models):
                x0 = j + (k - (len(variants) - 1) / 2) * 0.8 / max(len(variants), 1)
                m = ok[(ok["variant"] == variant) & (ok["model"] == model) & (ok["quantity"] == q)]
                if m.empty:
                    continue
                ax.errorbar(np.full(len(m), x0 - 0.03), m["measured"], yerr=m["statistical_error"], fmt="none",
                            ecolor=st.get("color"), alpha=0.35, lw=0.7)
                ax.plot(np.full(len(m), x0 - 0.03), m["measured"], ls="none", ms=2.5, alpha=0.5,
                        **{**st, "marker": "o"})
                e = ens[(ens["variant"] == variant) & (ens["model"] == model) & (ens["quantity"] == q)]
                if len(e) and np.isfinite(e["low"].iloc[0]):
                    mean = float(e["mean"].iloc[0])
                    ax.errorbar([x0 + 0.03], [mean], yerr=[[mean - float(e["low"].iloc[0])],
                                [float(e["high"].iloc[0]) - mean]], fmt="none", ecolor=st.get("color"), lw=1.4,
                                capsize=2)
                    ax.plot([x0 + 0.03], [mean], ls="none", ms=5,
                            label=_label(variant, engine, integ) if variant not in labelled else None, **st)
                    labelled.add(variant)
        ax.set_xticks(range(len(models)))
        ax.set_xticklabels(models)
        ax.set_title(q, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=6)
    fig.suptitle("Fabric in a drum: members' time averages (small) and the ensembles' means with 95 % intervals",
                 fontsize=9)
    _failed_note(fig, t["fabric-drum"])
    fig.tight_layout()
    return fig


#: the regimes of the transverse motion in a rotating drum by the Froude number (Mellmann, Powder
#: Technol. 118, 251 (2001), Table 1): rolling 1e-4 to 1e-2, cascading 1e-3 to 1e-1, cataracting 0.1
#: to 1, centrifuging from 1 (the ranges overlap: the filling degree and the wall friction move them)
MELLMANN_REGIMES = (("rolling", 1e-4, 1e-2), ("cascading", 1e-3, 1e-1), ("cataracting", 0.1, 1.0),
                    ("centrifuging", 1.0, 10.0))


def fabric_drum_regimes(t: Tables):
    """The bed's angle and the fraction of spheres above the drum's axis against the Froude number, per
    fiber model (native), over Mellmann's (2001) ranges of the regimes (shaded). What to look at: the
    fraction above the axis staying near zero through rolling and cascading, rising through
    cataracting and reaching about one half (a ring on the wall) only from Fr = 1."""
    ok = t.ok("fabric-drum-regime")
    fig, axes = _own_axes(2, 2)
    if ok.empty:
        _empty_note(axes[0], "results")
        return fig
    for ax, q, label in zip(axes, ("above_axis", "bed_angle"), ("fraction of spheres above the axis",
                                                                  "bed angle (rad)")):
        left = min(1e-2, float(ok["froude"].min()) / 1.5)
        right = max(3.0, float(ok["froude"].max()) * 1.5)
        for k, (name, lo, hi) in enumerate(MELLMANN_REGIMES):
            lo, hi = max(lo, left), min(hi, right)
            if lo >= hi:
                continue
            ax.axvspan(lo, hi, color=f"C{k}", alpha=0.08, lw=0)
            ax.text(np.sqrt(lo * hi), 0.98 - 0.05 * (k % 2), name, transform=ax.get_xaxis_transform(), ha="center",
                    va="top", fontsize=6, color=f"C{k}")
        for (variant, engine, integ) in _variants(ok):
            for model, marker in zip(("rigid", "flexible", "bending"), ("s", "o", "^")):
                m = ok[(ok["variant"] == variant) & (ok["model"] == model) & (ok["quantity"] == q)]
                if m.empty:
                    continue
                m = m.sort_values("froude")
                ax.errorbar(m["froude"], m["measured"], yerr=1.96 * m["statistical_error"], marker=marker, ms=4,
                            lw=0.9, capsize=2, label=f"{model} ({_label(variant, engine, integ)})",
                            color=style(variant, engine).get("color"))
        ax.set_xscale("log")
        ax.set_xlim(left, right)
        ax.set_xlabel(r"Froude number $Fr = \omega^2 R / g$")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=6)
    fig.suptitle("Fabric in a drum: the regime against the Froude number (bars: 95 % of each run's time average;"
                 "\nshaded: Mellmann 2001's ranges)", fontsize=9)
    fig.tight_layout()
    return fig


def statistics_along(t: Tables, sweep: str):
    """A sweep of a benchmark judged by statistics: each observable's ensemble mean (over the seeds)
    with its 95 % interval along the sweep's axis, one line per engine variant and fiber model
    (:func:`fiberdem.benchmarks.fabric_drum.ensembles`). What to look at: the lines converging (the
    intervals overlapping) as the axis refines."""
    sw = load(sweep)
    ok = t.ok(sweep)
    fig, axes = _own_axes(len(OBSERVABLES), 3)
    x = sweep_axis(sw)
    if ok.empty or x is None:
        _empty_note(axes[0], "results" if x is not None else "numeric sweep axis")
        return fig
    keys = [x] + (["model"] if ok["model"].nunique() > 1 else [])
    rows = []
    for value, g in ok.groupby(x, sort=True):
        e = ensembles(g)
        e[x] = value
        rows.append(e)
    ens = pd.concat(rows, ignore_index=True)
    for ax, q in zip(axes, OBSERVABLES):
        e = ens[ens["quantity"] == q]
        for (variant, engine, integ) in _variants(ok):
            for k, (model, m) in enumerate(e[e["variant"] == variant].groupby(keys[1:] or (lambda _: ""))):
                m = m.sort_values(x)
                st = style(variant, engine)
                label = _label(variant, engine, integ) + (f", {model}" if len(keys) > 1 else "")
                yerr = np.vstack([m["mean"] - m["low"], m["high"] - m["mean"]])
                ax.errorbar(m[x], m["mean"], yerr=np.where(np.isfinite(yerr), yerr, 0.0), capsize=2, lw=0.9,
                            ls=("-", "--", ":")[k % 3], label=label if q == OBSERVABLES[0] else None, **st)
        if (ok[x] > 0).all() and ok[x].max() / max(ok[x].min(), 1e-300) >= 8:
            ax.set_xscale("log")
        ax.set_xlabel(x)
        ax.set_title(q, fontsize=9)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=6)
    fig.suptitle(f"{sw.title}\nensemble means over the seeds with 95 % intervals", fontsize=9)
    _failed_note(fig, t[sweep])
    fig.tight_layout()
    return fig


# --- generic: error along the sweep's axis ---------------------------------------------------------


def sweep_axis(sw) -> str | None:
    """The axis a sweep's generic figure is drawn along: ``[figure] x``, else the numeric grid axis
    with the most values (None: no numeric axis)."""
    if sw.figure.get("x"):
        return sw.figure["x"]
    best, n_best = None, 1
    for key, spec in sw.grid.items():
        vals = expand_axis(key, spec)
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals) and len(vals) > n_best:
            best, n_best = key, len(vals)
    return best


def sweep_error(t: Tables, sweep: str):
    """|relative error| of every quantity along the sweep's axis, worst over the other axes."""
    sw = load(sweep)
    df, ok = t[sweep], t.ok(sweep)
    x = sweep_axis(sw)
    quantities = list(dict.fromkeys(ok["quantity"])) if not ok.empty else []
    fig, axes = _panels(len(quantities))
    if not quantities or x is None:
        _empty_note(axes[0], "results" if x is not None else "numeric sweep axis")
    col = param_column(x) if x is not None else None
    for ax, q in zip(axes, quantities):
        s = ok[ok["quantity"] == q]
        for variant, engine, integ in _variants(s):
            v = s[s["variant"] == variant]
            st = style(variant, engine)
            for what, ls, lab in (("rel_error", "-", ""), ("rel_error_discrete", ":", None)):
                worst = v.assign(e=v[what].abs()).groupby(col)["e"].max().sort_index()
                worst = worst[worst > 0]
                if worst.empty:
                    continue
                ax.plot(worst.index, worst.to_numpy(), ls=ls, ms=4, lw=0.9,
                        label=_label(variant, engine, integ) if lab is not None else None, **st)
        ax.set_yscale("log")
        if not s.empty and (s[col] > 0).all() and s[col].max() / max(s[col].min(), 1e-300) >= 20:
            ax.set_xscale("log")
        ax.set_xlabel(x)
        ax.set_title(q, fontsize=9)
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("|relative error| (worst over the other axes)")
    if quantities:
        axes[0].legend(fontsize=7)
    fig.suptitle(f"{sw.title}\nsolid: against the benchmark's reference; dotted: against the exact discrete model",
                 fontsize=9)
    _failed_note(fig, df)
    fig.tight_layout()
    return fig


#: the paper's figures: name -> (benchmark whose sweep table it reads, function)
PAPER_FIGURES = {
    "fig07-velocity": ("rigid-impact", fig07_velocity),
    "fig08-angular-velocity": ("rigid-impact", fig08_angular_velocity),
    "fig10-string-frequency": ("taut-string", fig10_string_frequency),
    "fig12-hanging-period": ("hanging-chain", fig12_hanging_period),
    "string-error-vs-amplitude": ("taut-string", string_error_vs_amplitude),
    "incline-acceleration": ("incline", incline_acceleration),
    "sliding-impact-tangential": ("sliding-impact", sliding_impact_tangential),
    "oblique-impact-rebound": ("oblique-impact", oblique_impact_rebound),
    "drum-rolling-period": ("drum-single", drum_rolling_period),
    "fabric-drum-ensembles": ("fabric-drum", fabric_drum_ensembles),
    "fabric-drum-regimes": ("fabric-drum", fabric_drum_regimes),
    "drum-carry-threshold": ("drum-single", drum_carry_threshold),
    "bending-stiff-string": ("stiff-string", bending_stiff_string),
    "bending-cantilever-modes": ("cantilever-modes", bending_cantilever_modes),
    "bending-cantilever-static": ("cantilever-static", bending_cantilever_static),
    "cantilever-elastica": ("cantilever-static", cantilever_elastica),
}
#: figures over every benchmark
SUMMARY_FIGURES = {"cross-engine-agreement": cross_engine_agreement}


def figure_names() -> list[str]:
    """Every figure the study draws: the paper's figures of the benchmarks that have a sweep, the
    summary figures, and ``error-<sweep>`` for every sweep."""

    have = set(_study_benchmarks())
    # a benchmark judged by statistics has no reference per case: its sweeps draw their ensembles along
    # the axis instead of an error
    return [*[n for n, (b, _) in PAPER_FIGURES.items() if b in have], *SUMMARY_FIGURES,
            *[f"{'statistics' if get_benchmark(load(s).benchmark).statistical else 'error'}-{s}"
              for s in sweep_names()]]


def _drawer(name: str):
    if name in PAPER_FIGURES:
        return PAPER_FIGURES[name][1]
    if name in SUMMARY_FIGURES:
        return SUMMARY_FIGURES[name]
    if name.startswith("error-") and name[len("error-"):] in sweep_names():
        return lambda t: sweep_error(t, name[len("error-"):])
    if name.startswith("statistics-") and name[len("statistics-"):] in sweep_names():
        return lambda t: statistics_along(t, name[len("statistics-"):])
    raise UnknownNameError("figure", name, figure_names())


def draw(name: str, quick: bool = False, tables: Tables | None = None):
    """Draw figure ``name`` from the tables and save it (atomically) to :func:`fiberdem.paths.figure`."""
    import os

    fig = _drawer(name)(tables or Tables(quick))
    out = paths.figure(name, quick)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.stem}.tmp.png")
    fig.savefig(tmp, dpi=110, metadata={"Software": None})
    plt.close(fig)
    os.replace(tmp, out)
    return out

