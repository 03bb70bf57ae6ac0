"""``fabric-drum``: many fibers tumbling in a rotating drum, judged by statistics.

The paper's application (its Sec. 1: fabrics in a washing machine, likened to a ball mill; restitution
0.1 "because fabrics are very dissipative"). A tumbling bed is chaotic: two engines, or two time steps,
agree on a trajectory only up to a divergence time, so this benchmark measures time averages over the
steady state, each with its statistical error (:mod:`fiberdem.statistics`), and its cases are members of
an ensemble (``seed``): the study compares engines by the ensemble's means and confidence intervals
(:mod:`fiberdem.study.ensemble`).

Scene. A drum (:class:`fiberdem.scene.Drum`) of radius R = ``drum_radius`` centred at the origin,
turning counter-clockwise at omega = sqrt(Fr g / R) from the start, Fr = ``froude`` = omega^2 R / g;
gravity g along -y. ``n_fibers`` K straight fibers of ``n_particles`` M touching spheres each
(diameter d = L / M for the fiber's length L = ``fiber_length`` end to end, or the fiber's thickness
``fiber_diameter`` with the spheres overlapping (L - d) / (M - 1) apart; each sphere of mass
``fiber_mass`` / M), placed without overlap anywhere in the drum from ``seed``
(:func:`fiberdem.generate.add_fibers`), at rest; they fall, and the bed settles into its regime.
``model``: ``rigid`` (RF), ``flexible`` (CFF: bonds of stiffness EA / a, a the spacing) or ``bending``
(PFF: bonds and bending of stiffness EI = ``bending_stiffness`` in ``bending_model``'s formulation).
The fiber's length, mass, EA and EI stay fixed as M changes; with ``fiber_diameter`` its thickness
too (touching spheres make a fiber thinner as M grows, and the bed with it: at fixed K the spheres'
area falls as 1 / M), so that the observables can converge in M.

Contact law (Eq. 2-8, every contact: sphere-sphere between fibers, and the drum's wall). k_n from the
overlap of one sphere striking at the drum's speed scale sqrt(g R): k_n = m_p g R / (``max_overlap`` r)^2
(an undamped impact at that speed reaches ``max_overlap`` r); the normal dashpot from Eq. 6 with
``restitution`` and m_p; k_s = ``tangential_ratio`` k_n; one Coulomb ``friction`` mu for fiber-fiber
and fiber-wall contacts (the scene has one contact law); the end of a contact (``tensile``) and the
tangential contact's conventions (``lever_arm``, ``history``) unset take the engine's own.

Observables (each a time average over the steady state: the first ``settle_revolutions`` left out, then
the remaining start-up transient detected and cut (:func:`fiberdem.statistics.detect_equilibration`
lets a slow climb of the bed pass as correlation), its error from the series' correlation,
:func:`fiberdem.statistics.estimate`; dimensionless, so that
the same Fr reached with another g and omega gives the same values):

- ``bed_angle`` (rad): the angle of the bed's centre of mass about the drum's axis, from the bottom
  (-y), counter-clockwise positive (the wall drags the bed up the +x side);
- ``power``: the mean power the drum's wall puts in over M_bed g R omega, i.e. the wall's mean torque on
  the bed over M_bed g R. The wall's torque follows from the bed's angular momentum about the axis,
  dL/dt = T_wall + T_gravity (every other force is internal: pair forces, bonds and bending exert no
  net torque on the bed): its mean over the window [t0, t1] is (L(t1) - L(t0)) / (t1 - t0) - <T_gravity>,
  T_gravity = M_bed (x_c - c) x g, read from the recorded positions and velocities of any engine;
- ``kinetic_energy``: translational and rotational, over M_bed g R;
- ``contacts_per_sphere``: touching sphere pairs (overlap > 0, bonded neighbours and members of one
  rigid fiber excluded) times 2 over the spheres; the drum's wall not counted;
- ``above_axis``: the fraction of spheres above the drum's axis (centrifuging spheres are carried
  over the top);
- ``end_to_end``: the fibers' mean end-to-end distance over (M - 1) a (1 for a rigid fiber).

The energy balance. Over the window, the mean power in equals the mean power dissipated by the
dashpots and friction plus the change of the mechanical energy E (:meth:`fiberdem.scene.Scene.energy`)
over the window's length; in a steady state both boundary terms, (L(t1) - L(t0)) / T and
(E(t1) - E(t0)) / T, vanish as 1 / T while the errors of the means fall as 1 / sqrt(T). The
measured ``energy_drift`` and ``momentum_drift`` (each over the mean power, or the mean torque) say how
steady the window was; :meth:`FabricDrum.balance` checks them within their errors.

References. No exact trajectory exists; the exact statements are the balances above, the regime's
Froude number (the bed centrifuges only near and above Fr = 1: a sphere at the wall's top stays on it
when omega^2 R >= g) and Froude similarity (the dimensionless observables depend on Fr, not on g and
omega apart, when k_n keeps the overlap). ``references`` gives none per case; ``rel_error`` is empty.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.stats import t as t_dist

from .. import observables, physics, statistics
from ..errors import OutputError, ParameterError
from ..generate import add_fibers
from ..scene import BENDING_MODELS, ContactLaw, Scene
from . import CONVENTIONS, Benchmark, Param, _claims as C, steps_for

#: the fiber models: RF, CFF and PFF (the paper's rigid, completely flexible and partially flexible)
MODELS = ("rigid", "flexible", "bending")

#: the observables, in the order of the tables
OBSERVABLES = ("bed_angle", "power", "kinetic_energy", "contacts_per_sphere", "above_axis", "end_to_end")

#: the series whose start-up transient is detected after ``settle_revolutions`` (the steady window
#: starts after the latest): the bed's angle, its kinetic energy, the gravity's torque and the energy
SETTLING = ("bed_angle", "kinetic_energy", "torque_gravity", "E")

#: the records per revolution of the drum
RECORDS_PER_REVOLUTION = 100


class FabricDrum(Benchmark):
    name = "fabric-drum"
    title = "Fibers tumbling in a rotating drum: the bed's statistics (RF, CFF, PFF)"
    order = 14
    bench_case = None
    statistical = True
    #: the reference inputs: a short run of bending fibers (bonds, bending, contacts and the drum in one
    #: deck), which a test runs by hand in each engine
    reference_overrides = {"model": "bending", "n_fibers": 4, "revolutions": 0.5, "settle_revolutions": 0.0}
    params = (
        Param("model", "flexible", "", "rigid (RF), flexible (CFF) or bending (PFF)", str, choices=MODELS),
        Param("bending_model", "angle", "", "model = bending: the formulation (angle springs or beam bonds)", str,
              choices=BENDING_MODELS),
        Param("n_fibers", 12, "", "fibers in the drum K", int, low=1, high=10000),
        Param("n_particles", 6, "", "spheres per fiber M", int, low=2, high=1000),
        Param("fiber_length", 0.04, "m", "a fiber's length end to end L = M d", low=1e-5, high=10.0),
        Param("fiber_diameter", None, "m", "the fiber's thickness d; its M spheres then overlap, (L - d) / (M - 1) "
              "apart (a smooth fiber of the same shape at every M); unset: touching spheres, d = L / M", low=1e-6,
              high=1.0, optional=True),
        Param("fiber_mass", 2e-3, "kg", "a fiber's mass (each sphere fiber_mass / M)", low=1e-12, high=1e3),
        Param("axial_stiffness", 2000.0, "N", "EA of a flexible fiber (bond stiffness EA / d)", low=0.0, high=1e12,
              low_open=True),
        Param("bending_stiffness", 2e-5, "N m^2", "EI of a bending fiber", low=0.0, high=1e6, low_open=True),
        Param("drum_radius", 0.1, "m", "drum radius R", low=1e-4, high=100.0),
        Param("froude", 0.3, "", "Froude number Fr = omega^2 R / g (omega counter-clockwise)", low=0.0, high=100.0,
              low_open=True),
        Param("gravity", 9.81, "m/s^2", "gravitational acceleration g", low=0.0, high=1e4, low_open=True),
        Param("restitution", 0.1, "", "coefficient of restitution e (Eq. 6, particle mass; the paper's fabric: 0.1)",
              low=0.0, high=1.0, low_open=True),
        Param("friction", 0.5, "", "Coulomb coefficient mu of every contact (fiber-fiber and fiber-wall)", low=0.0,
              high=10.0, low_open=True),
        Param("tangential_ratio", 1.0, "", "k_s / k_n (the paper: 1)", low=0.0, high=10.0, low_open=True),
        Param("max_overlap", 0.01, "r", "the overlap of a sphere striking at sqrt(g R), a fraction of r (sets k_n)",
              low=1e-6, high=0.2),
        Param("revolutions", 4.0, "", "the run's length in revolutions of the drum", low=0.5, high=1e4),
        Param("settle_revolutions", 1.0, "", "the start-up left out of every time average before the transient's "
              "detection (the fall from the placement and the bed's first climb)", low=0.0, high=1e4),
        Param("seed", 0, "", "the seed of the fibers' placement (an ensemble's members differ by it)", int, low=0,
              high=2**31 - 1),
        Param("facets", None, "", "the drum's wall: 0 the exact circle, N >= 3 its N-gon; unset: the circle where "
              "the engine builds it, else a 96-gon", int, low=0, high=100000, optional=True),
        Param("facet_velocity", None, "", "a polygon's surface velocity: rigid or along-face; unset: the engine's own",
              str, choices=("rigid", "along-face"), optional=True),
        Param("tensile", None, "", "end of contact: tail or cutoff; unset: the engine's own", str,
              choices=("tail", "cutoff"), optional=True),
    ) + CONVENTIONS

    def engine_defaults(self, p, capabilities):
        kinds = tuple(capabilities.drum)
        if p["facets"] is None:
            p["facets"] = 0 if ("circle" in kinds or not kinds) else 96
        if p["facet_velocity"] is None and p["facets"]:
            own = [k.split("/")[1] for k in kinds if k.startswith("polygon/")]
            p["facet_velocity"] = own[0] if own else "rigid"

    # -- scales ---------------------------------------------------------------------------------------
    def diameter(self, p) -> float:
        """The spheres' diameter d: ``fiber_diameter``, else L / M (touching spheres)."""
        if p["fiber_diameter"] is not None:
            return p["fiber_diameter"]
        return p["fiber_length"] / p["n_particles"]

    def spacing(self, p) -> float:
        """The centre distance a of neighbours: (L - d) / (M - 1) (d when the spheres touch)."""
        if p["fiber_diameter"] is None:
            return self.diameter(p)
        return (p["fiber_length"] - p["fiber_diameter"]) / (p["n_particles"] - 1)

    def omega(self, p) -> float:
        """omega = sqrt(Fr g / R) (rad/s)."""
        return math.sqrt(p["froude"] * p["gravity"] / p["drum_radius"])

    def fill(self, p) -> float:
        """The spheres' area over the drum's: K M (d / 2)^2 / R^2."""
        return p["n_fibers"] * p["n_particles"] * (self.diameter(p) / 2) ** 2 / p["drum_radius"] ** 2

    def check(self, p):
        if p["model"] == "bending" and p["bending_model"] == "angle" and p["n_particles"] < 3:
            raise ParameterError("n_particles", p["n_particles"], "at least 3 for angle bending (or bending_model = "
                                 "'beam')")
        if p["fiber_diameter"] is not None:
            a, d, M = self.spacing(p), p["fiber_diameter"], p["n_particles"]
            if p["model"] == "rigid":
                raise ParameterError("fiber_diameter", d, "unset for model = 'rigid' (a rigid fiber's spheres touch, "
                                     "Eq. 9: d = L / M)")
            if not 0 < a <= d * (1 + 1e-12):
                raise ParameterError("n_particles", M, f"at least L / d = {p['fiber_length'] / d:.4g} spheres for a "
                                     f"fiber of thickness d = {d:g} m (neighbours (L - d) / (M - 1) = {a:.4g} m apart "
                                     f"must touch or overlap)")
            if 2 * a <= d:
                # only bonded neighbours are kept out of the contact law: spheres two apart would overlap
                raise ParameterError("n_particles", M, f"at most {math.ceil(2 * (p['fiber_length'] - d) / d) :d} "
                                     f"spheres for a fiber of thickness d = {d:g} m: spheres two apart ((L - d) / (M - 1) "
                                     f"= {a:.4g} m, twice that within d) would overlap, and only bonded neighbours are "
                                     "kept out of contact")
        if p["fiber_length"] >= 2 * p["drum_radius"]:
            raise ParameterError("fiber_length", p["fiber_length"], f"a fiber shorter than the drum's diameter "
                                 f"2 R = {2 * p['drum_radius']:g} m")
        if p["facets"]:
            # a sphere of radius r overlapping a face by delta = max_overlap r reaches along the wall over a
            # chord of 2 r sqrt(2 max_overlap); the native kernel keeps the contacts of two faces, so a face
            # must be longer than two such chords (facets = 100000 touched three at once at step 7546)
            r, R, N = self.diameter(p) / 2, p["drum_radius"], p["facets"]
            face, chord = 2 * R * math.sin(math.pi / N), 2 * r * math.sqrt(2 * p["max_overlap"])
            if face < 2 * chord:
                raise ParameterError("facets", N, f"faces longer than two contact chords 2 r sqrt(2 max_overlap) = "
                                     f"{chord:.3g} m (here {face:.3g} m: a sphere would touch three faces)",
                                     "use fewer facets or a smaller max_overlap")

    def contact_law(self, p) -> ContactLaw:
        r = self.diameter(p) / 2
        m = p["fiber_mass"] / p["n_particles"]
        kn = m * p["gravity"] * p["drum_radius"] / (p["max_overlap"] * r) ** 2
        return ContactLaw(stiffness=kn, damping=physics.damping_coefficient(kn, p["restitution"], m),
                          tangential_stiffness=p["tangential_ratio"] * kn, friction=p["friction"],
                          tensile=p["tensile"] or "tail", lever_arm=p["lever_arm"] or "radius",
                          history=p["history"] or "rotate")

    def build(self, p):
        d, M = self.diameter(p), p["n_particles"]
        scene = Scene(contact=self.contact_law(p), gravity=np.array([0.0, -p["gravity"]]))
        scene.add_drum((0.0, 0.0), p["drum_radius"], self.omega(p), facets=p["facets"] or 0,
                       facet_velocity=p["facet_velocity"] or "rigid")
        kind = "rigid" if p["model"] == "rigid" else "flexible"
        extra = {}
        if kind == "flexible":
            extra = dict(stiffness=p["axial_stiffness"] / self.spacing(p), spacing=self.spacing(p))
            if p["model"] == "bending":
                extra.update(bending_stiffness=p["bending_stiffness"], bending_model=p["bending_model"])
        add_fibers(scene, p["n_fibers"], M, d, p["fiber_mass"] / M, kind=kind, seed=p["seed"],
                   clearance=1e-3 * d, **extra)
        return scene

    def plan(self, scene, p):
        dt = scene.resolve_dt(dt=p["dt"], dt_fraction=p["dt_fraction"])
        revolution = 2 * math.pi / self.omega(p)
        every = max(1, int(revolution / RECORDS_PER_REVOLUTION / dt))
        return {"dt": dt, "steps": steps_for(p["revolutions"] * revolution, dt), "record_every": every}

    # -- observables ------------------------------------------------------------------------------------
    def series(self, result, scene, p) -> dict:
        """The observables' time series over every record (dimensionless; module docstring), with
        ``t`` (s), ``L`` (the bed's angular momentum about the axis over M g R, s) and ``E`` (the
        mechanical energy over M g R)."""
        sp = scene.spheres
        x, v, w = np.asarray(result.x), np.asarray(result.v), np.asarray(result.w)
        if len(result.t) < 8:
            raise OutputError(f"fabric-drum: {len(result.t)} records, too few for a time average (at least 8)")
        c = np.asarray(scene.drum.center, float)
        mass, inertia = sp.mass, sp.inertia
        total = float(mass.sum())
        g = float(p["gravity"])
        unit = total * g * p["drum_radius"]
        e = x - c
        com = (mass[None, :, None] * e).sum(1) / total
        L = (mass[None, :] * (e[..., 0] * v[..., 1] - e[..., 1] * v[..., 0])).sum(1) + (inertia[None, :] * w).sum(1)
        grav = np.asarray(scene.gravity, float)
        t_gravity = total * (com[:, 0] * grav[1] - com[:, 1] * grav[0])
        ke = observables.kinetic_energy(scene, result)
        energy = scene.energy(x, v, w, angle=result.angle)
        chord = (p["n_particles"] - 1) * self.spacing(p)
        return {
            "t": np.asarray(result.t, float),
            "bed_angle": np.arctan2(com[:, 0], -com[:, 1]),
            "torque_gravity": t_gravity / unit,
            "kinetic_energy": ke / unit,
            "contacts_per_sphere": observables.contacts_per_sphere(scene, result),
            "above_axis": (e[..., 1] > 0).mean(1),
            "end_to_end": observables.end_to_end(scene, result).mean(1) / chord,
            "L": L / unit,
            "E": energy / unit,
        }

    def measure(self, result, scene, p):
        """Each observable's :class:`fiberdem.statistics.Estimate` over the steady window, and the
        window's ``energy_drift`` and ``momentum_drift`` (module docstring)."""
        s = self.series(result, scene, p)
        # the steady state: the latest start detected on the bed's angle, its kinetic energy and the
        # gravity's torque (the bed falls from its placement, then climbs the wall); every window starts
        # there
        t = s["t"]
        first = int(np.searchsorted(t, p["settle_revolutions"] * 2 * math.pi / self.omega(p)))
        if len(t) - first < 2 * statistics.MIN_SAMPLES:
            raise ParameterError("revolutions", p["revolutions"], f"a run longer than settle_revolutions = "
                                 f"{p['settle_revolutions']:g} by enough for a time average ({len(t) - first} records "
                                 f"after it)")
        start = first + max(statistics.estimate(s[q][first:], name=q).start for q in SETTLING)
        span = float(t[-1] - t[start])
        if len(t) - start < 8 or span <= 0:
            raise OutputError(f"fabric-drum: {len(t) - start} records after the start-up transient (at record "
                              f"{start}), too few for a time average: run more revolutions")
        out = {q: _from(statistics.estimate(s[q][start:], discard=0), start)
               for q in ("bed_angle", "kinetic_energy", "contacts_per_sphere", "above_axis", "end_to_end")}
        # the wall's mean torque: the angular momentum's change over the window less the gravity's torque
        momentum = (s["L"][-1] - s["L"][start]) / span
        gravity = statistics.estimate(-s["torque_gravity"][start:], discard=0)
        out["power"] = _from(dataclasses.replace(gravity, mean=gravity.mean + momentum), start)
        scale = abs(out["power"].mean) or 1.0
        # the energy's change over the window in units of the power's, M g R omega
        energy = (s["E"][-1] - s["E"][start]) / (span * self.omega(p))
        out["energy_drift"] = float(energy / scale)
        out["momentum_drift"] = float(momentum / scale)
        return {q: out[q] for q in (*OBSERVABLES, "energy_drift", "momentum_drift")}

    def references(self, p):
        return {}, {}

    def claims(self, df):
        """On this benchmark's sweep table ``df``: each judged engine pair (:func:`pairs`) agrees on every
        observable, family-wise at :data:`FAMILY_LEVEL` (:func:`verdicts`); and each variant's energy
        balance closes within its statistical error (the ensemble of the members' ``energy_drift``
        contains zero at 95 %)."""
        return _claims(self, df)

    def rel_error(self, measured, reference, p):
        return {}


def _from(estimate, start: int):
    """``estimate`` of a window that starts at record ``start`` of the whole series."""
    return dataclasses.replace(estimate, start=estimate.start + start)


# -- ensembles and verdicts (the study's tables of this benchmark) ------------------------------------
#: the parameters that make two variants' cases the same drum and the same run (the conventions, the
#: integrator, the end of a contact, the drum's facets and the seed are what may differ)
SCENE_KEYS = ("model", "bending_model", "n_fibers", "n_particles", "fiber_length", "fiber_diameter", "fiber_mass",
              "axial_stiffness",
              "bending_stiffness", "drum_radius", "froude", "gravity", "restitution", "friction", "tangential_ratio",
              "max_overlap", "revolutions", "settle_revolutions", "dt_fraction")

#: the fraction of spheres above the axis that marks a ring on the wall (centrifuging: about one half)
RING = 0.45

#: the family-wise confidence of a claim over many observables (Bonferroni: each comparison at
#: 1 - (1 - FAMILY_LEVEL) / m for m comparisons)
FAMILY_LEVEL = 0.95


def _scene_keys(df):
    return [k for k in SCENE_KEYS if k in df.columns]


def ensembles(df):
    """One row per variant, drum (:data:`SCENE_KEYS`) and observable of a sweep table ``df`` (the
    rows with ``status == ok``): the ensemble over the members (the seeds) of the members' time
    averages (:func:`fiberdem.statistics.ensemble`): ``mean``, its ``error``, the 95 % interval
    (``low``, ``high``), ``members``, and ``member_error`` (the mean of the members' own statistical
    errors, which the ensemble's spread should match: sqrt(members) times ``error``)."""
    import pandas as pd

    keys = _scene_keys(df)
    ok = df[df["status"] == "ok"]
    rows = []
    for (variant, *scene, q), g in ok.groupby(["variant", *keys, "quantity"], sort=False, dropna=False):
        vals = g["measured"].to_numpy(float)
        row = {"variant": variant, "engine": g["engine"].iloc[0], **dict(zip(keys, scene)), "quantity": q,
               "members": len(vals), "mean": float(vals.mean()) if len(vals) else math.nan}
        if len(vals) >= 2:
            e = statistics.ensemble(vals, name=f"{variant} {q}")
            low, high = e.interval(0.95)
            row.update(error=e.error, low=low, high=high)
        else:
            row.update(error=math.nan, low=math.nan, high=math.nan)
        if "statistical_error" in g:
            row["member_error"] = float(g["statistical_error"].mean())
        rows.append(row)
    return pd.DataFrame(rows)


def pairs(variants) -> list[tuple[str, str]]:
    """The engine pairs a study judges: every external engine's variant against ``native`` and, where
    the sweep has it, against ``native-<engine>`` (native at that engine's conventions and drum); and
    every other native variant against ``native``."""
    variants = list(variants)
    out = []
    for v in variants:
        if v == "native":
            continue
        if "native" in variants:
            out.append((v, "native"))
        twin = f"native-{v}"
        if not v.startswith("native") and twin in variants:
            out.append((v, twin))
    return out


def verdicts(df, level: float = 0.95):
    """One row per judged pair (:func:`pairs`), drum and observable: the two ensembles' difference,
    its error, z, Welch's degrees of freedom and the verdict at ``level`` (per comparison), from
    :func:`ensembles` of the sweep table ``df``. Observables constant by construction (a rigid fiber's
    end-to-end distance) are left out."""
    import pandas as pd

    ens = ensembles(df)
    if ens.empty:
        return pd.DataFrame()
    keys = _scene_keys(df)
    rows = []
    for a, b in pairs(dict.fromkeys(ens["variant"])):
        A, B = ens[ens["variant"] == a], ens[ens["variant"] == b]
        m = A.merge(B, on=[*keys, "quantity"], suffixes=("_a", "_b"))
        for _, r in m.iterrows():
            if r.get("model") == "rigid" and r["quantity"] == "end_to_end":
                continue
            if not (r["members_a"] >= 2 and r["members_b"] >= 2):
                continue
            ea = statistics.Estimate(r["mean_a"], r["error_a"], 1.0, int(r["members_a"]), float(r["members_a"]), 0)
            eb = statistics.Estimate(r["mean_b"], r["error_b"], 1.0, int(r["members_b"]), float(r["members_b"]), 0)
            v = statistics.compare(ea, eb, level)
            rows.append({"variant": a, "against": b, **{k: r[k] for k in keys}, "quantity": r["quantity"],
                         "mean": r["mean_a"], "mean_against": r["mean_b"], "difference": v.difference,
                         "error": v.error, "z": v.z, "df": v.df, "consistent": v.consistent})
    return pd.DataFrame(rows)


def _claims(bench, df):
    import pandas as pd

    rows = []
    ok = df[df["status"] == "ok"]
    if ok.empty:
        return pd.DataFrame(rows, columns=C.COLUMNS)
    ver = verdicts(df)
    # one claim per pair and per value of the run's settings that the sweep varies (the time step of a
    # convergence sweep, ...): the fiber model is judged within the claim
    varying = [k for k in _scene_keys(df) if k != "model" and df[k].nunique(dropna=False) > 1]
    for a, b in pairs(dict.fromkeys(df["variant"])):
        v = ver[(ver["variant"] == a) & (ver["against"] == b)] if not ver.empty else ver
        if v.empty:
            rows.append(C.row(bench.name, df, a, f"against {b}", "the ensembles' means agree on every observable",
                              "fewer than two members on a side", None))
            continue
        for key, w in (v.groupby(varying, sort=True) if varying else [((), v)]):
            key = key if isinstance(key, tuple) else (key,)
            where = "".join(f", {k} = {x:g}" if isinstance(x, float) else f", {k} = {x}" for k, x in zip(varying, key))
            m = len(w)
            level = 1 - (1 - FAMILY_LEVEL) / m
            crit = w["df"].map(lambda dof: float(t_dist.ppf(0.5 + level / 2, dof)) if dof > 0 else math.inf)
            bad = w[w["z"].abs() > crit]
            worst = w.loc[w["z"].abs().idxmax()]
            rows.append(C.row(bench.name, df, a, f"against {b}{where}",
                              f"the ensembles' means agree on every observable ({m} comparisons, family-wise "
                              f"{FAMILY_LEVEL:.0%}: each at {level:.4f}, Bonferroni)",
                              f"{m - len(bad)} of {m} consistent; largest |z| {abs(worst['z']):.2f} "
                              f"({worst['quantity']}, {worst['model']}); {int((~w['consistent']).sum())} outside "
                              f"95 % each", bool(bad.empty)))
    # the regime against Fr (a sweep over froude): no ring on the wall below Fr = 1
    if "froude" in ok and ok["froude"].nunique() > 1:
        for variant, g in ok.groupby("variant", sort=False):
            a = g[g["quantity"] == "above_axis"]
            below = a[a["froude"] < 1.0]
            ring = a[a["measured"] >= RING]
            rows.append(C.row(bench.name, df, variant, f"Fr from {a['froude'].min():g} to {a['froude'].max():g}",
                              f"the bed centrifuges only near and above Fr = 1 (Mellmann 2001): no ring on the wall "
                              f"(a fraction above the axis >= {RING:g}) below Fr = 1",
                              f"largest fraction above the axis below Fr = 1: {below['measured'].max():.3g}; a ring at "
                              + (", ".join(f"Fr = {f:g} ({m})" for f, m in zip(ring["froude"], ring["model"]))
                                 if len(ring) else "no Fr of the sweep"),
                              bool((below["measured"] < RING).all()) if len(below) else None))
    # the energy balance: the mechanical energy's change over each member's steady window, over its power
    for variant, g in ok.groupby("variant", sort=False):
        d = g[g["quantity"] == "energy_drift"]["measured"].to_numpy(float)
        if len(d) < 2:
            continue
        e = statistics.ensemble(d, name=f"{variant} energy_drift")
        low, high = e.interval(0.95)
        p = g[g["quantity"] == "power"]
        rel = float((p["statistical_error"] / p["measured"].abs()).mean()) if len(p) else math.nan
        rows.append(C.row(bench.name, df, variant, "every drum of the sweep",
                          "energy balance: the mean power in equals the mean power dissipated (the energy's change "
                          "over the steady window within its 95 % interval of zero)",
                          f"energy change / (power x window) {e.mean:+.3g}, 95 % [{low:+.3g}, {high:+.3g}] "
                          f"({len(d)} members; the power's own error {rel:.2g})", bool(low <= 0.0 <= high)))
    return pd.DataFrame(rows, columns=C.COLUMNS)

