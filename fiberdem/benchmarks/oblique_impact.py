"""``oblique-impact``: two free spheres colliding obliquely with friction (Eq. 2-8 between spheres).

Scene. No gravity, no walls. Sphere 2 (radius r_2 = ``radius_ratio`` r_1, mass m_2 = ``mass_ratio``
m_1, I = 2/5 m r^2) rests at the origin; sphere 1 (diameter d, mass m_1) comes from below at the
``speed`` V, its velocity V (sin a, cos a) at the ``incidence_deg`` a from the line of centres, which
is the +y axis at the instant the two first touch (sphere 1 starts on the straight line that brings
it there, a gap of half the allowed overlap away along that line). Neither spins before.

Contact law (Eq. 2, 6-8). k_n from Eq. 7 with the reduced mass m* = m_1 m_2 / (m_1 + m_2), the
head-on speed V and the allowed overlap ``max_overlap`` r_min (so the overlap stays below it at every
incidence); the normal dashpot from Eq. 6 with ``restitution`` and the mass the normal motion sees,
m* (the restitution of the law is then exact under ``tensile = tail``); k_s = ``tangential_ratio``
k_n, ``friction`` mu, ``tensile``, ``friction_limit`` and the conventions ``lever_arm`` and
``history`` (:data:`fiberdem.physics.LEVER_ARMS`, :data:`~fiberdem.physics.HISTORY_TURNS`; unset: the
engine's own).

Observables, at the end of the first contact (the first record after it began at which the spheres
no longer overlap). ``friction_ratio`` J_t / J_n: the tangential impulse on sphere 1 read off its
spin, J_t = I_1 w_1 / r_1, over the normal impulse, J_n = sqrt(|m_1 dv_1|^2 - J_t^2). It needs no
frame: in gross sliding the force on 1 keeps the angle atan(mu) to the normal while the normal turns,
so J_t / J_n = mu to second order in the normal's turn (the others below are read in the frame of the
first touch and carry its first-order error). In the frame of the first touch (n = +y from 1 to 2,
t = +x):
``normal_restitution`` e_n = (v_2 - v_1) . n after over V cos a; ``tangential_restitution``
beta = -u_t+ / u_t-, u_t the tangential velocity of 1's contact point relative to 2's,
(v_1x - w_1 r_1) - (v_2x + w_2 r_2) (Walton's beta: -1 smooth, 0 leaving rolling, > 0 reversed);
``spin_1`` = w_1 r_1 / V, ``spin_2`` = w_2 r_2 / V (counter-clockwise positive; both spheres turn the
same way); ``rebound_angle_deg`` = atan(u_t+ / u_n+), the rebound angle of the contact point's
relative velocity (u_n+ = e_n V cos a).

References (:func:`fiberdem.analytic.oblique_impact_spheres`): rigid-body impulse-momentum with
Coulomb friction at a fixed normal (Maw, Barber & Fawcett 1976; Walton 1993). The contact point's
tangential velocity changes by J_t / m_t, 1/m_t = 1/m_1 + 1/m_2 + r_1^2/I_1 + r_2^2/I_2 = 7/2 (1/m_1
+ 1/m_2). Gross sliding, tan a > 7/2 mu (1 + e): the friction impulse is mu J_n, J_n = m* (1 + e)
V cos a, and the spins follow from it at the lever arms. Below, the rigid theory has the contact
point stop (beta = 0); there the tangential spring decides (it may reverse, beta > 0: Maw's regime)
and only the engines compare with each other. ``reference``: the nominal e, lever arm r.
``reference_discrete``: the contact law in continuous time (:func:`~fiberdem.analytic.sliding_contact`):
the law's restitution (under ``cutoff`` the larger e of the clipped dashpot), the friction impulse
of its Coulomb limit (``tail`` with ``absolute``: the tensile end of the contact rubs too) and the
spins of its lever arm (r - c alpha, the overlap weighting the torque). Neither counts the turn of
the normal during the contact (the spheres slide past each other by about V sin a t_c): that error
is of the order of the overlap and falls with it. Run: dt = ``dt_fraction`` T_min (its own default
0.01; T_min the smallest period, here the tangential one).

Errors. Absolute: the friction ratio relative to mu; e_n, beta, the spins (already in units of V) and the rebound angle in radians.
"""

from __future__ import annotations

import math

import numpy as np

from .. import analytic, physics
from ..errors import OutputError
from ..scene import ContactLaw, Scene
from . import CONVENTIONS, Benchmark, Param, _claims as C, steps_for

#: the inertia factor of a solid sphere, I = 2/5 m r^2
SPHERE = 0.4


class ObliqueImpact(Benchmark):
    name = "oblique-impact"
    title = "Two free spheres colliding obliquely with friction vs impulse-momentum with Coulomb friction"
    order = 12
    bench_case = None
    #: dt_fraction: a hundredth of the smallest period (about 190 steps per contact, so that the end of
    #: the contact and the onset of friction are resolved)
    DT_FRACTION = 0.01
    params = (
        Param("incidence_deg", 60.0, "deg", "angle a between sphere 1's velocity and the line of centres at the "
              "first touch", low=0.0, high=90.0, high_open=True),
        Param("speed", 1.5, "m/s", "speed V of sphere 1 before the impact (sphere 2 at rest)", low=0.0, high=1e3,
              low_open=True),
        Param("diameter", 0.0106, "m", "diameter d of sphere 1 (Table 1)", low=1e-6, high=1.0),
        Param("particle_mass", 0.0886, "kg", "mass m_1 of sphere 1 (Table 1)", low=1e-12, high=1e3),
        Param("radius_ratio", 1.0, "", "r_2 / r_1", low=0.1, high=10.0),
        Param("mass_ratio", 1.0, "", "m_2 / m_1", low=1e-3, high=1e3),
        Param("friction", 0.2, "", "Coulomb coefficient mu", low=0.0, high=10.0, low_open=True),
        Param("restitution", 0.8, "", "coefficient of restitution e (Eq. 6, with the reduced mass)", low=0.0,
              high=1.0, low_open=True),
        Param("max_overlap", 0.001, "r", "allowed overlap as a fraction of the smaller radius (Eq. 7, head-on)",
              low=0.0, high=0.5, low_open=True),
        Param("tangential_ratio", 1.0, "", "k_s / k_n (the paper: 1)", low=0.0, high=10.0, low_open=True),
        Param("tensile", None, "", "end of contact: tail (Eq. 2 as written) or cutoff; unset: the engine's own",
              str, choices=("tail", "cutoff"), optional=True),
        Param("friction_limit", "absolute", "", "Coulomb limit: absolute (mu |F_n|, Eq. 8) or compressive "
              "(mu max(F_n, 0))", str, choices=("absolute", "compressive")),
        Param("run_time", None, "s", "simulated time; unset: twice the longest possible contact",
              low=0.0, high=1e3, low_open=True, optional=True),
    ) + CONVENTIONS


    # -- the two bodies ------------------------------------------------------------------------------
    def spheres(self, p):
        """((m_1, r_1, I_1), (m_2, r_2, I_2)) in kg, m, kg m^2."""
        r1 = p["diameter"] / 2
        m1 = p["particle_mass"]
        r2, m2 = p["radius_ratio"] * r1, p["mass_ratio"] * m1
        return (m1, r1, SPHERE * m1 * r1**2), (m2, r2, SPHERE * m2 * r2**2)

    def reduced_mass(self, p) -> float:
        (m1, _, _), (m2, _, _) = self.spheres(p)
        return m1 * m2 / (m1 + m2)

    def contact_law(self, p) -> ContactLaw:
        (_, r1, _), (_, r2, _) = self.spheres(p)
        ms = self.reduced_mass(p)
        kn = physics.stiffness_for_overlap(ms, p["speed"], p["max_overlap"] * min(r1, r2), p["restitution"])
        cn = physics.damping_coefficient(kn, p["restitution"], ms)
        return ContactLaw(stiffness=kn, damping=cn, tangential_stiffness=p["tangential_ratio"] * kn,
                          friction=p["friction"], tensile=p["tensile"] or "tail", sphere_sphere=True,
                          friction_limit=p["friction_limit"], lever_arm=p["lever_arm"] or "radius",
                          history=p["history"] or "rotate")

    def build(self, p):
        (m1, r1, _), (m2, r2, _) = self.spheres(p)
        a = math.radians(p["incidence_deg"])
        u = np.array([math.sin(a), math.cos(a)])
        gap = 0.5 * p["max_overlap"] * min(r1, r2)
        touch = np.array([0.0, -(r1 + r2)])
        # on the line that reaches the touching position, ``gap`` before it along the line of centres
        start = touch - u * (gap / u[1])
        scene = Scene(contact=self.contact_law(p))
        scene.add_sphere(tuple(start), r1, m1, velocity=tuple(p["speed"] * u))
        scene.add_sphere((0.0, 0.0), r2, m2)
        return scene

    def plan(self, scene, p):
        dt = scene.resolve_dt(dt=p["dt"], dt_fraction=p["dt_fraction"])
        if p["run_time"] is None:
            c = scene.contact
            ms = self.reduced_mass(p)
            wn = math.sqrt(c.stiffness / ms)
            zeta = min(c.damping / (2 * math.sqrt(c.stiffness * ms)), 0.999)
            a = math.radians(p["incidence_deg"])
            gap = 0.5 * p["max_overlap"] * min(self.spheres(p)[0][1], self.spheres(p)[1][1])
            run_time = 2.0 * math.pi / (wn * math.sqrt(1 - zeta**2)) + gap / (p["speed"] * math.cos(a))
        else:
            run_time = p["run_time"]
        return {"dt": dt, "steps": steps_for(run_time, dt), "record_every": 1}

    def measure(self, result, scene, p):
        r = scene.spheres.radius
        d = np.linalg.norm(result.x[:, 1, :] - result.x[:, 0, :], axis=1)
        touching = d < r[0] + r[1]
        start = int(np.argmax(touching))
        if not touching[start]:
            raise OutputError("the spheres never touched within run_time")
        after = np.nonzero(~touching[start:])[0]
        if len(after) == 0:
            raise OutputError("the first contact had not ended at the end of the run; increase run_time")
        k = start + int(after[0])
        return self.observables(result.v[k, 0], result.v[k, 1], result.w[k, 0], result.w[k, 1], p)

    def observables(self, v1, v2, w1, w2, p) -> dict:
        """The observables of the module docstring from the velocities (m/s) and spins (rad/s) after."""
        (_, r1, _), (_, r2, _) = self.spheres(p)
        V, a = p["speed"], math.radians(p["incidence_deg"])
        un = float(v2[1] - v1[1])
        ut = float((v1[0] - w1 * r1) - (v2[0] + w2 * r2))
        (m1, _, i1), _ = self.spheres(p)
        jt = i1 * float(w1) / r1
        dp = m1 * (np.asarray(v1, float) - V * np.array([math.sin(a), math.cos(a)]))
        jn = math.sqrt(max(float(dp @ dp) - jt * jt, 0.0))
        return {"friction_ratio": jt / jn if jn > 0 else 0.0,
                "normal_restitution": un / (V * math.cos(a)), "tangential_restitution": -ut / (V * math.sin(a))
                if a > 0 else 0.0, "spin_1": float(w1) * r1 / V, "spin_2": float(w2) * r2 / V,
                "rebound_angle_deg": math.degrees(math.atan2(ut, un))}

    # -- references ------------------------------------------------------------------------------------
    def gross_sliding(self, p, restitution=None) -> bool:
        """Whether the rigid theory has the contact point slip one way throughout: tan a > 7/2 mu (1 + e)
        (with the nominal e, or ``restitution``)."""
        e = p["restitution"] if restitution is None else restitution
        return math.tan(math.radians(p["incidence_deg"])) > 3.5 * p["friction"] * (1.0 + e) * self._mt_factor(p)

    def _mt_factor(self, p) -> float:
        """m* / m_t over 7/2: 1 for solid spheres (1/m_t = 7/2 / m*)."""
        (m1, r1, i1), (m2, r2, i2) = self.spheres(p)
        return (1 / m1 + 1 / m2 + r1**2 / i1 + r2**2 / i2) * self.reduced_mass(p) / 3.5

    def _reference(self, p, restitution, friction_impulse=None, torque_arms=None):
        (m1, r1, i1), (m2, r2, i2) = self.spheres(p)
        V, a = p["speed"], math.radians(p["incidence_deg"])
        v1, v2, w1, w2 = analytic.oblique_impact_spheres(m1, r1, i1, m2, r2, i2, V * math.cos(a), V * math.sin(a),
                                                          p["friction"], restitution, friction_impulse, torque_arms)
        return self.observables(v1, v2, w1, w2, p)

    def references(self, p):
        law = self.contact_law(p)
        ms = self.reduced_mass(p)
        (_, r1, _), (_, r2, _) = self.spheres(p)
        a = math.radians(p["incidence_deg"])
        cont = analytic.sliding_contact(law.damping, law.stiffness, ms, p["speed"] * math.cos(a), law.tensile,
                                        law.friction_limit)
        e = cont["restitution"]
        c_torque = physics.LEVER_ARMS[law.lever_arm][1]
        # the friction impulse in units of mu m* V cos a, and the torque lever arms of the law:
        # int (r - c alpha) |F| dt / int |F| dt
        arms = (r1 - c_torque * cont["overlap_weight"], r2 - c_torque * cont["overlap_weight"])
        return self._reference(p, p["restitution"]), self._reference(p, e, cont["friction_impulse"], arms)

    def rel_error(self, measured, reference, p):
        out = {k: measured[k] - reference[k] for k in measured}
        out["friction_ratio"] /= p["friction"]
        out["rebound_angle_deg"] = math.radians(out["rebound_angle_deg"])
        return out

    def motion_scale(self, quantity, p, reference):
        """As :meth:`rel_error`: the restitutions and spins (ratios to the impact speed) absolute, the
        friction ratio on mu, the rebound angle in rad."""
        if quantity == "friction_ratio":
            return p["friction"], "of mu"
        if quantity == "rebound_angle_deg":
            return math.degrees(1.0), "rad"
        return 1.0, {"normal_restitution": "of the normal impact speed V cos a",
                     "tangential_restitution": "of the contact point's tangential impact speed"}.get(
                         quantity, "of the impact speed V")

    # -- claims ------------------------------------------------------------------------------------------
    #: acceptance in gross sliding at 0.1 % overlap: the friction ratio within 1e-4 of mu (measured with
    #: the cutoff: 4.5e-8 at lever r, 1.4e-6 at r - c alpha)
    CLAIM_RATIO = 1e-4

    def claims(self, df):
        """Coulomb's law between two spheres, on this benchmark's sweep table ``df`` (one row per claim
        and variant; :mod:`fiberdem.benchmarks._claims`), gross-sliding cases only (below the threshold
        the tangential spring decides):

        - the friction ratio J_t / J_n within :data:`CLAIM_RATIO` of mu (the contact law's, with its
          lever arm) at 0.1 % overlap;
        - the observables read in the frame of the first touch (beta, the spins, e_n): their error
          against the impulse theory falls with the overlap (the normal's turn during the contact).
        """
        import pandas as pd

        rows = []
        frame = ("tangential_restitution", "spin_1", "normal_restitution")
        for variant, _cond, g in C.groups(df):
            ok = g[g["status"] == "ok"]
            cases = []
            for _, c in ok.groupby("case_id", sort=False):
                p = {k: c[k].iloc[0] for k in ("incidence_deg", "friction", "restitution", "max_overlap")}
                cases.append((p, c.set_index("quantity")))
            gross = [(p, q) for p, q in cases if math.tan(math.radians(float(p["incidence_deg"])))
                     > 3.5 * float(p["friction"]) * (1.0 + float(p["restitution"]))]
            condition = "gross sliding"
            at = [q for p, q in gross if abs(float(p["max_overlap"]) - 0.001) < 1e-12]
            claim = f"friction ratio J_t / J_n within {self.CLAIM_RATIO:g} of mu at 0.1 % overlap"
            if at:
                worst = max(abs(float(q.loc["friction_ratio", "rel_error_discrete"])) for q in at)
                rows.append(C.row(self.name, df, variant, condition, claim, f"max |error| {worst:.2g} of mu "
                                  f"({len(at)} cases)", bool(worst <= self.CLAIM_RATIO)))
            else:
                rows.append(C.row(self.name, df, variant, condition, claim, "no gross-sliding case at 0.1 % overlap",
                                  None))
            by = pd.DataFrame([{"overlap": float(p["max_overlap"]), "a": float(p["incidence_deg"]),
                                "err": max(abs(float(q.loc[k, "rel_error_discrete"])) for k in frame)}
                               for p, q in gross])
            verdicts = [C.monotone_decreasing(-h["overlap"], h["err"]) for _, h in by.groupby("a")] if len(by) else []
            known = [v for v in verdicts if v is not None]
            worst = by.groupby("overlap")["err"].max().sort_index(ascending=False) if len(by) else by
            rows.append(C.row(self.name, df, variant, condition,
                              "frame of the first touch: the error of beta, the spins and e_n falls with the overlap",
                              ", ".join(f"{e:.2g} at {100 * o:g} %" for o, e in worst.items()) or "no case",
                              None if not known else all(known)))
        return pd.DataFrame(rows, columns=C.COLUMNS)
