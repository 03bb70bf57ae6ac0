"""``rigid-impact``: a rigid fiber hitting a fixed frictionless plate (Sec. 3.1, Eq. 14-15, Table 1).

Scene. A rigid fiber of N touching spheres of diameter d and mass m_p (Table 1: N = 5, d = 0.0106 m,
m_p = 0.0886 kg), its axis at angle beta from the y axis, the lower end on the -x side; the span
L = (N-1) d is used consistently (NOTES.md: Table 1's 0.0425 m is not 4 d). Member inertia
2/5 m r^2 (solid spheres, as the paper's 1/10 m d^2; ``member=disk`` for 1/2 m r^2), so the fiber's
inertia is Eq. 11 corrected (10.5 m_p d^2 for Table 1). The plate is the line y = 0; no gravity; the
lower sphere starts a definite gap of half the allowed overlap above it (so that no engine's
rounding decides whether the first step is already in contact: a linear dashpot's force jumps to
v_n |V-| at the onset), with the CM y-velocity V- (Table 1: -2.0 m/s) and no rotation.

Contact law (Eq. 2, 6, 7): k_n from Eq. 7 with the particle mass and the allowed overlap
``max_overlap`` x r (paper: 1 %); damping from Eq. 6 with the ``damping_mass``: ``particle`` (the
paper's reading: the bar's restitution comes out 0.954 for 0.9 at beta = 0) or ``effective``,
1/(1/M + h^2/I) at the lever arm h = (L/2) sin beta, which makes the restitution exact. The end of a
contact is ``tensile``: ``tail`` (Eq. 2 as written) or ``cutoff``. Frictionless (k_s = 0).

Observable: the CM y-velocity V+ and angular velocity omega+ at the end of the *first* contact (for
beta > 38 deg the far end touches later), read from the recorded member states: the contact has
ended at the first record after it began at which no sphere overlaps the plate (after that the
fiber flies free until its far end lands, so the values are exact there).

Reference: Eq. 14-15 with the model's own inertia (:func:`fiberdem.analytic.rigid_impact`; also
``reference_linear``, the limit of an instantaneous contact); ``reference_discrete``: the exact
solution of the model itself, the rigid body with the case's contact law integrated through the
contact (:meth:`RigidImpact.reference_exact`, by :mod:`fiberdem.references`), which tells the time
step's error from the overlap floor (:meth:`RigidImpact.error_budget`). Errors:
V+ relative to |V-| (V+ changes sign near 43 deg); omega+ relative to |omega+| of the reference, or
to |V-|/(L/2) where that is zero (beta = 0).
"""

from __future__ import annotations

import math

import numpy as np

from .. import analytic, physics
from ..errors import OutputError, ParameterError
from ..scene import ContactLaw, Scene
from . import Benchmark, Param, _budget, _claims as C, steps_for


def contact_mass(p) -> tuple[float, float, float]:
    """(M, I, h): the fiber's mass (kg), inertia (kg m^2) and the contact lever arm (m)."""
    n, d, mp = p["n_particles"], p["diameter"], p["particle_mass"]
    M = n * mp
    inertia = analytic.rigid_fiber_inertia(n, d, mp, p["member"])
    h = 0.5 * (n - 1) * d * math.sin(math.radians(p["angle_deg"]))
    return M, inertia, h


#: the exact references computed in this process, by the case's parameters (a solve costs about 0.02 s)
_EXACT: dict = {}


class RigidImpact(Benchmark):
    name = "rigid-impact"
    title = "Rigid fiber hitting a plate vs Eq. 14-15 (Table 1)"
    order = 1  # the paper's order (Sec. 3.1, 3.2)
    #: Sec. 3.1: "reaches a maximum of approximately 2%", read as at most this, in %
    bench_case = {"tensile": "cutoff"}
    CLAIM_MAX_ERROR = 2.5
    params = (
        Param("n_particles", 5, "", "spheres in the fiber (Table 1: 5)", int, low=2, high=1000),
        Param("diameter", 0.0106, "m", "sphere diameter d (Table 1)", low=1e-6, high=1.0),
        Param("particle_mass", 0.0886, "kg", "mass of one sphere m_p (Table 1)", low=1e-12, high=1e3),
        Param("restitution", 0.9, "", "coefficient of restitution e (Table 1: 0.9)", low=0.0, high=1.0,
              low_open=True),
        Param("velocity", -2.0, "m/s", "CM y-velocity before impact V-, negative towards the plate "
              "(Table 1: -2.0)", low=-1e3, high=0.0, high_open=True),
        Param("angle_deg", 0.0, "deg", "angle beta between the y axis and the fiber (paper: 0..85)",
              low=0.0, high=90.0, high_open=True),
        Param("max_overlap", 0.01, "r", "allowed overlap as a fraction of the radius (Eq. 7; paper 1 %)",
              low=1e-6, high=0.5),
        Param("damping_mass", "particle", "", "mass in Eq. 6: particle (paper) or effective "
              "(1/(1/M + h^2/I), exact restitution)", str, choices=("particle", "effective")),
        Param("tensile", None, "", "end of contact: tail (Eq. 2 as written) or cutoff (no tensile "
              "force); unset: the engine's own (native, LIGGGHTS: tail; YADE: cutoff)", str,
              choices=("tail", "cutoff"), optional=True),
        Param("member", "sphere", "", "member inertia: sphere (2/5 m r^2, paper) or disk (1/2 m r^2)",
              str, choices=("sphere", "disk")),
        Param("run_time", None, "s", "simulated time; unset: twice the longest possible contact",
              low=0.0, low_open=True, high=1e3, optional=True),
    )

    def contact_law(self, p) -> ContactLaw:
        r = p["diameter"] / 2
        kn = physics.stiffness_for_overlap(p["particle_mass"], p["velocity"], p["max_overlap"] * r,
                                           p["restitution"])
        M, inertia, h = contact_mass(p)
        m = p["particle_mass"] if p["damping_mass"] == "particle" else physics.effective_mass(M, inertia, h)
        cn = physics.damping_coefficient(kn, p["restitution"], m)
        return ContactLaw(stiffness=kn, damping=cn, tensile=p["tensile"] or "tail", sphere_sphere=False)

    def build(self, p):
        n, d = p["n_particles"], p["diameter"]
        beta = math.radians(p["angle_deg"])
        # lower sphere (member 0) a gap of half the allowed overlap above y = 0
        gap = 0.5 * p["max_overlap"] * d / 2
        cy = d / 2 + gap + 0.5 * (n - 1) * d * math.cos(beta)
        scene = Scene(contact=self.contact_law(p))
        scene.add_rigid_fiber((0.0, cy), beta, n, d, p["particle_mass"], velocity=(0.0, p["velocity"]),
                              member=p["member"])
        scene.add_wall((0.0, 0.0), (0.0, 1.0))
        return scene

    def plan(self, scene, p):
        dt = scene.resolve_dt(dt=p["dt"], dt_fraction=p["dt_fraction"])
        if p["run_time"] is None:
            c = scene.contact
            M = contact_mass(p)[0]
            wn = math.sqrt(c.stiffness / M)
            zeta = min(c.damping / (2 * math.sqrt(c.stiffness * M)), 0.999)
            run_time = 2.0 * math.pi / (wn * math.sqrt(1 - zeta**2))
        else:
            run_time = p["run_time"]
        return {"dt": dt, "steps": steps_for(run_time, dt), "record_every": 1}

    def measure(self, result, scene, p):
        fib = scene.rigid_fibers[0]
        idx = fib.members
        m = scene.spheres.mass[idx]
        r = scene.spheres.radius[idx]
        wall = scene.walls[0]
        y = result.x[:, idx, :] @ wall.normal - wall.point @ wall.normal
        touching = (r[None, :] - y > 0).any(axis=1)
        start = np.argmax(touching)
        if not touching[start]:
            raise OutputError("the fiber never touched the plate within run_time")
        after = np.nonzero(~touching[start:])[0]
        if len(after) == 0:
            raise OutputError("the first contact had not ended at the end of the run; increase run_time")
        k = start + after[0]
        # Eq. 14-15 assume one contact point: refuse a first contact that two spheres share (only
        # within about 0.5 deg of 90 deg, when the gap d cos(beta) of the next sphere is within reach
        # of the contact)
        hit = np.nonzero((r[None, :] - y[start:k] > 0).any(axis=0))[0]
        if len(hit) > 1:
            gap = p["diameter"] * math.cos(math.radians(p["angle_deg"]))
            raise ParameterError(
                "angle_deg", p["angle_deg"],
                "an angle at which one sphere at a time touches the plate (Eq. 14-15 assume one contact "
                f"point; here spheres {', '.join(map(str, hit))} touched during the first contact, the gap "
                f"d cos(beta) = {gap:.3g} m of the next sphere being within the contact's reach)",
                f"use a smaller angle_deg, or a smaller max_overlap (now {p['max_overlap']:g}) so that the "
                "contact stays shallower than that gap")
        vcm = (m[:, None] * result.v[k, idx, :]).sum(0) / m.sum()
        rel = result.x[k, idx[-1]] - result.x[k, idx[0]]
        dv = result.v[k, idx[-1]] - result.v[k, idx[0]]
        omega = (rel[0] * dv[1] - rel[1] * dv[0]) / (rel @ rel)
        return {"velocity_after": float(vcm[1]), "angular_velocity_after": float(omega)}

    def reference_paper(self, p):
        """Eq. 14-15 with the model's own mass, inertia and span (instantaneous contact)."""
        M, inertia, _ = contact_mass(p)
        L = (p["n_particles"] - 1) * p["diameter"]
        v, w = analytic.rigid_impact(M, inertia, L, p["angle_deg"], p["restitution"], p["velocity"])
        return {"velocity_after": float(v), "angular_velocity_after": float(w)}

    def reference_linear(self, p):
        """The limit of a contact of vanishing duration: Eq. 14-15 again (the former discrete reference)."""
        return self.reference_paper(p)

    def reference_exact(self, p):
        """The discrete model's exact impact: the rigid body with the case's spring-dashpot contact
        law (k_n, v_n, tensile) on every member sphere, from the same start, integrated by
        :func:`fiberdem.references.rigid_wall_impact` (DOP853, rtol 1e-12, an event at every onset and
        end of a contact force) to the end of the first contact, where :meth:`measure` reads the run.
        Returns ``({velocity_after, angular_velocity_after}, cpu_s)``; cached per parameters."""
        key = tuple(sorted((k, v) for k, v in p.items() if k not in ("dt", "dt_fraction", "integrator", "run_time")))
        if key in _EXACT:
            return _EXACT[key], 0.0
        from .. import references

        scene = self.build(p)
        law = scene.contact
        M, inertia, _ = contact_mass(p)
        n, d = p["n_particles"], p["diameter"]
        offsets = d * (np.arange(n) - 0.5 * (n - 1))
        fib = scene.rigid_fibers[0]
        out = references.rigid_wall_impact(M, inertia, offsets, d / 2, float(fib.center(scene.spheres)[1]),
                                           math.radians(p["angle_deg"]), p["velocity"], law.stiffness,
                                           law.damping, law.tensile)
        ref = {"velocity_after": out["velocity_after"], "angular_velocity_after": out["angular_velocity_after"]}
        _EXACT[key] = ref
        return ref, out["cpu_s"]

    def references(self, p):
        """``(Eq. 14-15, the exact discrete model with its contact law)``."""
        return self.reference_paper(p), self.reference_exact(p)[0]

    def error_budget(self, measured, p):
        """V+ and omega+ errors split into their sources (:mod:`fiberdem.benchmarks._budget`), in the
        scales of :meth:`rel_error` against Eq. 14-15 (|V-|; |omega+| of Eq. 14-15):
        ``time_step`` measured - exact; ``discretisation`` 0 (Eq. 14-15 use the model's own inertia
        and span: nothing of the body is discretised); ``model`` exact - Eq. 14-15, the finite
        contact duration and overlap (the bar turns while it touches) and the restitution the
        contact law really gives; they add up exactly (``interaction`` 0 to rounding)."""
        paper = self.reference_paper(p)
        exact = self.reference_exact(p)[0]
        total = self.rel_error(measured, paper, p)
        # the differences in the scale of the paper's reference: rel_error(x, paper) - rel_error(y, paper)
        step = {q: total[q] - self.rel_error(exact, paper, p)[q] for q in total}
        model = self.rel_error(exact, paper, p)
        return _budget.budget(total, step, {q: 0.0 for q in total}, model)

    def rel_error(self, measured, reference, p):
        return {q: (measured[q] - reference[q]) / self.motion_scale(q, p, reference[q])[0] for q in measured}

    def motion_scale(self, quantity, p, reference):
        """V+ on the impact speed |V-| (V+ changes sign near 43 deg); omega+ on its reference
        |omega+|, or on 2 |V-| / L where that vanishes (beta = 0)."""
        v0 = abs(p["velocity"])
        if quantity == "velocity_after":
            return v0, "of |V-|"
        L = (p["n_particles"] - 1) * p["diameter"]
        if abs(reference) > 1e-9 * v0 / L:
            return abs(reference), "of the reference |omega+|"
        return v0 / (L / 2), "of 2 |V-| / L"

    def claims(self, df):
        """The paper's claims checked on this benchmark's sweep table ``df`` (one row per claim and
        variant; :mod:`fiberdem.benchmarks._claims`).

        Sec. 3.1 (Fig. 7, 8): "The error generally increases with increasing bar angle and reaches a
        maximum of approximately 2%." Read as max |error| <= 2.5 % (approximately: a quarter of 2 %)
        for V+ (relative to |V-|) and for omega+; "increases with the angle" as a positive Spearman
        rank correlation between beta and |error|.
        """
        import pandas as pd

        rows = []
        names = {"velocity_after": "V+", "angular_velocity_after": "omega+"}
        for variant, cond, g in C.groups(df, ("damping_mass",)):
            ok = g[g["status"] == "ok"]
            condition = f"damping_mass = {cond['damping_mass']}"
            if ok.empty:
                rows.append(C.row(self.name, df, variant, condition, "error up to about 2 %", "no results", None))
                continue
            for q, qname in names.items():
                s = ok[ok["quantity"] == q]
                err = 100 * s["rel_error"].abs()
                k = err.idxmax()
                rows.append(C.row(self.name, df, variant, condition,
                                 f"{qname}: error reaches at most about 2 % (read: <= {self.CLAIM_MAX_ERROR} %)",
                                 f"max |error| {err[k]:.2f} % at beta = {s.loc[k, 'angle_deg']:g} deg",
                                 bool(err.max() <= self.CLAIM_MAX_ERROR)))
                rho = s["angle_deg"].corr(err, method="spearman") if len(s) > 2 else float("nan")
                rows.append(C.row(self.name, df, variant, condition,
                                 f"{qname}: error generally increases with beta",
                                 f"rank correlation of |error| with beta {rho:+.2f}",
                                 None if rho != rho else bool(rho > 0)))
        return pd.DataFrame(rows, columns=C.COLUMNS)


