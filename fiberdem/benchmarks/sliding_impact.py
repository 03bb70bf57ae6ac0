"""``sliding-impact``: a sphere or a rigid fiber hitting a frictional plate obliquely (Eq. 2-8).

Scene. The plate is the line y = 0; no gravity. ``body = sphere``: one sphere of diameter d and mass
m_p (I = 2/5 m r^2); ``body = fiber``: a rigid fiber of ``n_particles`` spheres at ``angle_deg``
beta from the y axis, the lower end on the -x side (as in ``rigid-impact``). It starts without spin,
the lowest sphere a gap of half the allowed overlap above the plate, with the velocity
(``tangential_velocity``, ``velocity``): ``velocity`` < 0 towards the plate.

Contact law (Eq. 2, 6-8). k_n from Eq. 7 with the particle mass, |``velocity``| and the allowed
overlap ``max_overlap`` r; the normal dashpot from Eq. 6 with ``restitution`` and the
``damping_mass``: ``particle`` (the paper's reading) or ``effective``, the mass that the normal
motion of the sliding contact point sees, 1/(1/M + r_x^2/I + s mu r_x r_y/I) for the contact point
(r_x, r_y) from the centre of mass and the slip sign s (:func:`fiberdem.analytic.sliding_effective_mass`;
with mu = 0 that of ``rigid-impact``; for a sphere it is m_p). k_s = ``tangential_ratio`` k_n, the
Coulomb coefficient ``friction``, ``tensile`` and ``friction_limit`` (absolute: mu |F_n|, Eq. 8 as
written; compressive: mu max(F_n, 0)).

Observables, at the end of the first contact (the first record after it began at which no sphere
overlaps the plate): ``velocity_after`` (the centre of mass's y velocity), ``tangential_velocity_after``
(its x velocity) and ``angular_velocity_after`` (counter-clockwise positive; the rolling sense of a
sphere sliding to +x is clockwise, negative).

References. ``reference``: rigid-body impulse-momentum with Coulomb friction and the nominal
restitution (:func:`fiberdem.analytic.sliding_impact_sphere`, :func:`~fiberdem.analytic.sliding_impact_fiber`).
In gross sliding (the contact point slips one way throughout) the friction impulse is mu times the
normal impulse at every instant, so Newton's and Poisson's restitution coincide: the normal velocity
of the contact point is linear in the normal impulse. For a sphere below the gross-sliding threshold
|v_t| > 7/2 mu (1 + e) |v_n| the rigid theory has it leave rolling (5/7 v_t): there the tangential
spring decides (Maw, Barber & Fawcett 1976) and only the engines compare with each other. A fiber is
refused outside gross sliding. ``reference_discrete``: the same with the impulses of the contact
law in continuous time: the restitution :func:`fiberdem.analytic.restitution_of_contact` of the
damping and the mass the contact sees (tail: the nominal e; cutoff: the larger e of the clipped
dashpot, 0.80816 for 0.8) and the friction impulse of :func:`fiberdem.analytic.friction_impulse_ratio`
(under tail with the absolute limit the tensile end of the contact adds friction: 1 + 2 e_cut - e
instead of 1 + e_cut), less the build-up of the tangential spring at the onset
(:meth:`SlidingImpact.onset_deficit`, first order). Run: dt = ``dt_fraction`` T_min with its own
default 0.01 (T_min: the smallest period, here the tangential one).

Errors. ``velocity_after`` and ``tangential_velocity_after`` relative to |``velocity``| (the normal
speed); ``angular_velocity_after`` relative to |``velocity``| / r of the lowest sphere (r = d/2).
"""

from __future__ import annotations

import math

import numpy as np

from .. import analytic, physics
from ..errors import OutputError, ParameterError
from ..scene import ContactLaw, Scene
from . import CONVENTIONS, Benchmark, Param, _claims as C, steps_for


class SlidingImpact(Benchmark):
    name = "sliding-impact"
    title = "Sphere or rigid fiber hitting a frictional plate obliquely vs impulse-momentum with Coulomb friction"
    order = 11
    bench_case = None
    #: dt_fraction: a hundredth of the smallest period (about 190 steps per contact, so that the end of
    #: the contact and the onset of friction are resolved)
    DT_FRACTION = 0.01
    params = (
        Param("body", "sphere", "", "sphere or fiber (a rigid fiber at angle_deg)", str, choices=("sphere", "fiber")),
        Param("n_particles", 5, "", "spheres in the fiber (body = fiber)", int, low=2),
        Param("diameter", 0.0106, "m", "sphere diameter d (Table 1)", low=1e-6, high=1.0),
        Param("particle_mass", 0.0886, "kg", "mass of one sphere m_p (Table 1)", low=1e-12, high=1e3),
        Param("angle_deg", 30.0, "deg", "angle beta between the y axis and the fiber (body = fiber)", low=0.0,
              high=90.0, high_open=True),
        Param("velocity", -1.5, "m/s", "normal velocity before the impact, negative towards the plate",
              low=-1e3, high=0.0, high_open=True),
        Param("tangential_velocity", 3.0, "m/s", "tangential velocity before the impact (along +x)",
              low=-1e3, high=1e3),
        Param("friction", 0.2, "", "Coulomb coefficient mu", low=0.0, high=10.0, low_open=True),
        Param("restitution", 0.8, "", "coefficient of restitution e (Eq. 6)", low=0.0, high=1.0, low_open=True),
        Param("max_overlap", 0.01, "r", "allowed overlap as a fraction of the radius (Eq. 7; paper 1 %)",
              low=0.0, high=0.5, low_open=True),
        Param("damping_mass", "particle", "", "mass in Eq. 6: particle (paper) or effective (the sliding "
              "contact point's normal mass, exact restitution)", str, choices=("particle", "effective")),
        Param("tangential_ratio", 1.0, "", "k_s / k_n (the paper: 1)", low=0.0, high=10.0, low_open=True),
        Param("tensile", None, "", "end of contact: tail (Eq. 2 as written) or cutoff; unset: the engine's own",
              str, choices=("tail", "cutoff"), optional=True),
        Param("friction_limit", "absolute", "", "Coulomb limit: absolute (mu |F_n|, Eq. 8) or compressive "
              "(mu max(F_n, 0))", str, choices=("absolute", "compressive")),
        Param("run_time", None, "s", "simulated time; unset: twice the longest possible contact",
              low=0.0, high=1e3, low_open=True, optional=True),
    ) + CONVENTIONS

    # -- mechanics of the body ---------------------------------------------------------------------
    def body(self, p) -> tuple[float, float, tuple[float, float]]:
        """(M, I, (r_x, r_y)): mass (kg), inertia (kg m^2) and the contact point from the centre of
        mass (m)."""
        d, mp = p["diameter"], p["particle_mass"]
        if p["body"] == "sphere":
            return mp, 0.4 * mp * (d / 2) ** 2, (0.0, -d / 2)
        n = p["n_particles"]
        return n * mp, analytic.rigid_fiber_inertia(n, d, mp), analytic.fiber_contact_arm(n, d, p["angle_deg"])


    def _slip_sign(self, p):
        return 1.0 if p["tangential_velocity"] >= 0 else -1.0

    def normal_mass(self, p) -> float:
        """The mass the normal motion of the sliding contact point sees (kg)."""
        M, inertia, arm = self.body(p)
        return analytic.sliding_effective_mass(M, inertia, arm, p["friction"], self._slip_sign(p))

    def check(self, p):
        if p["body"] != "fiber":
            return
        try:
            self.normal_mass(p)
        except ValueError as exc:
            raise ParameterError("friction", p["friction"], f"a coefficient with a sliding solution ({exc})",
                                 "use a smaller friction or angle_deg") from None
        *_, slip = self._fiber(p, p["restitution"], None)
        if slip * self._slip_sign(p) <= 0 or p["tangential_velocity"] == 0:
            raise ParameterError("tangential_velocity", p["tangential_velocity"],
                                 "gross sliding for a fiber (its contact point slipping one way throughout the "
                                 f"contact; here it would end at {slip:.3g} m/s)",
                                 "use a larger |tangential_velocity| or a smaller friction")

    def contact_law(self, p) -> ContactLaw:
        r = p["diameter"] / 2
        kn = physics.stiffness_for_overlap(p["particle_mass"], p["velocity"], p["max_overlap"] * r,
                                           p["restitution"])
        m = p["particle_mass"] if p["damping_mass"] == "particle" else self.normal_mass(p)
        cn = physics.damping_coefficient(kn, p["restitution"], m)
        return ContactLaw(stiffness=kn, damping=cn, tangential_stiffness=p["tangential_ratio"] * kn,
                          friction=p["friction"], tensile=p["tensile"] or "tail", sphere_sphere=False,
                          friction_limit=p["friction_limit"], lever_arm=p["lever_arm"] or "radius",
                          history=p["history"] or "rotate")

    def build(self, p):
        d = p["diameter"]
        gap = 0.5 * p["max_overlap"] * d / 2
        v = (p["tangential_velocity"], p["velocity"])
        scene = Scene(contact=self.contact_law(p))
        if p["body"] == "sphere":
            scene.add_sphere((0.0, d / 2 + gap), d / 2, p["particle_mass"], velocity=v)
        else:
            beta = math.radians(p["angle_deg"])
            cy = d / 2 + gap + 0.5 * (p["n_particles"] - 1) * d * math.cos(beta)
            scene.add_rigid_fiber((0.0, cy), beta, p["n_particles"], d, p["particle_mass"], velocity=v)
        scene.add_wall((0.0, 0.0), (0.0, 1.0))
        return scene

    def plan(self, scene, p):
        dt = scene.resolve_dt(dt=p["dt"], dt_fraction=p["dt_fraction"])
        if p["run_time"] is None:
            c = scene.contact
            m = min(self.normal_mass(p), p["particle_mass"])
            wn = math.sqrt(c.stiffness / m)
            zeta = min(c.damping / (2 * math.sqrt(c.stiffness * m)), 0.999)
            run_time = 2.0 * math.pi / (wn * math.sqrt(1 - zeta**2))
        else:
            run_time = p["run_time"]
        return {"dt": dt, "steps": steps_for(run_time, dt), "record_every": 1}

    def measure(self, result, scene, p):
        idx = scene.rigid_fibers[0].members if scene.rigid_fibers else np.array([0])
        m = scene.spheres.mass[idx]
        r = scene.spheres.radius[idx]
        wall = scene.walls[0]
        y = result.x[:, idx, :] @ wall.normal - wall.point @ wall.normal
        touching = (r[None, :] - y > 0).any(axis=1)
        start = int(np.argmax(touching))
        if not touching[start]:
            raise OutputError("the body never touched the plate within run_time")
        after = np.nonzero(~touching[start:])[0]
        if len(after) == 0:
            raise OutputError("the first contact had not ended at the end of the run; increase run_time")
        k = start + int(after[0])
        vcm = (m[:, None] * result.v[k, idx, :]).sum(0) / m.sum()
        return {"velocity_after": float(vcm[1]), "tangential_velocity_after": float(vcm[0]),
                "angular_velocity_after": float(result.w[k, idx[0]])}

    # -- references --------------------------------------------------------------------------------
    def _fiber(self, p, restitution, friction_impulse):
        M, inertia, arm = self.body(p)
        return analytic.sliding_impact_fiber(M, inertia, arm, p["velocity"], p["tangential_velocity"],
                                             p["friction"], restitution, friction_impulse)

    def _reference(self, p, restitution, friction_impulse):
        if p["body"] == "sphere":
            vn, vt, w = analytic.sliding_impact_sphere(p["velocity"], p["tangential_velocity"], p["friction"],
                                                       restitution, p["diameter"] / 2, friction_impulse)
        else:
            vn, vt, w, _ = self._fiber(p, restitution, friction_impulse)
        return {"velocity_after": float(vn), "tangential_velocity_after": float(vt),
                "angular_velocity_after": float(w)}

    def model_restitution(self, p) -> tuple[float, float]:
        """(e, friction impulse ratio) of the contact law in continuous time with the mass the contact
        sees: :func:`fiberdem.analytic.restitution_of_contact`, :func:`~fiberdem.analytic.friction_impulse_ratio`."""
        law = self.contact_law(p)
        m = self.normal_mass(p)
        tensile = p["tensile"] or "tail"
        e = analytic.restitution_of_contact(law.damping, law.stiffness, m, tensile)
        ratio = analytic.friction_impulse_ratio(law.damping, law.stiffness, m, tensile, p["friction_limit"])
        return e, ratio

    def onset_deficit(self, p) -> float:
        """The friction impulse (N s) that the tangential spring's build-up at the onset of the contact
        takes away, to first order: the contact sticks while k_s v_t t < mu F_n(t), F_n = c v_0 + k_n v_0 t,
        until t_s = mu c v_0 / (k_s |v_t| - mu k_n v_0), missing mu c v_0 t_s / 2 of the Coulomb
        impulse (v_0 = |velocity|; the slip velocity taken as constant over t_s)."""
        law = self.contact_law(p)
        v0, vt, mu = abs(p["velocity"]), abs(p["tangential_velocity"]), p["friction"]
        rate = law.tangential_stiffness * vt - mu * law.stiffness * v0
        if rate <= 0:
            return 0.0
        ts = mu * law.damping * v0 / rate
        return 0.5 * mu * law.damping * v0 * ts

    def references(self, p):
        e, ratio = self.model_restitution(p)
        scale = p["friction"] * self.normal_mass(p) * abs(p["velocity"])
        ratio -= self.onset_deficit(p) / scale
        return self._reference(p, p["restitution"], None), self._reference(p, e, ratio)

    def rel_error(self, measured, reference, p):
        return {q: (measured[q] - reference[q]) / self.motion_scale(q, p, reference[q])[0] for q in measured}

    def motion_scale(self, quantity, p, reference):
        """Velocities on the normal impact speed |v_n-|, the spin on 2 |v_n-| / d."""
        v0 = abs(p["velocity"])
        if quantity == "angular_velocity_after":
            return v0 / (p["diameter"] / 2), "of 2 |v_n-| / d"
        return v0, "of |v_n-|"

    # -- exact relations and claims -------------------------------------------------------------------
    @staticmethod
    def coulomb_relations(measured: dict, p: dict) -> dict:
        """The exact relations of gross sliding under a compressive Coulomb limit (``tensile = cutoff``, or
        ``friction_limit = compressive``), whatever the normal impulse: the friction impulse is mu times
        the normal one, so the centre of mass's dv_t = -s mu dv_n (s the slip sign; momentum), and a
        sphere's spin takes the same impulse at the lever r, omega = 5 dv_t / (2 r) (I = 2/5 m r^2).
        ``{name: (measured, reference, relative error)}``: dv_t relative to mu |dv_n|, omega relative
        to |5 dv_t / (2 r)|."""
        s = 1.0 if p["tangential_velocity"] >= 0 else -1.0
        dvn = measured["velocity_after"] - p["velocity"]
        dvt = measured["tangential_velocity_after"] - p["tangential_velocity"]
        ref = -s * p["friction"] * dvn
        out = {"dv_t": (dvt, ref, (dvt - ref) / abs(ref))}
        if p["body"] == "sphere":
            w_ref = 2.5 * dvt / (p["diameter"] / 2)
            w = measured["angular_velocity_after"]
            out["omega"] = (w, w_ref, (w - w_ref) / abs(w_ref))
        return out

    def coulomb(self, case) -> dict:
        """:meth:`coulomb_relations` of a run case (the stability study's ``coulomb`` reference)."""
        return self.coulomb_relations(case["measured"], case["params"])

    #: acceptance of the native engine in gross sliding: dv_t within 1e-4 of mu dv_n with the cutoff
    #: (measured 1e-15 at T_min/100: no onset step sticks; T_min/1000: 4 stick steps, 4.7e-4 of the
    #: friction impulse); omega within 1e-6 of 5 dv_t / (2 r) under every convention (measured 2e-15);
    #: a fiber within 0.5 % at 1 % overlap of the impulse theory with the law's restitution (0.44 %)
    CLAIM_DVT = 1e-4
    CLAIM_OMEGA = 1e-6
    CLAIM_FIBER = 5e-3

    def claims(self, df):
        """Coulomb's law (Eq. 8) in an oblique impact, checked on this benchmark's sweep table ``df`` (one
        row per claim and variant; :mod:`fiberdem.benchmarks._claims`), the gross-sliding cases only
        (:meth:`_gross`; below it the tangential spring decides and only the engines compare):

        - sphere, ``tensile = cutoff``: dv_t within :data:`CLAIM_DVT` of mu times the measured dv_n;
        - sphere, every convention: omega within :data:`CLAIM_OMEGA` of 5 dv_t / (2 r);
        - sphere, ``tensile = cutoff``, against the nominal-e impulse theory: the V+ error is the contact
          law's own restitution (the cutoff releases at e_cut > e): the part the law's e does not
          explain is under a tenth of the error;
        - fiber (rows with ``body = fiber``): within :data:`CLAIM_FIBER` (of |v_n|, of |v_n| / r) of the
          impulse theory with the law's restitution at 1 % overlap, and the error falling as the overlap
          shrinks (at each v_t).
        """
        import pandas as pd

        rows = []
        for variant, cond, g in C.groups(df, ("body",)):
            body = cond["body"]
            condition = f"body = {body}, gross sliding"
            ok = g[g["status"] == "ok"]
            cases = []
            for _, c in ok.groupby("case_id", sort=False):
                q = c.set_index("quantity")
                p = {k: c[k].iloc[0] for k in ("body", "velocity", "tangential_velocity", "friction", "diameter",
                                                "restitution", "tensile", "friction_limit", "max_overlap")}
                meas = {k: float(q.loc[k, "measured"]) for k in q.index}
                cases.append((p, meas, q))
            p_ok = [(p, m, q) for p, m, q in cases if self._gross(p, q)]
            if body == "fiber":
                at = [(p, m, q) for p, m, q in p_ok if abs(p["max_overlap"] - 0.01) < 1e-12]
                claim = f"fiber within {100 * self.CLAIM_FIBER:g} % of the impulse theory with the restitution of the law at 1 % overlap"
                if not at:
                    rows.append(C.row(self.name, df, variant, condition, claim, "no fiber case at 1 % overlap", None))
                else:
                    worst = max(float(q["rel_error_discrete"].abs().max()) for _, _, q in at)
                    rows.append(C.row(self.name, df, variant, condition, claim,
                                      f"max |error| {100 * worst:.2g} % ({len(at)} cases)", bool(worst <= self.CLAIM_FIBER)))
                by = pd.DataFrame([{"overlap": p["max_overlap"], "v_t": p["tangential_velocity"],
                                    "err": float(q["rel_error_discrete"].abs().max())} for p, _, q in p_ok])
                verdicts = [C.monotone_decreasing(-g["overlap"], g["err"]) for _, g in by.groupby("v_t")] if len(by) else []
                known = [v for v in verdicts if v is not None]
                worst = by.groupby("overlap")["err"].max().sort_index(ascending=False) if len(by) else by
                rows.append(C.row(self.name, df, variant, condition, "fiber: the error falls with the overlap",
                                  ", ".join(f"{100 * e:.2g} % at {100 * o:g} %" for o, e in worst.items())
                                  or "no fiber case", None if not known else all(known)))
                continue
            compressive = [(p, m) for p, m, _ in p_ok if p["tensile"] == "cutoff" or p["friction_limit"] == "compressive"]
            cut = [(p, m) for p, m, _ in p_ok if p["tensile"] == "cutoff"]
            claim = f"cutoff: dv_t within {self.CLAIM_DVT:g} of mu times the measured dv_n"
            if cut:
                err = max(abs(self.coulomb_relations(m, p)["dv_t"][2]) for p, m in cut)
                rows.append(C.row(self.name, df, variant, condition, claim, f"max |error| {err:.2g} ({len(cut)} cases)",
                                  bool(err <= self.CLAIM_DVT)))
            else:
                rows.append(C.row(self.name, df, variant, condition, claim, "no cutoff case in gross sliding", None))
            claim = f"every convention: omega within {self.CLAIM_OMEGA:g} of 5 dv_t / (2 r)"
            allc = [(p, m) for p, m, _ in p_ok]
            if allc:
                err = max(abs(self.coulomb_relations(m, p)["omega"][2]) for p, m in allc)
                rows.append(C.row(self.name, df, variant, condition, claim,
                                  f"max |error| {err:.2g} ({len(allc)} cases, {len(compressive)} with a compressive limit)",
                                  bool(err <= self.CLAIM_OMEGA)))
            else:
                rows.append(C.row(self.name, df, variant, condition, claim, "no case in gross sliding", None))
            claim = "cutoff, nominal e: the V+ error is the restitution of the contact law (the rest under a tenth of it)"
            cutq = [q for p, m, q in p_ok if p["tensile"] == "cutoff"]
            if cutq:
                err = max(abs(float(q.loc["velocity_after", "rel_error"])) for q in cutq)
                rest = max(abs(float(q.loc["velocity_after", "rel_error_discrete"])) for q in cutq)
                rows.append(C.row(self.name, df, variant, condition, claim,
                                  f"V+ {100 * err:.2g} % of |v_n| over the nominal e, {100 * rest:.2g} % over the law's e",
                                  bool(rest < 0.1 * err)))
            else:
                rows.append(C.row(self.name, df, variant, condition, claim, "no cutoff case in gross sliding", None))
        return pd.DataFrame(rows, columns=C.COLUMNS)

    def _gross(self, p, q) -> bool:
        """Whether the rigid theory has a table case's contact slip one way throughout: a fiber case
        is refused otherwise (:meth:`check`); a sphere needs |v_t| > 7/2 mu (1 + e) |v_n| with the larger
        of the nominal e and the contact law's (read off its references: reference_discrete of V+ is
        e_law |v_n| for a sphere)."""
        if p["body"] != "sphere":
            return True
        e_law = float(q.loc["velocity_after", "reference_discrete"]) / abs(p["velocity"])
        e = max(float(p["restitution"]), e_law)
        return abs(p["tangential_velocity"]) > 3.5 * float(p["friction"]) * (1.0 + e) * abs(p["velocity"])
