"""``taut-string``: a CFF string fixed at both ends against the Duffing equation (Sec. 3.2, Eq. 16-18).

Scene. N spheres on the x axis from 0 to L, spacing a = L/(N-1); the two end spheres fixed, the N-2
free ones of mass rho a each (NOTES.md: giving the fixed ends mass biases the period by +1..4 %);
N-1 bonds of k = (EA + T0)/a and rest length a EA/(EA + T0) (:func:`fiberdem.physics.bond_for_tension`:
EA referred to the unstretched length, so the Duffing coefficient is EA/(4 T0) exactly); no dashpots
(NOTES.md: dashpots with e = 0.1 shift the frequency by -1.6 % at A = 0.1 L). No gravity, no contacts.

Start: at rest on y = A sin(m pi x / L), the spheres placed at equal chord lengths along the curve
(equal-length segments: equal tension, no longitudinal wave launched by the start).

Observable: the modal coordinate q(t) = sum_j y_j(t) sin(m pi j / (N-1)); its period over many
cycles from the zero crossings (:func:`~fiberdem.benchmarks._signal.period_from_zero_crossings`).

References: the paper's Duffing equation (Eq. 17) in closed form
(:func:`fiberdem.analytic.taut_string_period`); the exact solution of the discrete model at the
case's own amplitude (``reference_discrete``: :meth:`TautString.reference_exact`, by
:mod:`fiberdem.references`); its linear limit, the beaded string's exact period
(``reference_linear``: :func:`fiberdem.analytic.beaded_string_period`). The error budget
(:meth:`TautString.error_budget`) splits the error into time step, dispersion and the Duffing
reduction.

Defaults: L = 1 m, rho = 0.01 kg/m, T0 = 10 N, EA = 200 N (EA/T0 = 20: A = 0.1 L raises the
frequency by 17 %), N = 25, A = 0.01 L, mode 1.
"""

from __future__ import annotations

import numpy as np

from .. import analytic, physics
from ..errors import FiberdemError, ParameterError
from ..scene import Scene
from . import Benchmark, Param, _budget, _claims as C, steps_for
from ._signal import period_from_zero_crossings


def equal_chord_sine(n: int, length: float, amplitude: float, mode: int, tol: float = 1e-13):
    """(n, 2) points on y = amplitude sin(mode pi x / length) from (0, 0) to (length, 0) whose n-1
    chords are all equal (to ``tol`` relative), by repeated chord-length reparametrisation."""
    x = np.linspace(0.0, length, n)
    k = mode * np.pi / length
    for _ in range(500):
        y = amplitude * np.sin(k * x)
        c = np.hypot(np.diff(x), np.diff(y))
        if np.ptp(c) <= tol * c.mean():
            break
        cum = np.concatenate([[0.0], np.cumsum(c)])
        # move each interior point to the chord-arc position it should have
        target = np.linspace(0.0, cum[-1], n)
        x = np.interp(target, cum, x)
        x[0], x[-1] = 0.0, length
    y = amplitude * np.sin(k * x)
    y[[0, -1]] = 0.0
    return np.stack([x, y], axis=1)


class TautString(Benchmark):
    name = "taut-string"
    title = "String fixed at both ends vs the Duffing equation (Eq. 17)"
    order = 2  # the paper's order (Sec. 3.1, 3.2)
    #: Sec. 3.2, Fig. 10: "less than 2%", in %
    bench_sizes = (13, 49, 193, 1000, 10_000, 100_000)
    CLAIM_MAX_ERROR = 2.0
    params = (
        Param("n_particles", 25, "", "spheres including both fixed ends (paper: 13..49)", int, low=3,
              high=100_000),
        Param("length", 1.0, "m", "string length L", low=1e-4, high=1e4),
        Param("linear_density", 0.01, "kg/m", "mass per length rho", low=1e-9, high=1e6),
        Param("tension", 10.0, "N", "prestress T0", low=1e-9, high=1e9),
        Param("axial_stiffness", 200.0, "N", "axial rigidity EA (unstretched)", low=1e-9, high=1e12),
        Param("amplitude", 0.01, "L", "initial amplitude A as a fraction of L (paper: 0.001..0.1)",
              low=0.0, high=0.5, low_open=True),
        Param("mode", 1, "", "mode number m of the sinusoidal start", int, low=1, high=100_000),
        Param("cycles", 20.0, "", "run length in periods of the Duffing reference", low=2.0, high=1e4),
    )

    def check(self, p):
        if p["mode"] > p["n_particles"] - 2:
            raise ParameterError("mode", p["mode"], f"1 <= mode <= n_particles - 2 = {p['n_particles'] - 2}")
        if p["amplitude"] * p["mode"] > 0.5:
            raise ParameterError("amplitude", p["amplitude"],
                                 f"amplitude <= 0.5/mode = {0.5 / p['mode']:.3g} (fraction of L): a larger "
                                 "slope folds the string beyond the Kirchhoff model")

    def build(self, p):
        n, L = p["n_particles"], p["length"]
        a = L / (n - 1)
        k, rest = physics.bond_for_tension(p["axial_stiffness"], a, p["tension"])
        pos = equal_chord_sine(n, L, p["amplitude"] * L, p["mode"])
        fixed = np.zeros(n, bool)
        fixed[[0, -1]] = True
        scene = Scene()
        scene.add_flexible_fiber(pos, radius=a / 2, mass=p["linear_density"] * a, stiffness=k,
                                 rest_length=rest, fixed=fixed)
        return scene

    def plan(self, scene, p):
        dt = scene.resolve_dt(dt=p["dt"], dt_fraction=p["dt_fraction"])
        period = self.reference_paper(p)["period"]
        steps = steps_for(p["cycles"] * period, dt)
        return {"dt": dt, "steps": steps, "record_every": max(1, int(period / (80 * dt)))}

    def measure(self, result, scene, p):
        n = p["n_particles"]
        phi = np.sin(p["mode"] * np.pi * np.arange(n) / (n - 1))
        q = result.x[:, :, 1] @ phi
        return {"period": period_from_zero_crossings(result.t, q)}

    def reference_paper(self, p):
        """Eq. 17 (Duffing) in closed form at the case's amplitude."""
        L, rho, T0 = p["length"], p["linear_density"], p["tension"]
        ref = analytic.taut_string_period(L, rho, T0, p["axial_stiffness"], p["amplitude"] * L, p["mode"])
        return {"period": float(ref)}

    def reference_linear(self, p):
        """The beaded string's exact linear period: the discrete model in the limit A -> 0."""
        disc = analytic.beaded_string_period(p["n_particles"], p["length"], p["linear_density"], p["tension"],
                                             p["mode"])
        return {"period": float(disc)}

    def reference_exact(self, p):
        """The discrete model's exact period at the case's amplitude: the same N spheres and bonds
        from the same start integrated by :func:`fiberdem.references.chain_signal` (DOP853,
        rtol 1e-12), the modal coordinate read at the engine's record times and its period taken
        by the same zero-crossing fit as :meth:`measure`. Returns ``({"period": s}, cpu_s,
        period_s)``, the last from the exact signal's own zero crossings over the same run (no
        sampling)."""
        scene = self.build(p)
        try:
            plan = self.plan(scene, p)
        except FiberdemError:  # no run (e.g. an unstable dt): the exact period itself, unsampled
            plan = None
        n = p["n_particles"]
        phi = np.sin(p["mode"] * np.pi * np.arange(n) / (n - 1))
        read, exact, cpu = _budget.exact_periods(scene, plan, phi, axis=1, period=self.reference_paper(p)["period"],
                                                 cycles=p["cycles"], amplitude=p["amplitude"] * p["length"])
        return {"period": read}, cpu, exact

    def references(self, p):
        """``(Eq. 17, the exact discrete model at the case's amplitude)``."""
        return self.reference_paper(p), self.reference_exact(p)[0]

    def error_budget(self, measured, p):
        """The period error split into its sources (:mod:`fiberdem.benchmarks._budget`), each relative
        to the Duffing period P0 of Eq. 17: ``time_step`` (P - P_exact)/P0; ``discretisation`` the
        beaded string's dispersion P_lin/P_lin,cont - 1 (both linear, exact closed forms);
        ``model`` (P_exact/P_lin) / (P0/P_lin,cont) - 1, the discrete model's amplitude dependence
        against the Duffing reduction's; ``measurement`` the exact solution read at the record times
        against its own zero crossings; ``interaction`` = discretisation x model. P_exact in
        ``time_step`` is read at the record times (``reference_discrete``), in ``model`` from the
        exact crossings."""
        paper = self.reference_paper(p)["period"]
        exact_ref, _, exact = self.reference_exact(p)
        lin = self.reference_linear(p)["period"]
        cont = float(analytic.taut_string_period(p["length"], p["linear_density"], p["tension"], 0.0, 0.0,
                                                 p["mode"]))
        P, read = measured["period"], exact_ref["period"]
        return _budget.budget({"period": (P - paper) / paper}, {"period": (P - read) / paper},
                              {"period": lin / cont - 1.0}, {"period": (exact / lin) / (paper / cont) - 1.0},
                              {"period": (read - exact) / paper})

    def claims(self, df):
        """The paper's claims checked on this benchmark's sweep table ``df`` (one row per claim and
        variant; :mod:`fiberdem.benchmarks._claims`).

        Sec. 3.2 (Fig. 10): "As the number of particles is increased, the errors are monotonically
        decreased and remain less than 2% over two orders of magnitude difference in initial
        amplitude." Read as |frequency error| < 2 % at every N and A, and |error| strictly decreasing
        in N at each A.
        """
        import pandas as pd

        rows = []
        for variant, _, g in C.groups(df):
            ok = g[g["status"] == "ok"].copy()
            if ok.empty:
                rows.append(C.row(self.name, df, variant, "", "error < 2 %", "no results", None))
                continue
            ok["err"] = 100 * (ok["reference"] / ok["measured"] - 1.0).abs()  # frequency error
            k = ok["err"].idxmax()
            rows.append(C.row(self.name, df, variant, f"N {ok['n_particles'].min()}..{ok['n_particles'].max()}, "
                             f"A {ok['amplitude'].min():g}..{ok['amplitude'].max():g} L",
                             f"frequency error < {self.CLAIM_MAX_ERROR:g} % for every N and A",
                             f"max |error| {ok.loc[k, 'err']:.3f} % at N = {ok.loc[k, 'n_particles']}, "
                             f"A = {ok.loc[k, 'amplitude']:g} L", bool(ok["err"].max() < self.CLAIM_MAX_ERROR)))
            verdicts, bad = [], []
            for amp, a in ok.groupby("amplitude"):
                m = C.monotone_decreasing(a["n_particles"], a["err"])
                verdicts.append(m)
                if m is False:
                    bad.append(f"{amp:g}")
            known = [v for v in verdicts if v is not None]
            rows.append(C.row(self.name, df, variant, "each amplitude",
                             "|frequency error| decreases monotonically with N",
                             f"monotone at {sum(known)}/{len(known)} amplitudes"
                             + (f" (not at A = {', '.join(bad)} L)" if bad else ""),
                             None if not known else all(known)))
        return pd.DataFrame(rows, columns=C.COLUMNS)

