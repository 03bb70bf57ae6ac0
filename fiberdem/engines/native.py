"""The native engine: runs a :class:`~fiberdem.scene.Scene` with compiled (numba) kernels.

Contract of :meth:`run`: the scene is validated and its arrays copied (the scene is not changed);
``steps`` steps of ``dt`` are taken with the chosen integrator; the state is recorded every
``record_every`` steps; the run stops with :class:`~fiberdem.errors.InstabilityError` (giving the dt
used and a stable one) as soon as the state is non-finite or the energy grows without bound, so a
result never holds a NaN. A scene computes only what it holds: no contact search without a contact
law or anything to touch, no gravity term without gravity, no tangential history when frictionless,
and each rigid fiber is integrated as one body.
"""

from __future__ import annotations

import math
import time

import numba
import numpy as np

from .. import __version__, interrupt, physics
from ..errors import EngineError, InstabilityError
from ..scene import Scene
from . import _kernels as K
from . import _numba_cache
from .base import INTEGRATORS, Capabilities, Engine, RunResult

NAME = "native"
default_integrator = "symplectic-euler"
#: the end-of-contact convention this engine applies when a benchmark leaves it open
default_tensile = "tail"
supported_integrators = INTEGRATORS

#: Energy growth, in units of the scene's energy scale, that counts as "without bound".
ENERGY_GROWTH = 10.0

#: The strain of every spring in the energy floor of the instability check (:meth:`_State.rest_energy_scale`):
#: far above round-off (1e-16) and far below any motion a run is made to resolve.
REST_STRAIN = 1e-6

#: Tangential history slots per sphere for its frictional contacts with higher-numbered spheres;
#: a run in which one more contact begins stops with an EngineError naming the sphere (equal
#: spheres in a plane touch at most 6 others).
HISTORY_SLOTS = 8

#: Skin of the sphere-sphere neighbour list, as a fraction of the smallest radius (0: the list is
#: rebuilt by sort and sweep at every step that anything moved).
NEIGHBOR_SKIN = K.NEIGHBOR_SKIN


#: The most threads a run may take: numba's NUMBA_NUM_THREADS, read when numba starts (the cores of
#: the machine unless the environment sets it).
MAX_THREADS = int(numba.config.NUMBA_NUM_THREADS)


class Native(Engine):
    """The native engine under the engine contract (:mod:`fiberdem.engines.base`): every scene
    feature, bending in both formulations (angle and beam), both integrators; it runs in this
    process (no run folder, no time limit)."""

    @staticmethod
    def _threads(value) -> int:
        """The engine option ``threads``: an integer from 1 to :data:`MAX_THREADS`."""
        threads = int(float(value))
        if threads != float(value) or not 1 <= threads <= MAX_THREADS:
            raise ValueError(value)
        return threads

    @staticmethod
    def _convention(c) -> dict:
        """The kernels' numbers of the contact law's tangential convention: the lever-arm coefficients
        (:data:`fiberdem.physics.LEVER_ARMS`) and the history turn (:data:`~fiberdem.physics.HISTORY_TURNS`)."""
        arms = physics.LEVER_ARMS[c.lever_arm if c is not None else "radius"]
        return dict(arm_pair_velocity=float(arms[0]), arm_pair_torque=float(arms[1]), arm_wall_velocity=float(arms[2]),
                    arm_wall_torque=float(arms[3]), arm_drum_velocity=float(arms[4]), arm_drum_torque=float(arms[5]),
                    history_turn=int(physics.HISTORY_TURNS[c.history if c is not None else "rotate"]))

    @staticmethod
    def _drum(drum) -> dict:
        """The kernels' numbers of the scene's drum (:class:`fiberdem.scene.Drum`; none: drum = False)."""
        if drum is None:
            return dict(drum=False, drum_x=0.0, drum_y=0.0, drum_radius=0.0, drum_omega=0.0, drum_ramp=0.0,
                        drum_facets=0, drum_along_face=False)
        return dict(drum=True, drum_x=float(drum.center[0]), drum_y=float(drum.center[1]),
                    drum_radius=float(drum.radius),
                    drum_omega=float(drum.angular_velocity), drum_ramp=float(drum.ramp_time),
                    drum_facets=int(drum.facets), drum_along_face=bool(drum.facet_velocity == "along-face"))

    @staticmethod
    def _bending_model(scene: Scene):
        """The bending springs of ``scene`` as the kernels' :class:`~fiberdem.engines._kernels.BendingModel`
        (with a copy of the spheres' orientations: the beam bonds' state)."""
        an, bm, pl, sp = scene.bending.angles, scene.bending.beams, scene.point_loads, scene.spheres
        turns = (~sp.fixed | sp.pinned) & (scene.body_of() < 0)
        return K.BendingModel(K.AngleSprings(i=an.i.astype(np.int64), j=an.j.astype(np.int64), k=an.k.astype(np.int64),
                                             stiffness=an.stiffness.astype(float).copy(),
                                             rest_angle=an.rest_angle.astype(float).copy()),
                              beams=K.BeamBonds(i=bm.i.astype(np.int64), j=bm.j.astype(np.int64),
                                                bending=bm.bending.astype(float).copy(),
                                                shear=bm.shear.astype(float).copy(),
                                                length=bm.length.astype(float).copy(),
                                                rest_direction=bm.rest_direction.astype(float).copy()),
                              angle=sp.angle.astype(float).copy(), turns=turns,
                              pinned=np.flatnonzero(sp.pinned).astype(np.int64),
                              load_sphere=pl.sphere.astype(np.int64), load_force=pl.force.astype(float).reshape(-1, 2),
                              drag=float(scene.drag), angle_records=np.zeros((1, sp.n)))

    @staticmethod
    def _chain_runs(bi: np.ndarray, bj: np.ndarray) -> np.ndarray:
        """(n_runs, 3) int [first sphere, first bond, n bonds] of the maximal runs of consecutive chain
        bonds (bond k joins bi[k] to bi[k] + 1 and bi[k] = bi[k-1] + 1 within a run), in bond order;
        a (0, 3) array when some bond does not join i to i + 1 (no chain path)."""
        if len(bi) == 0 or np.any(bj != bi + 1):
            return np.zeros((0, 3), np.int64)
        first = np.flatnonzero(np.r_[True, bi[1:] != bi[:-1] + 1])
        count = np.diff(np.r_[first, len(bi)])
        return np.ascontiguousarray(np.stack([bi[first], first, count], 1), dtype=np.int64)

    @staticmethod
    def _run_checked(scene: Scene, dt: float, steps: int, integrator: str, record_every: int,
                     threads: int = 1) -> RunResult:
        """The stepping of a run whose arguments :meth:`Engine.prepare` checked; ``threads`` numba threads
        in the sphere-sphere contact loop (numba's thread count is put back after the run)."""
        t_start = time.perf_counter()
        s = _State(scene, threads)
        kernel, runs = s.kernel(scene)
        before = numba.get_num_threads() if threads > 1 else 0  # one thread starts no threading layer
        if threads > 1:
            numba.set_num_threads(threads)
        try:
            with _numba_cache.announce_compilation(kernel):
                status, step, records, loop_s = Native._step(s, kernel, runs, float(dt), int(steps), integrator,
                                                             int(record_every))
        finally:
            if threads > 1:
                numba.set_num_threads(before)
        if status == K.STATUS_HISTORY_FULL:
            raise Native._history_full(s, scene, int(s.counters[K.HISTORY_FULL]) - 1, int(step))
        if status != K.STATUS_OK:
            reason = "non-finite state" if status == K.STATUS_NONFINITE else (
                f"energy grew by more than {ENERGY_GROWTH:g} times its scale")
            limit = scene.stable_dt()
            stable = limit if dt > limit else 0.5 * dt
            raise InstabilityError(float(dt), 0.9 * stable if dt > limit else stable, int(step), reason)
        if record_every > 0:
            t = np.arange(len(records.position)) * record_every * dt
        else:
            t = np.array([0.0, steps * dt])
        law = s.model.law
        return RunResult(
            engine=NAME, engine_version=ENGINE.version(), integrator=integrator, dt=float(dt), steps=int(steps),
            t=t, x=records.position, v=records.velocity, w=records.spin, wall_s=time.perf_counter() - t_start,
            loop_s=loop_s,
            counters={"contact_searches": int(s.counters[K.FORCE_EVALUATIONS]),
                      "contact_evaluations": int(s.counters[K.CONTACTS_EVALUATED]),
                      "neighbor_builds": int(s.counters[K.NEIGHBOUR_BUILDS]), "kernel": kernel, "threads": int(threads),
                      "contacts_enabled": bool(law.contacts), "gravity_enabled": bool(law.gravity),
                      "rigid_bodies": len(scene.rigid_fibers)},
            angle=None if s.bending is None else s.bending.angle_records,
        )

    @staticmethod
    def _history_full(s: _State, scene: Scene, i: int, step: int) -> EngineError:
        """The error of a run stopped because sphere ``i`` had more frictional sphere-sphere contacts
        than its tangential history slots (the contacts touching it at that step, counted here)."""
        x, r = s.model.spheres.position, s.model.spheres.radius
        if i < -1:  # the drum's slots (the kernel's -(1 + i) - 1)
            return EngineError(NAME,
                               f"sphere {-i - 2} touched three faces of the drum's {scene.drum.facets}-gon at step "
                               f"{step} (a sphere keeps the tangential histories of two): its overlap is too large for "
                               "faces this short; use fewer facets or a stiffer contact")
        d = np.hypot(*(x - x[i]).T)
        body = scene.body_of()
        bonded = set(scene.bonds.j[scene.bonds.i == i].tolist()) | set(scene.bonds.i[scene.bonds.j == i].tolist())
        touching = [j for j in range(i + 1, len(r)) if d[j] < r[i] + r[j] and j not in bonded
                    and (body[i] < 0 or body[j] != body[i])]
        slots = s.model.law.history_slots
        return EngineError(NAME, f"sphere {i} touched {len(touching)} higher-numbered spheres at step {step} "
                           f"(spheres {', '.join(map(str, touching[:12]))}), more frictional contacts than the {slots} "
                           "tangential history slots a sphere keeps for them (native.HISTORY_SLOTS); a contact "
                           "without its history would silently lose its tangential spring: raise "
                           "native.HISTORY_SLOTS or make the packing less dense")

    @staticmethod
    def _step(s: _State, kernel: str, runs, dt: float, steps: int, integrator: str, record_every: int):
        """The energy bound and the records, then the stepping kernel; (status, step, records, loop_s)."""
        n = len(s.model.spheres.mass)
        n_rec = (steps // record_every + 1) if record_every > 0 else 2
        records = K.Records(position=np.zeros((n_rec, n, 2)), velocity=np.zeros((n_rec, n, 2)),
                            spin=np.zeros((n_rec, n)))
        stepping = K.Stepping(dt=dt, steps=steps,
                              integrator=K.SYMPLECTIC_EULER if integrator == "symplectic-euler" else K.VELOCITY_VERLET,
                              record_every=record_every, check_every=int(max(1, min(1000, steps // 10 or 1))),
                              energy_start=float(s.energy()), energy_scale=float(s.energy_scale()),
                              energy_growth=float(ENERGY_GROWTH))
        if record_every == 0:  # record 0 = initial state, record 1 = final state (the kernel's only record)
            sp = s.model.spheres
            records.position[0], records.velocity[0], records.spin[0] = sp.position, sp.velocity, sp.spin
            into = K.Records(records.position[-1:], records.velocity[-1:], records.spin[-1:])
        else:
            into = records
        t_loop = time.perf_counter()
        with interrupt.compiled_call():  # SIGTERM stops the process during the kernel too
            if kernel == "chain":
                status, step = K.run_chain(s.model, runs, s.contacts, stepping, into, s.counters)
            elif kernel == "rigid":
                status, step = K.run_rigid(s.model, stepping, into, s.counters)
            elif kernel == "bending":
                angles = np.zeros((n_rec, n))
                angles[0] = s.bending.angle
                s.bending = s.bending._replace(angle_records=angles if record_every else angles[-1:])
                status, step = K.run_bending(s.model, s.bending, s.contacts, s.loads, stepping, into, s.counters)
                s.bending = s.bending._replace(angle_records=angles)
            else:
                status, step = K.run_general(s.model, s.contacts, s.loads, stepping, into, s.counters)
        return status, step, records, time.perf_counter() - t_loop

    name = NAME
    install = "pip install -e . (the fiberdem package itself)"
    capabilities = Capabilities(integrators=INTEGRATORS, bond_damping=True, friction=True, walls="any",
                                bonds_with_contacts=True, rigid_fibers=True, free_inertia=("any",),
                                bending=("angle", "beam"), point_loads=True, drag=True)
    default_integrator = default_integrator
    default_tensile = default_tensile
    style = {"color": "C0", "marker": "o", "label": "native"}
    #: threads of the sphere-sphere contact loop (``--option threads=2``; 1 by default and in the
    #: study): the same bits whatever the number (:func:`~fiberdem.engines._kernels._sphere_pairs_threads`)
    options = {"threads": (_threads, f"an integer from 1 to {MAX_THREADS} (numba threads; NUMBA_NUM_THREADS "
                                     f"= {MAX_THREADS} in this process)")}

    def available(self) -> bool:
        return True

    def version(self) -> str:
        import numba

        return f"fiberdem-native {__version__} (numba {numba.__version__})"

    def run_checked(self, scene, *, dt, steps, integrator, record_every, run_dir=None, keep_run=None,
                    time_limit=None, **options) -> RunResult:
        """:meth:`run`'s stepping (``run_dir``, ``keep_run`` and ``time_limit`` do not apply: no files,
        no child)."""
        return Native._run_checked(scene, dt, steps, integrator, record_every, int(options.get("threads", 1)))


ENGINE = Native()

#: the module-level names other modules call: the engine's methods
run = ENGINE.run


class _State:
    """The scene as the structured values the kernels take (:mod:`fiberdem.engines._kernels`:
    copies, the scene is never modified)."""

    def __init__(self, scene: Scene, threads: int = 1):
        sp = scene.spheres
        n = sp.n
        body = scene.body_of()
        nr = len(scene.rigid_fibers)
        position = sp.position.astype(float).copy()
        offset = np.zeros((n, 2))
        bodies = K.Bodies(position=np.zeros((nr, 2)), velocity=np.zeros((nr, 2)), angle=np.zeros(nr),
                          spin=np.zeros(nr), mass=np.zeros(nr), inertia=np.zeros(nr))
        for b, fib in enumerate(scene.rigid_fibers):
            bodies.position[b] = fib.center(sp)
            bodies.velocity[b] = fib.velocity
            bodies.spin[b] = fib.angular_velocity
            bodies.mass[b] = fib.mass(sp)
            bodies.inertia[b] = fib.inertia(sp)
            offset[fib.members] = position[fib.members] - bodies.position[b]
        spheres = K.Spheres(position=position, velocity=sp.velocity.astype(float).copy(),
                            spin=sp.angular_velocity.astype(float).copy(), radius=sp.radius.astype(float).copy(),
                            mass=sp.mass.astype(float).copy(), inertia=sp.inertia.astype(float).copy(),
                            free=(~sp.fixed) & (body < 0), body=body, offset=offset)
        bd = scene.bonds
        bonds = K.Bonds(i=bd.i.astype(np.int64), j=bd.j.astype(np.int64),
                        stiffness=bd.stiffness.astype(float).copy(), rest_length=bd.rest_length.astype(float).copy(),
                        damping=bd.damping.astype(float).copy())
        nw = len(scene.walls)
        walls = K.Walls(point=np.array([w.point for w in scene.walls], float).reshape(nw, 2),
                        normal=np.array([w.normal for w in scene.walls], float).reshape(nw, 2))
        c = scene.contact
        use_contacts = bool(scene.needs_contacts)
        g = scene.gravity
        use_gravity = g is not None and bool(np.any(np.asarray(g) != 0))
        use_tangential = bool(use_contacts and not c.frictionless)
        history_slots = HISTORY_SLOTS if (use_tangential and c.sphere_sphere) else 0
        law = K.Law(contacts=use_contacts, gravity=use_gravity, tangential=use_tangential,
                    sphere_sphere=bool(use_contacts and c.sphere_sphere),
                    cutoff=bool(c is not None and c.tensile == "cutoff"),
                    stiffness=float(c.stiffness) if c else 0.0, damping=float(c.damping) if c else 0.0,
                    tangential_stiffness=float(c.tangential_stiffness) if c else 0.0,
                    friction=float(c.friction) if c else 0.0,
                    gravity_x=float(g[0]) if use_gravity else 0.0, gravity_y=float(g[1]) if use_gravity else 0.0,
                    history_slots=int(history_slots),
                    friction_compressive=bool(c is not None and c.friction_limit == "compressive"),
                    **Native._convention(c), **Native._drum(scene.drum), threads=int(threads))
        self.model = K.Model(spheres, bodies, bonds, walls, law)
        # bonded partners never touch: CSR exclusion lists
        partners = [[] for _ in range(n)]
        for i, j in zip(bonds.i, bonds.j):
            partners[i].append(j)
            partners[j].append(i)
        excluded_ptr = np.zeros(n + 1, np.int64)
        excluded_ptr[1:] = np.cumsum([len(p) for p in partners])
        skin = float(NEIGHBOR_SKIN * spheres.radius.min()) if n else 0.0
        self.contacts = K.Contacts(
            excluded_ptr=excluded_ptr, excluded=np.array([j for p in partners for j in p], np.int64), skin=skin,
            wall_spring=np.zeros((n, nw)), pair_partner=-np.ones((n, max(history_slots, 1)), np.int64),
            pair_spring=np.zeros((n, max(history_slots, 1))), pair_normal=np.zeros((n, max(history_slots, 1), 2)),
            drum_spring=np.zeros((n, 2)), drum_face=-np.ones((n, 2), np.int64))
        self.loads = K.Loads(force=np.zeros((n, 2)), torque=np.zeros(n), body_force=np.zeros((nr, 2)),
                             body_torque=np.zeros(nr))
        self.counters = np.zeros(K.N_COUNTERS, np.int64)
        self.bending = Native._bending_model(scene) if (scene.bending.n or scene.point_loads.n or scene.drag) else None

    def energy(self) -> float:
        if self.bending is not None:
            return K.energy(self.model) + K.bending_energy(self.model.spheres.position, self.bending)
        return K.energy(self.model)

    def energy_scale(self) -> float:
        """A scale of the scene's energy (J): kinetic plus elastic energy at the start, plus the work
        gravity could do across the scene's extent."""
        scale = abs(self.energy())
        sp, law = self.model.spheres, self.model.law
        if law.gravity:
            extent = float(np.ptp(sp.position, axis=0).max() + 2 * sp.radius.max())
            g = math.hypot(law.gravity_x, law.gravity_y)
            scale += float(sp.mass.sum()) * g * extent
        if law.drum:  # the kinetic energy the drum's wall can give: every sphere at its surface speed
            scale += 0.5 * float(sp.mass.sum()) * (law.drum_omega * law.drum_radius) ** 2
        return max(scale + self.rest_energy_scale(), 1e-300)

    def rest_energy_scale(self) -> float:
        """An energy (J) from the scene's stiffnesses and sizes that round-off cannot reach: every
        spring strained by :data:`REST_STRAIN` (bonds and beam shear by that fraction of their
        length, angle and beam bending springs by that angle in rad, contacts by that fraction of
        the radius). A scene at rest starts with an energy of round-off, whose growth is no instability;
        an unstable run grows exponentially past this floor within a few periods."""
        sp, bonds, law = self.model.spheres, self.model.bonds, self.model.law
        e = float(np.sum(bonds.stiffness * (REST_STRAIN * bonds.rest_length) ** 2))
        if law.contacts:
            e += float(law.stiffness * np.sum((REST_STRAIN * sp.radius) ** 2))
        if self.bending is not None:
            an, bm = self.bending.angles, self.bending.beams
            e += float(np.sum(an.stiffness) + np.sum(bm.bending)) * REST_STRAIN**2
            e += float(np.sum(bm.shear * (REST_STRAIN * bm.length) ** 2))
        return 0.5 * e

    def kernel(self, scene: Scene):
        """Which kernel steps the scene, and its extra argument:

        - ``"chain"`` (:func:`~fiberdem.engines._kernels.run_chain`): no rigid fibers, every bond
          joins sphere i to i + 1, at most once, in increasing order (string, chain), and either
          no contacts or frictionless sphere-sphere contacts without walls (neighbour list); the
          argument is the runs of consecutive bonds (:meth:`Native._chain_runs`);
        - ``"rigid"`` (:func:`~fiberdem.engines._kernels.run_rigid`): no bonds, every sphere a
          member of a rigid fiber, frictionless, no sphere-sphere contacts between two fibers
          (rigid impact);
        - ``"general"`` (:func:`~fiberdem.engines._kernels.run_general`): anything else (contacts
          between spheres through the neighbour list, friction, free spheres with rigid fibers, ...);
        - ``"bending"`` (:func:`~fiberdem.engines._kernels.run_bending`): a scene with bending
          springs, point loads or drag (only those: every other scene takes one of the paths above).

        Plain numpy (nothing here compiles, so a cold cache is announced with the right path).
        """
        sp, bodies, bonds, walls, law = self.model
        nb, nr = len(bonds.i), len(bodies.mass)
        if self.bending is not None:
            return "bending", None
        chain_contacts = (not law.contacts) or (
            not law.tangential and len(walls.point) == 0 and not law.drum and law.sphere_sphere)
        if chain_contacts and nr == 0 and nb > 0 and bool(np.all(np.diff(bonds.i) > 0)):
            runs = Native._chain_runs(bonds.i, bonds.j)
            if len(runs):
                return "chain", runs
        if (nb == 0 and nr > 0 and bool(np.all(sp.body >= 0)) and not law.tangential and not law.drum
                and (not law.sphere_sphere or nr == 1)):
            return "rigid", None
        return "general", None


