"""``incline``: a rigid fiber or a sphere released on a frictional inclined plane (Coulomb's law, Eq. 8).

Scene. The plane is the wall y = 0 (axis-aligned, normal +y, so that every engine's plane wall
serves) and gravity is tilted instead: g (sin a, -cos a) for the inclination ``angle_deg`` a, so
that +x is downhill. ``body = fiber``: a rigid fiber of ``n_particles`` spheres (diameter d, mass
m_p each, Eq. 9-11 corrected) lying along the slope (its axis along x); ``body = sphere``: one
sphere of diameter d and mass m_p (I = 2/5 m r^2). Each sphere starts at rest at its static normal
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
at 5/7 g sin a while tan a <= 7 mu / 2, else slides at g (sin a - mu cos a). ``slip``: while the
body sticks or rolls, the creep of a one-degree-of-freedom spring-block started unstretched
(:func:`fiberdem.analytic.stick_slip_creep`: 2F/K, or L/K + L (2F - L)/(2K (L - F)) when the
overshoot slips), with the fiber's load F = M g sin a on its n springs K = n k_s with the limit
L = mu M g cos a, and the rolling sphere's F = 2/7 m g sin a (the friction rolling needs) on
K = k_s with L = mu m g cos a; while it slides, the slip of the exact motion over the run,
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
from . import Benchmark, Param, steps_for


class Incline(Benchmark):
    name = "incline"
    title = "Fiber or sphere on a frictional incline vs Coulomb's law (Eq. 8)"
    order = 10
    bench_case = None
    #: the run in time constants 1/(zeta omega_n) of the normal contact (the fit takes its second half)
    RUN_TAUS = 60.0
    params = (
        Param("body", "fiber", "", "fiber (a rigid fiber along the slope: slides or sticks) or sphere "
              "(rolls or slides)", str, choices=("fiber", "sphere")),
        Param("angle_deg", 30.0, "deg", "inclination a of the plane", low=0.0, high=90.0, high_open=True),
        Param("friction", 0.5, "", "Coulomb coefficient mu (textiles: 0.3-1.5)", low=0.0, high=10.0, low_open=True),
        Param("n_particles", 5, "", "spheres in the fiber (body = fiber)", int, low=1),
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
    )

    # -- the scene --------------------------------------------------------------------------------
    def contact_law(self, p) -> ContactLaw:
        r = p["diameter"] / 2
        kn = p["particle_mass"] * p["gravity"] / (p["max_overlap"] * r)
        cn = physics.damping_coefficient(kn, p["restitution"], p["particle_mass"])
        return ContactLaw(stiffness=kn, damping=cn, tangential_stiffness=p["tangential_ratio"] * kn,
                          friction=p["friction"], tensile=p["tensile"] or "tail", sphere_sphere=False,
                          friction_limit=p["friction_limit"])

    def build(self, p):
        a = math.radians(p["angle_deg"])
        g = p["gravity"]
        law = self.contact_law(p)
        r = p["diameter"] / 2
        y = r - p["particle_mass"] * g * math.cos(a) / law.stiffness  # at the static overlap
        scene = Scene(gravity=(g * math.sin(a), -g * math.cos(a)), contact=law)
        if p["body"] == "sphere":
            scene.add_sphere((0.0, y), r, p["particle_mass"])
        else:
            scene.add_rigid_fiber((0.0, y), math.pi / 2, p["n_particles"], p["diameter"], p["particle_mass"])
        scene.add_wall((0.0, 0.0), (0.0, 1.0))
        return scene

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
        idx = scene.rigid_fibers[0].members if scene.rigid_fibers else np.array([0])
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
        n = p["n_particles"] if p["body"] == "fiber" else 1
        M = n * p["particle_mass"]
        share = 2.0 / 7.0 if p["body"] == "sphere" else 1.0
        return (share * M * g * math.sin(rad), p["friction"] * M * g * math.cos(rad), n * law.tangential_stiffness,
                share * M)

    def references(self, p):
        acc = analytic.incline_acceleration(p["angle_deg"], p["friction"], p["body"], p["gravity"])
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
