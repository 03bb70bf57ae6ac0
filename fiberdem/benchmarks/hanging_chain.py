"""``hanging-chain``: a CFF string hanging under gravity, fixed at the top, against Bessel modes
(Sec. 3.2, Eq. 19-21).

Scene. N equal spheres of mass rho a on a vertical line below the fixed top sphere at (0, 0), spacing
a; gravity g along -y. The bond above sphere j carries the weight of the spheres below it,
T_j = (N-1-j) m g, and its rest length is compensated for that static stretch
(:func:`fiberdem.physics.bond_for_tension`), so the chain hangs at exactly spacing a (NOTES.md: an
uncompensated chain has a floor of about +25/kappa %, kappa = EA/(rho g L)).

Length L of the reference (``length_convention``):
- ``edge`` (default): L = (N - 1/2) a, from the top centre to the bottom edge of the last sphere of
  diameter a; the discrete-vs-continuous error is then second order (-0.06 % for mode 4 at N = 49).
- ``span``: L = (N - 1) a, the centre span (the paper's reading); the error is first order, about
  +25/N % in every mode.
The parameter ``length`` is L; the spacing follows from it.

Start: at rest, displaced horizontally by A J0(k_n sqrt(x/L)) (Eq. 20, x measured up from the free
end, A = amplitude L at the bottom; NOTES.md: keep A near 1e-3 L, at 1e-2 L mode 4 is off by -1.2 %).
The J0 shape also excites other discrete modes; the observable is the projection of the horizontal
displacements on the exact discrete mode shape, whose period comes from its zero crossings (zero
crossings of one particle are biased by up to 0.9 %).

References: Eq. 21, T_n = 4 pi / k_n sqrt(L/g) (:func:`fiberdem.analytic.hanging_string_period`);
the exact solution of the discrete model at the case's own amplitude and axial stiffness
(``reference_discrete``: :meth:`HangingChain.reference_exact`, by :mod:`fiberdem.references`); its
linear limit, the discrete chain's exact eigenperiod (``reference_linear``:
:func:`fiberdem.analytic.hanging_chain_periods`). The error budget (:meth:`HangingChain.error_budget`)
splits the error into time step, discretisation (the eigenproblem against Eq. 21) and amplitude.
"""

from __future__ import annotations

import numpy as np

from .. import analytic, physics
from ..errors import FiberdemError, ParameterError
from ..scene import Scene
from . import Benchmark, Param, _budget, _claims as C, steps_for
from ._signal import period_from_zero_crossings


def spacing(p) -> float:
    n = p["n_particles"]
    return p["length"] / ((n - 0.5) if p["length_convention"] == "edge" else (n - 1))


class HangingChain(Benchmark):
    name = "hanging-chain"
    title = "String hanging under gravity vs Bessel modes (Eq. 21)"
    order = 3  # the paper's order (Sec. 3.1, 3.2)
    #: Sec. 3.2, Fig. 12: "within 5%", in %
    bench_case = {"n_particles": 49}
    CLAIM_MAX_ERROR = 5.0
    params = (
        Param("n_particles", 25, "", "spheres including the fixed top one (paper: 13..97)", int, low=3,
              high=2000),
        Param("length", 1.0, "m", "string length L of the reference (see length_convention)",
              low=1e-4, high=1e4),
        Param("linear_density", 0.1, "kg/m", "mass per length rho", low=1e-9, high=1e6),
        Param("axial_stiffness", 500.0, "N", "axial rigidity EA (unstretched)", low=1e-9, high=1e12),
        Param("gravity", 9.81, "m/s^2", "gravitational acceleration g", low=1e-2, high=1e3),
        Param("amplitude", 1e-3, "L", "bottom displacement of the J0 start, as a fraction of L",
              low=0.0, high=0.05, low_open=True),
        Param("mode", 1, "", "mode number n (1..4 in the paper)", int, low=1, high=8),
        Param("length_convention", "edge", "", "which L the reference uses: edge = (N-1/2) a, "
              "span = (N-1) a", str, choices=("edge", "span")),
        Param("cycles", 10.0, "", "run length in periods of the mode", low=2.0, high=1e4),
    )

    def check(self, p):
        n = p["n_particles"]
        if p["mode"] > min(n - 1, 8):
            raise ParameterError("mode", p["mode"], f"1 <= mode <= {min(n - 1, 8)} for n_particles = {n}")
        weight = p["linear_density"] * p["gravity"] * p["length"]
        if p["axial_stiffness"] <= 2 * weight:
            raise ParameterError("axial_stiffness", p["axial_stiffness"],
                                 f"axial_stiffness > 2 rho g L = {2 * weight:.4g} N (the string's weight "
                                 "would stretch it by more than half)")

    def build(self, p):
        n = p["n_particles"]
        a = spacing(p)
        m = p["linear_density"] * a
        g = p["gravity"]
        tension = (n - 1 - np.arange(n - 1)) * m * g  # bond j -> j+1 holds spheres j+1 .. n-1
        k, rest = physics.bond_for_tension(p["axial_stiffness"], a, tension)
        height = p["length"] - a * np.arange(n)  # above the free end of the reference string
        shape = analytic.hanging_string_shape(np.maximum(height, 0.0), p["length"], p["mode"])
        pos = np.stack([p["amplitude"] * p["length"] * shape, -a * np.arange(n)], axis=1)
        pos[0, 0] = 0.0
        fixed = np.zeros(n, bool)
        fixed[0] = True
        scene = Scene(gravity=np.array([0.0, -g]))
        scene.add_flexible_fiber(pos, radius=a / 2, mass=m, stiffness=k, rest_length=rest, fixed=fixed)
        return scene

    def plan(self, scene, p):
        dt = scene.resolve_dt(dt=p["dt"], dt_fraction=p["dt_fraction"])
        period = self.reference_linear(p)["period"]
        steps = steps_for(p["cycles"] * period, dt)
        return {"dt": dt, "steps": steps, "record_every": max(1, int(period / (80 * dt)))}

    def measure(self, result, scene, p):
        _, shapes = analytic.hanging_chain_modes(p["n_particles"], spacing(p), p["gravity"], p["mode"])
        q = result.x[:, :, 0] @ shapes[p["mode"] - 1]
        return {"period": period_from_zero_crossings(result.t, q)}

    def reference_paper(self, p):
        """Eq. 21, the continuous string's period of the mode."""
        return {"period": float(analytic.hanging_string_period(p["length"], p["gravity"], p["mode"]))}

    def reference_linear(self, p):
        """The discrete chain's exact eigenperiod: the discrete model in the limit A -> 0."""
        disc = analytic.hanging_chain_periods(p["n_particles"], spacing(p), p["gravity"], p["mode"])[-1]
        return {"period": float(disc)}

    def reference_exact(self, p):
        """The discrete model's exact period at the case's amplitude and axial stiffness: the same
        spheres, bonds, gravity and J0 start integrated by :func:`fiberdem.references.chain_signal`
        (DOP853, rtol 1e-12), projected on the same discrete mode shape at the engine's record times,
        its period by the same zero-crossing fit as :meth:`measure`. Returns
        ``({"period": s}, cpu_s, period_s)``, the last from the exact signal's own zero crossings
        over the same run (no sampling)."""
        scene = self.build(p)
        try:
            plan = self.plan(scene, p)
        except FiberdemError:  # no run (e.g. an unstable dt): the exact period itself, unsampled
            plan = None
        _, shapes = analytic.hanging_chain_modes(p["n_particles"], spacing(p), p["gravity"], p["mode"])
        read, exact, cpu = _budget.exact_periods(scene, plan, shapes[p["mode"] - 1], axis=0,
                                                 period=self.reference_linear(p)["period"], cycles=p["cycles"],
                                                 amplitude=p["amplitude"] * p["length"])
        return {"period": read}, cpu, exact

    def check_reference(self, scene, p, given=None, allow_large=None):
        """The exact solve's cost (:func:`fiberdem.benchmarks._budget.check_chain_solve`), before the run."""
        _budget.check_chain_solve(scene, self.reference_linear(p)["period"], p["cycles"], given, allow_large)

    def references(self, p):
        """``(Eq. 21, the exact discrete model at the case's amplitude)``."""
        return self.reference_paper(p), self.reference_exact(p)[0]

    def error_budget(self, measured, p):
        """The period error split into its sources (:mod:`fiberdem.benchmarks._budget`), each relative
        to Eq. 21's period P0: ``time_step`` (P - P_exact)/P0; ``discretisation`` the discrete
        eigenperiod against Eq. 21, P_lin/P0 - 1 (the limit Eq. 21 describes: small amplitude);
        ``model`` P_exact/P_lin - 1, the finite amplitude (and the other discrete modes the J0 start
        excites) that Eq. 21 leaves out; ``measurement`` the exact solution read at the record times
        against its own zero crossings; ``interaction`` = discretisation x model. P_exact in
        ``time_step`` is read at the record times (``reference_discrete``), in ``model`` from the
        exact crossings."""
        paper = self.reference_paper(p)["period"]
        exact_ref, _, exact = self.reference_exact(p)
        lin = self.reference_linear(p)["period"]
        P, read = measured["period"], exact_ref["period"]
        return _budget.budget({"period": (P - paper) / paper}, {"period": (P - read) / paper},
                              {"period": lin / paper - 1.0}, {"period": exact / lin - 1.0},
                              {"period": (read - exact) / paper})

    def claims(self, df):
        """The paper's claims checked on this benchmark's sweep table ``df`` (one row per claim and
        variant; :mod:`fiberdem.benchmarks._claims`).

        Sec. 3.2 (Fig. 12): "All errors are monotonically decreased [...] the error of the 2nd mode is
        smaller than that of the 1st mode, however, the errors are all within 5% for a sufficient
        number of particles." Read as |error| < 5 % for every mode at the largest N of the sweep;
        |error of mode 2| < |error of mode 1| at every N; |error| strictly decreasing in N for each
        mode.
        """
        import pandas as pd

        rows = []
        for variant, cond, g in C.groups(df, ("length_convention",)):
            ok = g[g["status"] == "ok"].copy()
            condition = f"L = {'(N-1) a (paper)' if cond['length_convention'] == 'span' else '(N-1/2) a'}"
            if ok.empty:
                rows.append(C.row(self.name, df, variant, condition, "within 5 %", "no results", None))
                continue
            ok["err"] = 100 * ok["rel_error"].abs()
            nmax = ok["n_particles"].max()
            at_max = ok[ok["n_particles"] == nmax]
            # the smallest N from which on every mode stays within 5 %
            per_n = ok.groupby("n_particles")["err"].max().sort_index()
            within = per_n < self.CLAIM_MAX_ERROR
            suff = next((n for n in per_n.index if within.loc[n:].all()), None)
            rows.append(C.row(self.name, df, variant, condition,
                             f"every mode within {self.CLAIM_MAX_ERROR:g} % for sufficient N (read: at N = {nmax})",
                             f"max |error| {at_max['err'].max():.3f} % at N = {nmax}; "
                             + (f"within 5 % from N = {suff}" if suff is not None else "never within 5 %"),
                             bool(at_max["err"].max() < self.CLAIM_MAX_ERROR)))
            m1 = ok[ok["mode"] == 1].set_index("n_particles")["err"]
            m2 = ok[ok["mode"] == 2].set_index("n_particles")["err"]
            common = m1.index.intersection(m2.index)
            better = (m2.loc[common] < m1.loc[common])
            rows.append(C.row(self.name, df, variant, condition, "mode 2 has a smaller error than mode 1",
                             f"at {int(better.sum())}/{len(common)} N"
                             + (f" (mode 1 / mode 2 at N = {common.max()}: {m1.loc[common.max()]:.3f} / "
                                f"{m2.loc[common.max()]:.3f} %)" if len(common) else ""),
                             None if not len(common) else bool(better.all())))
            verdicts, bad = [], []
            for mode, a in ok.groupby("mode"):
                m = C.monotone_decreasing(a["n_particles"], a["err"])
                verdicts.append(m)
                if m is False:
                    bad.append(str(mode))
            known = [v for v in verdicts if v is not None]
            rows.append(C.row(self.name, df, variant, condition, "|error| decreases monotonically with N",
                             f"monotone in {sum(known)}/{len(known)} modes"
                             + (f" (not in mode {', '.join(bad)})" if bad else ""),
                             None if not known else all(known)))
        return pd.DataFrame(rows, columns=C.COLUMNS)

