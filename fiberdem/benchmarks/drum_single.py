"""``drum-single``: one body in a rotating drum, against the exact references of a turning wall.

Scene. A drum (:class:`fiberdem.scene.Drum`) of radius R = ``drum_radius`` centred at the origin,
turning counter-clockwise at the constant ``angular_velocity`` omega; gravity g = ``gravity`` along
-y; angles about the axis from the bottom (-y), counter-clockwise positive (the wall at the bottom
moves towards +x and drags a body up the right side).

- ``body = sphere``: a solid sphere (diameter d, mass m_p, I = 2/5 m r^2) on the wall at the angle
  ``amplitude_deg`` theta_0, at rest in the lab and spinning at omega R / r, so that its contact point
  moves with the wall: it rolls without slipping and swings about the bottom.
- ``body = fiber``: a straight rigid fiber of ``n_particles`` spheres (the chord between its end
  spheres' centres L = (n - 1) d, both ends on the circle of radius R - r) at rest at its exact rest
  angle (or ``angle_deg`` when given), while the wall slides beneath both ends.

The drum's wall (``facets``): the exact circle where the engine builds it (native, LAMMPS), else its
regular N-gon of standing faces (LIGGGHTS: the surface moving at omega R along each face; YADE:
standing facets carrying the turning drum's velocity omega x (p - c); ``facet_velocity``), N =
:data:`POLYGON` by default, at a static overlap (:data:`POLYGON_OVERLAP`) that keeps the sphere off the
polygon's vertices; the references are the circle's, so a polygon's own error (below 1e-3 at N = 384)
is part of the error. Native runs the same polygon beside each facet engine.

Contact law (Eq. 2-8, the drum's wall through the scene's law). k_n = m_p g / (``max_overlap`` r):
the static overlap under one sphere's weight is ``max_overlap`` r (1e-3 on the circle); the normal dashpot from Eq. 6 with
``restitution`` and m_p (it damps the ringing of the start); k_s = ``tangential_ratio`` k_n, Coulomb
``friction`` mu, ``tensile``, ``friction_limit`` and the conventions ``lever_arm``, ``history``
(unset: the engine's own).

Observables and references (:mod:`fiberdem.analytic`, the drum section):

- sphere: ``period`` (s), from the zero crossings of theta(t) (at least 3): a pendulum of length
  (R - r)(1 + I / (m a^2)), a the lever arm, whatever omega: 4 K(sin^2(theta_0/2)) sqrt(l / g)
  (:func:`~fiberdem.analytic.drum_rolling_period`; ``reference`` with a = r, ``reference_discrete``
  on the centre's circle R - r + alpha, alpha the static overlap, with the convention's a = r - c alpha);
- fiber: ``rest_angle`` (rad), the angle of its centre of mass averaged over the second half of the
  run: the balance of gravity and kinetic friction at both ends with unequal normal forces
  (:func:`~fiberdem.analytic.drum_fiber_rest_angle`; ``reference_discrete`` with the friction at the
  convention's radius R - r + a).

- fiber, ``measure = threshold``: ``carry_threshold``, the Froude number Fr_c = omega^2 R_cm / g
  (R_cm the centre of mass's radius) above which static friction carries the fiber round with the
  wall, measured by bisection in omega (:meth:`DrumSingle.carry_threshold`): each run starts the
  fiber at the bottom turning rigidly with the wall and lasts ``cycles`` revolutions, the first cut
  as the start transient; it is carried when, over the others, both ends stay on the wall and the
  fiber's angular velocity Omega stays within the creep bound, 1 - Omega / omega <= :data:`CREEP_BOUND`
  alpha_max / R (alpha_max the larger end overlap over those revolutions). The reference:
  sqrt(1 + W^2) of the force and moment balance (:func:`~fiberdem.analytic.drum_carry_threshold_fiber`).

  The creep. A contact point at the lever arm r - c alpha of the convention lies (1 - c) alpha
  beyond the wall, so a fiber whose ends stick moves them at omega (R + (1 - c) alpha_i): both
  cannot match the wall's omega R, the more loaded end sticks and the fiber turns at
  omega R / (R + (1 - c) alpha_max), creeping back 2 pi (1 - c) alpha_max / R per revolution while
  the other end slides at its Coulomb limit (docs/drum.md: measured within 1-10 % of that, falling
  with the overlap and halved at c = 1/2). That end's force at its limit is an edge of the closed
  form's admissible tangential loads, which stay non-empty up to Fr_c: the creep does not move the
  threshold, it only sets the floor of the observable.

Errors. ``period`` relative to its reference; ``rest_angle`` in rad (absolute); ``carry_threshold``
relative to its reference.
"""

from __future__ import annotations

import math

import numpy as np

from .. import analytic, physics
from ..errors import OutputError, ParameterError
from ..run import make_plan
from ..run import run as run_plan
from ..scene import ContactLaw, Scene
from . import CONVENTIONS, Benchmark, Param, _claims as C, steps_for
from ._signal import period_from_zero_crossings

#: the inertia factor of a solid sphere, I = 2/5 m r^2
SPHERE = 0.4

#: the drum's polygon in an engine that builds no circle (LIGGGHTS, YADE): its period error against the
#: circle is below 1e-3 (native, the rolling sphere at 20 deg: 1.2e-3 at N = 96, 4.7e-4 at 384)
POLYGON = 384
#: the static overlap (of r) on a polygon by default: a concave vertex of the N-gon is touched past an
#: overlap of r (1 - cos 2 pi / N) (1.3e-4 r at N = 384), which the native engine does not search (its
#: polygon has faces only, as the facet engines' contacts are there); the check keeps twice that margin
POLYGON_OVERLAP = 5e-5
#: the static overlap (of r) of the carry threshold's runs by default: the creep floor (2 pi alpha / R
#: per revolution) falls with it, and the bisection's bias with it (docs/drum.md)
THRESHOLD_OVERLAP = 1e-4
#: a carried fiber's angular velocity lags the wall's by at most CREEP_BOUND alpha_max / R: the
#: kinematic creep of its stuck end, (1 - c) alpha / R <= alpha / R, plus the elastic change of that
#: end's spring as its load turns round: measured 1.5 to 2.1 alpha_max / R at Fr / Fr_c = 1.001 to 1.1
#: (native and LAMMPS, mu = 0.5, 5 spheres, 1e-3 and 1e-4 static overlap); below Fr_c the fiber slips
#: at the worst angle and the lag jumps: 6.4 at 0.997 Fr_c, 35 at 0.99, 207 at 0.97 (1e-4). Slipping
#: a little below Fr_c stays under the bound, so the bisection finds Fr_c from below, by a bias that
#: falls with the overlap (docs/drum.md: -1.7 % to -0.17 % at 1e-3, -0.34 % to -0.04 % at 1e-4)
CREEP_BOUND = 3.0
#: the bisection's largest Froude number tried before it stops (the bracket's upper end doubles from 2)
FROUDE_MAX = 256.0


class DrumSingle(Benchmark):
    name = "drum-single"
    title = "One body in a rotating drum vs the exact rolling period and rest angle"
    order = 13
    bench_case = None
    DT_FRACTION = 0.02
    params = (
        Param("body", "sphere", "", "sphere (rolls and swings) or fiber (a rigid fiber resting on the sliding wall)",
              str, choices=("sphere", "fiber")),
        Param("drum_radius", 0.1, "m", "drum radius R", low=1e-4, high=100.0),
        Param("diameter", 0.01, "m", "sphere diameter d", low=1e-6, high=1.0),
        Param("particle_mass", 0.01, "kg", "mass of one sphere m_p", low=1e-12, high=1e3),
        Param("n_particles", 5, "", "spheres in the fiber (body = fiber)", int, low=2, high=1000),
        Param("angular_velocity", 2.0, "rad/s", "drum angular velocity omega (counter-clockwise)", low=-1e4,
              high=1e4),
        Param("gravity", 9.81, "m/s^2", "gravitational acceleration g", low=0.0, high=1e4, low_open=True),
        Param("friction", 0.5, "", "Coulomb coefficient mu", low=0.0, high=10.0, low_open=True),
        Param("amplitude_deg", 3.0, "deg", "body = sphere: the starting angle theta_0 (the amplitude)", low=0.0,
              high=85.0, low_open=True),
        Param("angle_deg", None, "deg", "body = fiber: the starting angle; unset: its exact rest angle", low=-89.0,
              high=89.0, optional=True),
        Param("max_overlap", None, "r", "static overlap under one sphere's weight, a fraction of r; unset: 1e-3 on "
              f"the circle, {POLYGON_OVERLAP:g} on a polygon", low=1e-7, high=0.1, optional=True),
        Param("restitution", 0.5, "", "coefficient of restitution e (Eq. 6, particle mass)", low=0.0, high=1.0,
              low_open=True),
        Param("tangential_ratio", 1.0, "", "k_s / k_n (the paper: 1)", low=0.0, high=10.0, low_open=True),
        Param("tensile", None, "", "end of contact: tail or cutoff; unset: the engine's own", str,
              choices=("tail", "cutoff"), optional=True),
        Param("friction_limit", "absolute", "", "Coulomb limit: absolute (mu |F_n|) or compressive (mu max(F_n, 0))",
              str, choices=("absolute", "compressive")),
        Param("measure", "rest", "", "body = fiber: rest (its rest angle on the sliding wall) or threshold (the carry "
              "threshold Fr_c, by bisection in omega)", str, choices=("rest", "threshold")),
        Param("bracket", 2e-3, "", "measure = threshold: the bisection stops when its bracket in Fr is this narrow "
              "(relative)", low=1e-6, high=0.5),
        Param("cycles", 3.0, "", "sphere: the run in periods; fiber: in periods of its swing; threshold: each run in "
              "revolutions (the first one cut)", low=2.0, high=1e4),
        Param("facets", None, "", "the drum's wall: 0 the exact circle, N >= 3 its N-gon (Drum.facets); unset: the "
              f"circle where the engine builds it, else a {POLYGON}-gon", int, low=0, high=100000, optional=True),
        Param("facet_velocity", None, "", "a polygon's surface velocity: rigid (omega x (p - c)) or along-face "
              "(omega R); unset: the engine's own", str, choices=("rigid", "along-face"), optional=True),
    ) + CONVENTIONS

    def engine_defaults(self, p, capabilities):
        kinds = tuple(capabilities.drum)
        if p["facets"] is None:
            p["facets"] = 0 if ("circle" in kinds or not kinds) else POLYGON
        if p["facet_velocity"] is None and p["facets"]:
            own = [k.split("/")[1] for k in kinds if k.startswith("polygon/")]
            p["facet_velocity"] = own[0] if own else "rigid"


    # -- geometry and the law -------------------------------------------------------------------------
    def _radius(self, p) -> float:
        return p["diameter"] / 2

    def chord(self, p) -> float:
        """L (m): the chord between the fiber's end spheres' centres."""
        return (p["n_particles"] - 1) * p["diameter"]

    def check(self, p):
        R, r = p["drum_radius"], self._radius(p)
        if p["measure"] == "threshold":
            if p["body"] != "fiber":
                raise ParameterError("measure", p["measure"], "rest with body = sphere (the threshold is the fiber's)",
                                     "set body = fiber")
            if p["facets"]:
                raise ParameterError("facets", p["facets"], "0 (the exact circle) with measure = threshold (on a "
                                     "polygon the fiber's ends cross vertices higher than their overlap)",
                                     "run it where the engine builds the circle (native, LAMMPS)")
        if p["facets"]:
            load = p["n_particles"] / 2 if p["body"] == "fiber" else 1.0
            vertex = 1 - math.cos(2 * math.pi / p["facets"])
            if 2 * load * self.overlap(p) > vertex:
                raise ParameterError("max_overlap", self.overlap(p), f"a static overlap below half the "
                                     f"{p['facets']}-gon's vertex depth r (1 - cos(2 pi / N)) = {vertex:.3g} r over "
                                     f"the load {load:g} (its vertices are not searched)",
                                     "use a smaller max_overlap or fewer facets")
        if R <= 2 * r:
            raise ParameterError("drum_radius", R, f"a radius > d = {2 * r:g} m (the body inside the drum)")
        if p["body"] == "fiber":
            L = self.chord(p)
            if L >= 2 * (R - r):
                raise ParameterError("n_particles", p["n_particles"], f"a fiber shorter than the drum's inner "
                                     f"diameter 2 (R - r) = {2 * (R - r):g} m (here L = {L:g} m)")
            rest = p["angle_deg"] is None and p["measure"] == "rest"
            if rest and analytic.drum_fiber_rest_lengths(p["friction"], R, r) is not None:
                lo, hi = analytic.drum_fiber_rest_lengths(p["friction"], R, r)
                if not lo <= L <= hi:
                    raise ParameterError("n_particles", p["n_particles"], f"a fiber whose rest equilibrium exists "
                                         f"(L = (n - 1) d within {lo:.4g} to {hi:.4g} m; here {L:.4g} m)")

    def contact_law(self, p) -> ContactLaw:
        r, m = self._radius(p), p["particle_mass"]
        kn = m * p["gravity"] / (self.overlap(p) * r)
        cn = physics.damping_coefficient(kn, p["restitution"], m)
        return ContactLaw(stiffness=kn, damping=cn, tangential_stiffness=p["tangential_ratio"] * kn,
                          friction=p["friction"], tensile=p["tensile"] or "tail", sphere_sphere=False,
                          friction_limit=p["friction_limit"], lever_arm=p["lever_arm"] or "radius",
                          history=p["history"] or "rotate")

    def overlap(self, p) -> float:
        """The static overlap under one sphere's weight as a fraction of r (``max_overlap`` or its default)."""
        if p["max_overlap"] is not None:
            return p["max_overlap"]
        if p["measure"] == "threshold" and not p["facets"]:
            return THRESHOLD_OVERLAP
        return POLYGON_OVERLAP if p["facets"] else 1e-3

    def _static_overlap(self, p, load=1.0) -> float:
        """The overlap (m) under ``load`` times one sphere's weight."""
        return load * self.overlap(p) * self._radius(p)

    def _arm(self, p, overlap) -> float:
        """The lever arm a = r - c alpha (m) at the drum's wall under the law's convention."""
        c = physics.LEVER_ARMS[p["lever_arm"] or "radius"]
        return self._radius(p) - c[3] * overlap

    def rest_angle(self, p, arm=None) -> float:
        return analytic.drum_fiber_rest_angle(p["friction"], p["drum_radius"], self.chord(p), self._radius(p),
                                              lever_arm=arm)[0]

    def build(self, p):
        R, r, m = p["drum_radius"], self._radius(p), p["particle_mass"]
        scene = Scene(contact=self.contact_law(p), gravity=np.array([0.0, -p["gravity"]]))
        facets = p["facets"] or 0
        # a polygon: the wall at the angle a lies at R cos(pi/N) / cos(a - psi_k) from the axis, psi_k the
        # angle of the face's middle (face 0 at the bottom)
        inner = R * math.cos(math.pi / facets) if facets else R

        def wall_at(angle):
            if not facets:
                return R
            k = round(angle / (2 * math.pi / facets))
            return inner / math.cos(angle - 2 * math.pi * k / facets)

        if p["body"] == "sphere":
            th = math.radians(p["amplitude_deg"])
            rho = wall_at(th) - r + self._static_overlap(p, math.cos(th))
            scene.add_sphere((rho * math.sin(th), -rho * math.cos(th)), r, m)
            # rolling: the contact point moves with the wall, w a = omega R
            scene.spheres.angular_velocity[0] = p["angular_velocity"] * R / self._arm(p, self._static_overlap(p))
        else:
            n, L = p["n_particles"], self.chord(p)
            if p["angle_deg"] is not None:
                phi = math.radians(p["angle_deg"])
            else:  # the threshold's runs start at the bottom, where the wall needs no tangential force
                phi = 0.0 if p["measure"] == "threshold" else self.rest_angle(p)
            # a polygon: both ends on the inscribed circle (a gap of at most R (1 - cos(pi/N)) to a face)
            half = math.asin(L / (2 * (inner - r)))
            rcm = (inner - r) * math.cos(half)
            center = (rcm * math.sin(phi), -rcm * math.cos(phi))
            # the chord is perpendicular to the radius through its middle; the fiber's axis angle from +y
            # towards +x (Scene.add_rigid_fiber): the direction (cos phi, sin phi) is sin(a) = cos phi
            axis = math.atan2(math.cos(phi), math.sin(phi))
            # the threshold's runs: the fiber turning rigidly with the wall, its centre at omega z x x_cm
            if p["measure"] == "threshold":
                om = p["angular_velocity"]
                scene.add_rigid_fiber(center, axis, n, p["diameter"], m, velocity=(-om * center[1], om * center[0]),
                                      angular_velocity=om)
            else:
                scene.add_rigid_fiber(center, axis, n, p["diameter"], m)
        scene.add_drum((0.0, 0.0), R, p["angular_velocity"], facets=facets,
                       facet_velocity=p["facet_velocity"] or "rigid")
        return scene

    def period(self, p, arm=None) -> float:
        return analytic.drum_rolling_period(p["drum_radius"], self._radius(p), p["gravity"], SPHERE,
                                            math.radians(p["amplitude_deg"]), lever_arm=arm)

    def swing_period(self, p) -> float:
        R, r, L, n = p["drum_radius"], self._radius(p), self.chord(p), p["n_particles"]
        gyr = analytic.rigid_fiber_inertia(n, p["diameter"], p["particle_mass"]) / (n * p["particle_mass"])
        return analytic.drum_fiber_swing_period(p["friction"], R, L, r, p["gravity"], gyr)

    def plan(self, scene, p):
        dt = scene.resolve_dt(dt=p["dt"], dt_fraction=p["dt_fraction"])
        if p["body"] == "fiber" and p["measure"] == "threshold":
            # a probe below Fr = 1 cannot carry the fiber (carry_threshold skips it): it lasts no longer
            # than one at Fr = 1
            rev = 2 * math.pi / max(abs(p["angular_velocity"]), math.sqrt(p["gravity"] / self.center_radius(p)))
            return {"dt": dt, "steps": steps_for(p["cycles"] * rev, dt), "record_every": max(1, int(rev / dt / 400))}
        base = self.period(p) if p["body"] == "sphere" else self.swing_period(p)
        return {"dt": dt, "steps": steps_for(p["cycles"] * base, dt), "record_every": max(1, int(base / dt / 200))}

    # -- observables ------------------------------------------------------------------------------------
    def measure(self, result, scene, p):
        if p["body"] == "sphere":
            x = result.x[:, 0, :]
            theta = np.arctan2(x[:, 0], -x[:, 1])
            return {"period": period_from_zero_crossings(result.t, theta)}
        if p["measure"] == "threshold":
            return {"carry_threshold": self.carry_threshold(p, result)}
        idx = scene.rigid_fibers[0].members
        cm = result.x[:, idx, :].mean(1)
        phi = np.arctan2(cm[:, 0], -cm[:, 1])
        half = len(phi) // 2
        if len(phi) < 4:
            raise OutputError("too few records to average the rest angle")
        return {"rest_angle": float(phi[half:].mean())}

    # -- the carry threshold ----------------------------------------------------------------------------
    def center_radius(self, p) -> float:
        """R_cm (m): the radius of the fiber's centre of mass, both ends on the circle R - r."""
        return math.sqrt((p["drum_radius"] - self._radius(p)) ** 2 - self.chord(p) ** 2 / 4)

    def froude(self, p, omega) -> float:
        """Fr = omega^2 R_cm / g of :func:`~fiberdem.analytic.drum_carry_threshold_fiber`."""
        return omega * omega * self.center_radius(p) / p["gravity"]

    def carried(self, result, scene, p) -> tuple[bool, float]:
        """Whether the run's fiber was carried round (see the module docstring): ``(carried, lag)``,
        lag = max (1 - Omega / omega) R / alpha_max over the revolutions after the first (inf when an end
        left the wall)."""
        R, r, om = p["drum_radius"], self._radius(p), p["angular_velocity"]
        idx = scene.rigid_fibers[0].members
        keep = result.t >= 2 * math.pi / abs(om) * (1 - 1e-9)
        if keep.sum() < 4:
            raise OutputError("too few records after the first revolution to tell whether the fiber was carried")
        ends = result.x[keep][:, [idx[0], idx[-1]], :]
        delta = np.hypot(ends[..., 0], ends[..., 1]) + r - R
        if delta.min() <= 0.0:
            return False, math.inf
        lag = float((1.0 - result.w[keep][:, idx[0]] / om).max() * R / delta.max())
        return lag <= CREEP_BOUND, lag

    def carry_threshold(self, p, first) -> float:
        """Fr_c by bisection in omega: the first probe is the case's own run ``first`` (at
        ``angular_velocity``; ignored at Fr <= 1), the bracket's lower end Fr = 1 (below it the wall
        cannot hold the fiber at the top: N_1 + N_2 >= 0 there needs omega^2 R_cm >= g), its upper end
        doubling from Fr = 2 until a run carries the fiber; then omega halves the bracket until its
        width in Fr is ``bracket`` of its upper end. Returns the bracket's middle. Each run: the case's
        engine, integrator and conventions, the fiber started at the bottom turning with the wall."""
        eng = first.engine
        sign = 1.0 if p["angular_velocity"] > 0 else -1.0

        def probe(omega):
            q = dict(p, angular_velocity=sign * omega)
            scene = self.build(q)
            steps = self.plan(scene, q)
            plan = make_plan(scene, eng, dt=steps["dt"], steps=steps["steps"], record_every=steps["record_every"],
                             integrator=p["integrator"])
            return self.carried(run_plan(scene, eng, plan), scene, q)[0]

        to_omega = lambda fr: math.sqrt(fr * p["gravity"] / self.center_radius(p))  # noqa: E731
        lo, hi = 1.0, None
        fr0 = self.froude(p, p["angular_velocity"])
        if fr0 > 1.0:
            if self.carried(first, self.build(p), p)[0]:
                hi = fr0
            else:
                lo = fr0
        fr = 2.0
        while hi is None:
            if fr > lo:
                if probe(to_omega(fr)):
                    hi = fr
                else:
                    lo = fr
            fr *= 2.0
            if fr > FROUDE_MAX and hi is None:
                raise OutputError(f"the fiber was not carried up to Fr = {FROUDE_MAX:g}")
        w_lo, w_hi = to_omega(lo), to_omega(hi)
        while (hi - lo) / hi > p["bracket"]:
            mid = 0.5 * (w_lo + w_hi)
            if probe(mid):
                w_hi, hi = mid, self.froude(p, mid)
            else:
                w_lo, lo = mid, self.froude(p, mid)
        return 0.5 * (lo + hi)

    def carry_reference(self, p, arm=None) -> float:
        return analytic.drum_carry_threshold_fiber(p["friction"], p["drum_radius"], self.chord(p), self._radius(p),
                                                   lever_arm=arm)

    def references(self, p):
        static = self._static_overlap(p)
        if p["body"] == "sphere":
            # discrete: the centre's circle R - r + alpha (the static overlap), the lever arm r - c alpha
            discrete = analytic.drum_rolling_period(p["drum_radius"] + static, self._radius(p), p["gravity"], SPHERE,
                                                    math.radians(p["amplitude_deg"]), lever_arm=self._arm(p, static))
            return {"period": self.period(p)}, {"period": discrete}
        # each end carries about half the fiber's weight
        arm = self._arm(p, static * p["n_particles"] / 2)
        if p["measure"] == "threshold":
            # at the worst angle phi* = pi/2 + atan(1/W) each end presses with about half of
            # m g (Fr_c + cos phi*) = m g (Fr_c - 1 / Fr_c) (sin(atan(1/W)) = 1 / Fr_c)
            fr = self.carry_reference(p)
            arm = self._arm(p, static * p["n_particles"] / 2 * (fr - 1 / fr))
            return {"carry_threshold": self.carry_reference(p)}, {"carry_threshold": self.carry_reference(p, arm)}
        return {"rest_angle": self.rest_angle(p)}, {"rest_angle": self.rest_angle(p, arm)}

    def rel_error(self, measured, reference, p):
        if "period" in measured:
            return {"period": (measured["period"] - reference["period"]) / reference["period"]}
        if "carry_threshold" in measured:
            q = "carry_threshold"
            return {q: (measured[q] - reference[q]) / reference[q]}
        return {"rest_angle": measured["rest_angle"] - reference["rest_angle"]}

    def motion_scale(self, quantity, p, reference):
        """As :meth:`rel_error`: the period on its reference, the rest angle in rad."""
        if quantity == "rest_angle":
            return 1.0, "rad"
        if quantity == "carry_threshold":
            return abs(reference), "of the reference Fr_c"
        return abs(reference), "of the reference period"

    # -- claims ------------------------------------------------------------------------------------------
    def _polygon_claim(self, df, variant, g):
        """The rest angle on an N-gon: within :data:`CLAIM_POLYGON` rad of native on the same polygon at
        the same conventions (the variant of ``df`` whose engine is native and whose facets, facet
        velocity and conventions are the same), its own error against the circle's balance stated."""
        key = ["facets", "facet_velocity", "lever_arm", "history"]
        q = g[(g["status"] == "ok") & (g["quantity"] == "rest_angle")]
        n_gon = int(q["facets"].iloc[0]) if len(q) else int(g["facets"].max())
        own = (f"its own error against the circle up to {q['rel_error'].abs().max():.2g} rad" if len(q)
               else "no case")
        if len(q) and q["engine"].iloc[0] == "native":
            return C.row(self.name, df, variant, f"body = fiber, {n_gon}-gon",
                         "rest angle on the polygon: the facet engines' reference", own, None)
        same = df[(df["engine"] == "native") & (df["status"] == "ok") & (df["quantity"] == "rest_angle")]
        for k in key:
            same = same[same[k] == q[k].iloc[0]] if len(q) else same.iloc[0:0]
        pair = q.merge(same, on=["friction", "n_particles"], suffixes=("", "_native"))
        diff = float((pair["measured"] - pair["measured_native"]).abs().max()) if len(pair) else None
        claim = f"rest angle on the {n_gon}-gon within {self.CLAIM_POLYGON:g} rad of native on the same polygon"
        text = f"max |difference| {diff:.2g} rad ({len(pair)} cases); {own}" if diff is not None else "no native pair"
        return C.row(self.name, df, variant, f"body = fiber, {n_gon}-gon", claim, text,
                     None if diff is None else bool(diff <= self.CLAIM_POLYGON))

    #: acceptance: the rolling period within 1e-3 of the exact one, the rest angle within 1e-3 rad (at
    #: 0.1 % static overlap; measured 6e-5 and 6.3e-5 rad), and the period the same at every omega
    CLAIM_PERIOD = 1e-3
    CLAIM_ANGLE = 1e-3
    CLAIM_OMEGA = 1e-6
    #: a facet engine's rest angle on its polygon against native's on the same polygon (LIGGGHTS 384-gon,
    #: 1e-5 static overlap: measured 3.5e-7 rad, not round-off: the fiber starts in contact with the
    #: sliding wall, where LIGGGHTS' set-up force evaluation and native's first step treat the shear
    #: history differently (tests/test_drum.py, one sphere); the polygon's own error: up to 3.4e-3 rad)
    CLAIM_POLYGON = 1e-6
    #: acceptance: the carry threshold within 1 % of the closed form (measured at 1e-4 static overlap:
    #: -3.4e-3 to -3.6e-4, native and LAMMPS alike)
    CLAIM_THRESHOLD = 1e-2

    def claims(self, df):
        """The drum's exact references, on this benchmark's sweep table ``df`` (one row per claim and
        variant; :mod:`fiberdem.benchmarks._claims`): the rolling period within :data:`CLAIM_PERIOD` of
        the exact one; the same period at every omega (its spread over omega at each R within
        :data:`CLAIM_OMEGA`); the fiber's rest angle within :data:`CLAIM_ANGLE` rad; its carry threshold
        within :data:`CLAIM_THRESHOLD` of the closed form (the sweep whose rows measure it)."""
        import pandas as pd

        rows = []
        for variant, cond, g in C.groups(df, ("body",)):
            ok = g[g["status"] == "ok"]
            body = cond["body"]
            if body == "sphere":
                q = ok[ok["quantity"] == "period"]
                claim = f"rolling period within {self.CLAIM_PERIOD:g} of 4 K sqrt((R - r)(1 + 2/5) / g)"
                worst = float(q["rel_error"].abs().max()) if len(q) else None
                rows.append(C.row(self.name, df, variant, "body = sphere", claim,
                                  f"max |error| {worst:.2g} ({len(q)} cases)" if worst is not None else "no case",
                                  None if worst is None else bool(worst <= self.CLAIM_PERIOD)))
                spread = [float((h["measured"].max() - h["measured"].min()) / h["measured"].mean())
                          for _, h in q.groupby("drum_radius") if h["angular_velocity"].nunique() > 1]
                rows.append(C.row(self.name, df, variant, "body = sphere",
                                  f"the period does not depend on omega (spread within {self.CLAIM_OMEGA:g})",
                                  f"largest spread {max(spread):.2g}" if spread else "one omega per radius",
                                  bool(max(spread) <= self.CLAIM_OMEGA) if spread else None))
            elif "measure" in g and (g["measure"] == "threshold").any():
                q = ok[ok["quantity"] == "carry_threshold"]
                claim = f"carry threshold Fr_c within {self.CLAIM_THRESHOLD:.0%} of sqrt(1 + W^2) (bisection in omega)"
                worst = float(q["rel_error"].abs().max()) if len(q) else None
                rows.append(C.row(self.name, df, variant, "body = fiber", claim,
                                  f"max |error| {worst:.2g} ({len(q)} cases)" if worst is not None else "no case",
                                  None if worst is None else bool(worst <= self.CLAIM_THRESHOLD)))
            elif "facets" in g and (g["facets"].fillna(0) > 0).any():
                rows.append(self._polygon_claim(df, variant, g))
            else:
                q = ok[ok["quantity"] == "rest_angle"]
                claim = f"rest angle within {self.CLAIM_ANGLE:g} rad of the force and moment balance"
                worst = float(q["rel_error"].abs().max()) if len(q) else None
                rows.append(C.row(self.name, df, variant, "body = fiber", claim,
                                  f"max |error| {worst:.2g} rad ({len(q)} cases)" if worst is not None else "no case",
                                  None if worst is None else bool(worst <= self.CLAIM_ANGLE)))
        return pd.DataFrame(rows, columns=C.COLUMNS)
