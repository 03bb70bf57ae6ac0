"""``incline``: a rigid fiber or a sphere released on a frictional inclined plane (Coulomb's law, Eq. 8).

Scene. The plane is the wall y = 0 (axis-aligned, normal +y, so that every engine's plane wall
serves) and gravity is tilted instead: g (sin a, -cos a) for the inclination ``angle_deg`` a, so
that +x is downhill. ``body = fiber``: a rigid fiber of ``n_particles`` spheres (diameter d, mass
m_p each, Eq. 9-11 corrected) lying along the slope (its axis along x); ``body = sphere``: one
sphere of diameter d and mass m_p (I = 2/5 m r^2); ``body = flexible``: a flexible fiber of
``n_particles`` such spheres along the slope, touching (spacing d), joined by bonds of stiffness
``bond_ratio`` k_n (completely flexible: the bonds' forces are central, so each sphere rolls as one
sphere alone does, and the bonds stay at rest). Each sphere starts at rest at its static normal
overlap m_p g cos a / k_n (the normal contact in equilibrium: no normal bounce), with its tangential
spring unstretched (no engine can start a contact with a history). A scene file cannot hold this
start (it refuses spheres touching a wall at the start); a drop from a gap instead leaves the
acceleration exact but the slip depends on the landing.

Contact law. k_n = m_p g / (``max_overlap`` r): the static overlap under a sphere's full weight is
``max_overlap`` r (Eq. 7's role for a resting contact); the normal dashpot from Eq. 6 with the
particle mass and ``restitution`` (it damps the start-up transient of the normal and tilt modes);
k_s = ``tangential_ratio`` k_n (the paper: 1, within 1..1.5), Coulomb coefficient ``friction``
mu, ``tensile`` and ``friction_limit`` as the contact law's (neither acts here: the normal force
stays compressive). No tangential dashpot: the tangential spring of a sticking or rolling contact
rings undamped.

Observables. ``acceleration`` (m/s^2, positive downhill): the slope of a linear least-squares fit
of the centre-of-mass velocity along x over the second half of the run, after the start-up
transient has decayed (the run is 60 time constants 1/(zeta omega_n) of the normal contact, the fit
starts at 30: the transient is down to e^-30 there). ``slip`` (m): the largest displacement of the
contact point along the slope over the run, the sum of its velocity v_x + r omega times dt (the
right sum for symplectic Euler, the trapezoid for velocity Verlet: each integrator's own update).

References (:func:`fiberdem.analytic.incline_acceleration`, exact for rigid bodies). Fiber: it
sticks (0) while tan a <= mu, else slides at g (sin a - mu cos a). Sphere: rolls without slipping
at 5/7 g sin a while tan a <= 7 mu / 2, else slides at g (sin a - mu cos a); a flexible fiber as a
sphere. ``slip``: while the
body sticks or rolls, the creep of a one-degree-of-freedom spring-block started unstretched
(:func:`fiberdem.analytic.stick_slip_creep`: 2F/K, or L/K + L (2F - L)/(2K (L - F)) when the
overshoot slips), with the fiber's load F = M g sin a on its n springs K = n k_s with the limit
L = mu M g cos a, and the rolling sphere's F = 2/7 m g sin a (the friction rolling needs) on
K = k_s with L = mu m g cos a (a flexible fiber: n such spheres);
while it slides, the slip of the exact motion over the run,
1/2 a_slip t^2 (:func:`fiberdem.analytic.incline_slip_rate`). ``reference_discrete`` is the same.

Errors. ``acceleration`` relative to |a_ref|, or to g sin a (the pull the friction holds) where
a_ref = 0; ``slip`` relative to its reference.
"""

from __future__ import annotations

import math

import numpy as np

from .. import analytic, physics
from ..errors import ParameterError
from ..scene import ContactLaw, Scene
from . import CONVENTIONS, Benchmark, Param, _claims as C, steps_for


class Incline(Benchmark):
    name = "incline"
    title = "Fiber or sphere on a frictional incline vs Coulomb's law (Eq. 8)"
    order = 10
    bench_case = None
    #: the run in time constants 1/(zeta omega_n) of the normal contact (the fit takes its second half)
    RUN_TAUS = 60.0
    params = (
        Param("body", "fiber", "", "fiber (a rigid fiber along the slope: slides or sticks), sphere "
              "(rolls or slides) or flexible (a flexible fiber along the slope: its spheres roll or slide)", str,
              choices=("fiber", "sphere", "flexible")),
        Param("angle_deg", 30.0, "deg", "inclination a of the plane", low=0.0, high=90.0, high_open=True),
        Param("friction", 0.5, "", "Coulomb coefficient mu (textiles: 0.3-1.5)", low=0.0, high=10.0, low_open=True),
        Param("n_particles", 5, "", "spheres in the fiber (body = fiber or flexible)", int, low=1),
        Param("bond_ratio", 1.0, "", "bond stiffness / k_n (body = flexible)", low=1e-3, high=1e3),
        Param("diameter", 0.0106, "m", "sphere diameter d (Table 1)", low=1e-6, high=1.0),
        Param("particle_mass", 0.0886, "kg", "mass of one sphere m_p (Table 1)", low=1e-12, high=1e3),
        Param("gravity", 9.81, "m/s^2", "magnitude g of the gravity", low=1e-2, high=1e3),
        Param("max_overlap", 0.01, "r", "static overlap under a sphere's weight, as a fraction of the radius "
              "(k_n = m_p g / (max_overlap r))", low=0.0, high=0.5, low_open=True),
        Param("restitution", 0.5, "", "restitution of the normal dashpot (Eq. 6, particle mass)", low=0.0,
              high=1.0, low_open=True, high_open=True),
        Param("tangential_ratio", 1.0, "", "k_s / k_n (the paper: 1)", low=0.0, high=10.0, low_open=True),
        Param("tensile", None, "", "end of contact: tail or cutoff; unset: the engine's own", str,
              choices=("tail", "cutoff"), optional=True),
        Param("friction_limit", "absolute", "", "Coulomb limit: absolute (mu |F_n|, Eq. 8) or compressive "
              "(mu max(F_n, 0))", str, choices=("absolute", "compressive")),
        Param("run_time", None, "s", "simulated time; unset: 60 time constants of the normal contact",
              low=0.0, high=1e3, low_open=True, optional=True),
    ) + CONVENTIONS

    # -- the scene --------------------------------------------------------------------------------
    def check(self, p):
        """A fiber must not tip over its downhill sphere, where Coulomb's law of a body held flat no
        longer applies. The friction acts r below the axis, so the normal forces' centre lies
        r F_t / N downhill of the centre, within the end contacts, (n - 1) d / 2, only while
        F_t / N <= n - 1 (d = 2 r). The start is sudden: the friction overshoots to 2 F (the
        spring-block's, F = M g sin a) or to the Coulomb limit mu N, whichever is smaller, so the fiber
        is refused where min(2 tan a, mu) > n - 1 (every angle for n = 1: one sphere rolls; measured,
        n = 5, mu = 10: sticks to 1e-6 at 70 deg, tips at 75 and 80 deg)."""
        if p["body"] != "fiber":
            return
        n = p["n_particles"]
        peak = min(2.0 * math.tan(math.radians(p["angle_deg"])), p["friction"])
        if peak > n - 1:
            raise ParameterError("angle_deg", p["angle_deg"],
                                 f"min(2 tan a, friction) <= n_particles - 1 = {n - 1} for a fiber of {n} spheres "
                                 f"(here {peak:.3g} with friction = {p['friction']:g}: the fiber tips over its "
                                 "downhill sphere)", "use a smaller angle_deg or friction, more n_particles, "
                                 "or body = sphere")

    def contact_law(self, p) -> ContactLaw:
        r = p["diameter"] / 2
        kn = p["particle_mass"] * p["gravity"] / (p["max_overlap"] * r)
        cn = physics.damping_coefficient(kn, p["restitution"], p["particle_mass"])
        return ContactLaw(stiffness=kn, damping=cn, tangential_stiffness=p["tangential_ratio"] * kn,
                          friction=p["friction"], tensile=p["tensile"] or "tail", sphere_sphere=False,
                          friction_limit=p["friction_limit"], lever_arm=p["lever_arm"] or "radius",
                          history=p["history"] or "rotate")

    def build(self, p):
        a = math.radians(p["angle_deg"])
        g = p["gravity"]
        law = self.contact_law(p)
        r = p["diameter"] / 2
        y = r - p["particle_mass"] * g * math.cos(a) / law.stiffness  # at the static overlap
        scene = Scene(gravity=(g * math.sin(a), -g * math.cos(a)), contact=law)
        if p["body"] == "sphere":
            scene.add_sphere((0.0, y), r, p["particle_mass"])
        elif p["body"] == "flexible":
            n = p["n_particles"]
            x = (np.arange(n) - (n - 1) / 2) * p["diameter"]
            scene.add_flexible_fiber(np.stack([x, np.full(n, y)], 1), r, p["particle_mass"],
                                     p["bond_ratio"] * law.stiffness, p["diameter"])
        else:
            scene.add_rigid_fiber((0.0, y), math.pi / 2, p["n_particles"], p["diameter"], p["particle_mass"])
        scene.add_wall((0.0, 0.0), (0.0, 1.0))
        return scene

    @staticmethod
    def _rolls_as(p) -> str:
        """The body of :func:`~fiberdem.analytic.incline_acceleration`: a flexible fiber's spheres roll
        as one sphere does (the bonds' central forces stay zero)."""
        return "sphere" if p["body"] == "flexible" else p["body"]

    def time_constant(self, p) -> float:
        """1/(zeta omega_n) (s): the decay time of the normal contact's oscillation."""
        law = self.contact_law(p)
        return 2.0 * p["particle_mass"] / law.damping

    def plan(self, scene, p):
        dt = scene.resolve_dt(dt=p["dt"], dt_fraction=p["dt_fraction"])
        run_time = p["run_time"] or self.RUN_TAUS * self.time_constant(p)
        return {"dt": dt, "steps": steps_for(run_time, dt), "record_every": 1}

    # -- the observables --------------------------------------------------------------------------
    def measure(self, result, scene, p):
        idx = (scene.rigid_fibers[0].members if scene.rigid_fibers else
               scene.flexible_fibers[0].particles if scene.flexible_fibers else np.array([0]))
        m = scene.spheres.mass[idx]
        r = float(scene.spheres.radius[idx[0]])
        v = (m[:, None] * result.v[:, idx, :]).sum(1) / m.sum()
        w = result.w[:, idx[0]]
        t = result.t
        sel = t >= 0.5 * t[-1]
        if sel.sum() < 3:
            raise ParameterError("run_time", p["run_time"], "a run of at least 3 steps after the transient")
        acc = float(np.polyfit(t[sel], v[sel, 0], 1)[0])
        c = v[:, 0] + r * w  # the contact point's velocity along the slope
        if result.integrator == "velocity-verlet":
            u = np.concatenate([[0.0], np.cumsum(0.5 * (c[1:] + c[:-1]) * np.diff(t))])
        else:
            u = np.concatenate([[0.0], np.cumsum(c[1:] * np.diff(t))])
        return {"acceleration": acc, "slip": float(np.abs(u).max())}

    def _run_end(self, p):
        """The end time of the run (s): whole steps of the planned dt covering the run time."""
        scene = self.build(p)
        plan = self.plan(scene, p)
        return plan["steps"] * plan["dt"]

    def slip_model(self, p) -> tuple[float, float, float, float]:
        """(F, L, K, m): the one-degree-of-freedom model of the contact point's slip along the slope:
        load F (N), Coulomb limit L (N), tangential stiffness K (N/m), mass m (kg). Fiber: F = M g sin a,
        L = mu M g cos a on its n springs K = n k_s, m = M. Sphere: the contact point u = x + r theta
        moves as m_t u'' = m_t g sin a - k_s u with m_t = 1/(1/m + r^2/I) = 2/7 m, so F = 2/7 m g sin a
        (the friction rolling needs), L = mu m g cos a, K = k_s, m = m_t."""
        law = self.contact_law(p)
        rad = math.radians(p["angle_deg"])
        g = p["gravity"]
        n = 1 if p["body"] == "sphere" else p["n_particles"]
        M = n * p["particle_mass"]
        share = 1.0 if p["body"] == "fiber" else 2.0 / 7.0
        return (share * M * g * math.sin(rad), p["friction"] * M * g * math.cos(rad), n * law.tangential_stiffness,
                share * M)

    def references(self, p):
        acc = analytic.incline_acceleration(p["angle_deg"], p["friction"], self._rolls_as(p), p["gravity"])
        F, L, K, m = self.slip_model(p)
        slip = analytic.stick_slip_displacement(F, L, K, m, self._run_end(p))
        ref = {"acceleration": float(acc), "slip": float(slip)}
        return ref, dict(ref)

    def rel_error(self, measured, reference, p):
        a_ref = reference["acceleration"]
        scale = abs(a_ref) if a_ref != 0 else p["gravity"] * math.sin(math.radians(p["angle_deg"]))
        scale = scale or p["gravity"]
        s_ref = reference["slip"]
        return {"acceleration": (measured["acceleration"] - a_ref) / scale,
                "slip": (measured["slip"] - s_ref) / s_ref if s_ref else measured["slip"]}

    def motion_scale(self, quantity, p, reference):
        """The acceleration on the scale of :meth:`rel_error` (|a| of Coulomb's law, or g sin a where
        the body sticks); the slip on the distance the body travels in the exact motion
        (1/2 |a| t^2 over the run), at least the body's length (a fiber's span (N - 1) d, a sphere's
        diameter d): a sticking contact creeps by nanometres, and its slip is compared on the body."""
        rad = math.radians(p["angle_deg"])
        a_ref = analytic.incline_acceleration(p["angle_deg"], p["friction"], self._rolls_as(p), p["gravity"])
        if quantity == "acceleration":
            if a_ref != 0:
                return abs(a_ref), "of |a| of Coulomb's law"
            pull = p["gravity"] * math.sin(rad)
            return (pull, "of g sin a") if pull else (p["gravity"], "of g")
        travelled = 0.5 * abs(a_ref) * self._run_end(p) ** 2
        fiber = p["body"] != "sphere"
        length = (p["n_particles"] - 1) * p["diameter"] if fiber else p["diameter"]
        if travelled >= length:
            return travelled, "of the distance travelled (1/2 a t^2 of Coulomb's law)"
        return length, "of the fiber's span (N - 1) d" if fiber else "of the sphere's diameter d"

    # -- stability and claims -----------------------------------------------------------------------
    #: a run whose contact point slips more than this many times the spring-block's creep has left the
    #: stick (or roll) regime (the energy growth of fiberdem.stability uses the same factor)
    RUNAWAY = 10.0

    def runaway(self, result, scene, p) -> str:
        """The stability test of the tangential spring (:func:`fiberdem.stability.trial`): while the
        exact motion sticks (fiber) or rolls (sphere), the contact point may creep by the spring-block's
        :func:`~fiberdem.analytic.stick_slip_creep` only. Beyond the tangential mode's limit
        omega_t dt = 2 the spring's oscillation grows until Coulomb's limit caps it and the contact
        chatters in slip: the energy stays bounded, the slip does not. Returns the reason when the
        measured slip (``result`` recorded every step) exceeds :data:`RUNAWAY` times that creep, else
        "" (also while the exact motion slides, where the slip is the motion)."""
        F, L, K, _ = self.slip_model(p)
        if F >= L:
            return ""
        creep = analytic.stick_slip_creep(F, L, K) * self.overshoot(result, scene, p)
        slip = self.measure(result, scene, p)["slip"]
        if not slip <= self.RUNAWAY * creep:
            return (f"the contact point slipped {slip:.3g} m, {slip / creep:.3g} times the spring-block's creep "
                    f"{creep:.3g} m (the tangential spring chatters at Coulomb's limit)")
        return ""

    def overshoot(self, result, scene, p) -> float:
        """How much farther than the exact creep the discrete spring-block reaches while stable: its
        tangential mode omega_t^2 = k_s (1/M + r^2/I) per contact (a sphere's m and I; a rigid fiber's
        M and I on its n springs in parallel, n k_s (1/M + r^2/I)), h = omega_t dt. Symplectic Euler
        starts the block at x_1 = h^2 F/K, so x_n - F/K = (F/K) (-cos n theta + h sin n theta /
        (2 sqrt(1 - h^2/4))) with cos theta = 1 - h^2/2: the peak F/K (1 + 2 / sqrt(4 - h^2)), over
        the exact 2 F/K the factor (1 + 2 / sqrt(4 - h^2)) / 2 (1 at h -> 0, unbounded as h -> 2: a
        stable step near the limit rings widely). Velocity Verlet starts at x_1 = h^2 F/(2K): its
        peak is the exact 2 F/K. 1 beyond the limit (h >= 2), where nothing is stable."""
        if result.integrator == "velocity-verlet":
            return 1.0
        sp, ks = scene.spheres, scene.contact.tangential_stiffness
        if scene.rigid_fibers:
            fib = scene.rigid_fibers[0]
            n, M, inert = len(fib.members), fib.mass(sp), fib.inertia(sp)
            w2 = n * ks * (1.0 / M + float(sp.radius[fib.members[0]]) ** 2 / inert)
        else:
            w2 = ks * (1.0 / float(sp.mass[0]) + float(sp.radius[0]) ** 2 / float(sp.inertia[0]))
        h = math.sqrt(w2) * float(result.dt)
        return 0.5 * (1.0 + 2.0 / math.sqrt(4.0 - h * h)) if h < 2.0 else 1.0

    def coulomb(self, case) -> dict:
        """The exact relations of Coulomb's law a case must meet (the stability study's ``coulomb``
        reference): ``{name: (measured, reference, relative error)}``, the acceleration against
        :func:`~fiberdem.analytic.incline_acceleration` (relative to |a_ref|, or g sin a where a_ref = 0)."""
        return {"acceleration": (case["measured"]["acceleration"], case["reference"]["acceleration"],
                                 case["rel_error"]["acceleration"])}

    #: acceptance of the native engine, relative: the sliding (and sticking, relative to g sin a)
    #: acceleration against g (sin a - mu cos a) after the transient; the rolling sphere against
    #: 5/7 g sin a (its undamped tangential spring rings: 1.75e-5 measured at T_min/10)
    CLAIM_SLIDING = 1e-6
    CLAIM_ROLLING = 1e-4

    def claims(self, df):
        """Coulomb's law (Eq. 8) on the incline, checked on this benchmark's sweep table ``df`` (one row
        per claim and variant; :mod:`fiberdem.benchmarks._claims`), per body:

        - fiber, tan a > mu: slides at g (sin a - mu cos a) within :data:`CLAIM_SLIDING` relative;
        - fiber, tan a <= mu: sticks, |a| within :data:`CLAIM_SLIDING` of g sin a (the stick-slip
          threshold atan mu lies between the last sticking and the first sliding angle of the sweep;
          the 0.1 deg figure needs a longer run there and is held by ``tests/test_friction.py``);
        - sphere, tan a <= 7 mu / 2: rolls at 5/7 g sin a within :data:`CLAIM_ROLLING` relative;
        - sphere, tan a > 7 mu / 2: slides at g (sin a - mu cos a) within :data:`CLAIM_SLIDING`.
        """
        import pandas as pd

        rows = []
        for variant, cond, g in C.groups(df, ("body",)):
            body = cond["body"]
            ok = g[(g["status"] == "ok") & (g["quantity"] == "acceleration")].copy()
            condition = f"body = {body}"
            if ok.empty:
                rows.append(C.row(self.name, df, variant, condition, "Coulomb law on the incline", "no results",
                                  None))
                continue
            tan = ok["angle_deg"].map(lambda a: math.tan(math.radians(a)))
            mu = ok["friction"].astype(float)
            ok["err"] = ok["rel_error"].astype(float).abs()
            if body == "fiber":
                parts = [(tan > mu, "slides at g (sin a - mu cos a) where tan a > mu", self.CLAIM_SLIDING),
                         (tan <= mu, "sticks where tan a <= mu (|a| relative to g sin a)", self.CLAIM_SLIDING)]
            else:
                parts = [(tan <= 3.5 * mu, "rolls at 5/7 g sin a where tan a <= 7 mu / 2", self.CLAIM_ROLLING),
                         (tan > 3.5 * mu, "slides at g (sin a - mu cos a) where tan a > 7 mu / 2",
                          self.CLAIM_SLIDING)]
            for sel, claim, bound in parts:
                s = ok[sel]
                text = f"{claim}, within {bound:g}"
                if s.empty:
                    rows.append(C.row(self.name, df, variant, condition, text, "no angle of the sweep in this regime",
                                      None))
                    continue
                k = s["err"].idxmax()
                rows.append(C.row(self.name, df, variant, condition, text,
                                  f"max |error| {s.loc[k, 'err']:.2g} at {s.loc[k, 'angle_deg']:g} deg "
                                  f"({len(s)} angles, {s['angle_deg'].min():g}-{s['angle_deg'].max():g} deg)",
                                  bool(s["err"].max() <= bound)))
            if body == "fiber":
                stick, slide = ok[tan <= mu], ok[tan > mu]
                if len(stick) and len(slide):
                    threshold = math.degrees(math.atan(float(mu.iloc[0])))
                    rows.append(C.row(self.name, df, variant, condition,
                                      "the stick-slip threshold is atan mu",
                                      f"sticks up to {stick['angle_deg'].max():g} deg, slides from "
                                      f"{slide['angle_deg'].min():g} deg; atan mu = {threshold:.3f} deg",
                                      bool(stick["err"].max() <= self.CLAIM_SLIDING
                                           and slide["err"].max() <= self.CLAIM_SLIDING)))
        return pd.DataFrame(rows, columns=C.COLUMNS)
