"""The native engine: runs a :class:`~fiberdem.scene.Scene` with compiled (numba) kernels.

Contract of :func:`run`: the scene is validated and its arrays copied (the scene is not changed);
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

import numpy as np

from .. import __version__
from ..errors import InstabilityError
from ..scene import Scene, check_dt
from . import _kernels as K
from .base import INTEGRATORS, RunResult, check_run

NAME = "native"
default_integrator = "symplectic-euler"
#: the end-of-contact convention this engine applies when a benchmark leaves it open
default_tensile = "tail"
supported_integrators = INTEGRATORS

#: Energy growth, in units of the scene's energy scale, that counts as "without bound".
ENERGY_GROWTH = 10.0

#: Skin of the sphere-sphere neighbour list, as a fraction of the smallest radius (0: the list is
#: rebuilt by sort and sweep at every step that anything moved).
NEIGHBOR_SKIN = K.NEIGHBOR_SKIN


def available() -> bool:
    return True


def version() -> str:
    import numba

    return f"fiberdem-native {__version__} (numba {numba.__version__})"


class _State:
    """The scene as the flat arrays the kernels take (copies: the scene is never modified)."""

    def __init__(self, scene: Scene):
        sp = scene.spheres
        n = sp.n
        self.x = sp.position.astype(float).copy()
        self.v = sp.velocity.astype(float).copy()
        self.w = sp.angular_velocity.astype(float).copy()
        self.r = sp.radius.astype(float).copy()
        self.m = sp.mass.astype(float).copy()
        self.inertia = sp.inertia.astype(float).copy()
        self.body = scene.body_of()
        self.free = (~sp.fixed) & (self.body < 0)
        nr = len(scene.rigid_fibers)
        self.X = np.zeros((nr, 2))
        self.V = np.zeros((nr, 2))
        self.th = np.zeros(nr)
        self.W = np.zeros(nr)
        self.M = np.zeros(nr)
        self.I = np.zeros(nr)
        self.loc = np.zeros((n, 2))
        for b, fib in enumerate(scene.rigid_fibers):
            self.X[b] = fib.center(sp)
            self.V[b] = fib.velocity
            self.W[b] = fib.angular_velocity
            self.M[b] = fib.mass(sp)
            self.I[b] = fib.inertia(sp)
            self.loc[fib.members] = self.x[fib.members] - self.X[b]
        bd = scene.bonds
        self.bi, self.bj = bd.i.astype(np.int64), bd.j.astype(np.int64)
        self.bk, self.b0, self.bc = (a.astype(float).copy() for a in (bd.stiffness, bd.rest_length, bd.damping))
        nw = len(scene.walls)
        self.wp = np.array([w.point for w in scene.walls], float).reshape(nw, 2)
        self.wn = np.array([w.normal for w in scene.walls], float).reshape(nw, 2)
        c = scene.contact
        use_contacts = scene.needs_contacts
        g = scene.gravity
        use_gravity = g is not None and bool(np.any(np.asarray(g) != 0))
        use_tangential = bool(use_contacts and not c.frictionless)
        n_slots = 8 if (use_tangential and c.sphere_sphere) else 0
        self.params = np.array([
            c.stiffness if c else 0.0, c.damping if c else 0.0,
            c.tangential_stiffness if c else 0.0, c.friction if c else 0.0,
            1.0 if (c and c.tensile == "cutoff") else 0.0,
            1.0 if (use_contacts and c.sphere_sphere) else 0.0,
            float(g[0]) if use_gravity else 0.0, float(g[1]) if use_gravity else 0.0,
        ])
        self.flags = np.array([use_contacts, use_gravity, use_tangential, n_slots], np.int64)
        # bonded partners never touch: CSR exclusion lists
        partners = [[] for _ in range(n)]
        for i, j in zip(self.bi, self.bj):
            partners[i].append(j)
            partners[j].append(i)
        self.excl_ptr = np.zeros(n + 1, np.int64)
        self.excl_ptr[1:] = np.cumsum([len(p) for p in partners])
        self.excl_idx = np.array([j for p in partners for j in p], np.int64)
        self.whist = np.zeros((n, nw))
        self.shist_j = -np.ones((n, max(n_slots, 1)), np.int64)
        self.shist_xi = np.zeros((n, max(n_slots, 1)))
        self.f = np.zeros((n, 2))
        self.tq = np.zeros(n)
        self.FB = np.zeros((nr, 2))
        self.TB = np.zeros(nr)
        self.counters = np.zeros(3, np.int64)

    def energy(self) -> float:
        return K.energy(self.x, self.v, self.w, self.r, self.m, self.inertia, self.free, self.body,
                        self.X, self.V, self.W, self.M, self.I, self.bi, self.bj, self.bk, self.b0,
                        self.wp, self.wn, self.params, self.flags)

    def energy_scale(self) -> float:
        """A scale of the scene's energy (J): kinetic plus elastic energy at the start, plus the work
        gravity could do across the scene's extent."""
        scale = abs(self.energy())
        if self.flags[1]:
            extent = float(np.ptp(self.x, axis=0).max() + 2 * self.r.max())
            g = math.hypot(self.params[6], self.params[7])
            scale += float(self.m.sum()) * g * extent
        return max(scale, 1e-300)

    def kernel(self, scene: Scene):
        """Which kernel steps the scene, and its extra argument:

        - ``"chain"`` (:func:`~fiberdem.engines._kernels.run_chain`): no rigid fibers, every bond
          joins sphere i to i + 1, at most once, in increasing order (string, chain), and either
          no contacts or frictionless sphere-sphere contacts without walls (neighbour list); the
          argument is the runs of consecutive bonds;
        - ``"rigid"`` (:func:`~fiberdem.engines._kernels.run_rigid`): no bonds, every sphere a
          member of a rigid fiber, frictionless, no sphere-sphere contacts between two fibers
          (rigid impact);
        - ``"general"`` (:func:`~fiberdem.engines._kernels.run`): anything else (contacts between
          spheres through the neighbour list, friction, free spheres with rigid fibers, ...).
        """
        nb, nr = len(self.bi), len(self.X)
        use_contacts, _, use_tangential, _ = self.flags
        chain_contacts = (not use_contacts) or (
            not use_tangential and len(self.wp) == 0 and self.params[5] != 0.0)
        if chain_contacts and nr == 0 and nb > 0 and bool(np.all(np.diff(self.bi) > 0)):
            runs = K._chain_runs(self.bi, self.bj)
            if len(runs):
                return "chain", runs
        if (nb == 0 and nr > 0 and bool(np.all(self.body >= 0)) and not use_tangential
                and (self.params[5] == 0.0 or nr == 1)):
            return "rigid", None
        return "general", None


def run(scene: Scene, *, dt: float, steps: int, integrator: str | None = None, record_every: int = 1,
        run_dir=None, check_stability: bool = True) -> RunResult:
    """Run ``scene`` for ``steps`` steps of ``dt`` seconds; see the module docstring.

    Parameters
    ----------
    scene : Scene
    dt : float, s; refused beyond ``scene.stable_dt()`` unless ``check_stability`` is False
    steps : int >= 0
    integrator : ``"symplectic-euler"`` (default) or ``"velocity-verlet"``
    record_every : int, record every this many steps (0: only the initial and the final state)
    run_dir : ignored (the native engine writes no files)
    """
    t_start = time.perf_counter()
    integrator = check_run(scene, integrator, steps, record_every, default_integrator, supported_integrators)
    limit = scene.stable_dt()
    dt = check_dt(dt, limit if check_stability else math.inf)
    s = _State(scene)
    n = scene.n_spheres
    n_rec = (steps // record_every + 1) if record_every > 0 else 2
    out_x = np.zeros((n_rec, n, 2))
    out_v = np.zeros((n_rec, n, 2))
    out_w = np.zeros((n_rec, n))
    e0 = s.energy()
    e_scale = s.energy_scale()
    check_every = max(1, min(1000, steps // 10 or 1))
    final_x, final_v, final_w = out_x[-1:], out_v[-1:], out_w[-1:]
    if record_every == 0:  # record 0 = initial state, record 1 = final state
        out_x[0], out_v[0], out_w[0] = s.x, s.v, s.w
    t_loop = time.perf_counter()
    kernel, runs = s.kernel(scene)
    ox = out_x if record_every > 0 else final_x
    ov = out_v if record_every > 0 else final_v
    ow = out_w if record_every > 0 else final_w
    integ = 0 if integrator == "symplectic-euler" else 1
    skin = float(NEIGHBOR_SKIN * s.r.min()) if n else 0.0
    if kernel == "chain":
        status, step = K.run_chain(
            runs, s.x, s.v, s.w, s.r, s.m, s.inertia, s.free, s.body, s.X, s.V, s.W, s.M, s.I,
            s.bi, s.bj, s.bk, s.b0, s.bc, s.wp, s.wn, s.params, s.flags, float(dt), int(steps),
            integ, int(record_every), ox, ov, ow, int(check_every), e0, e_scale, ENERGY_GROWTH,
            s.excl_ptr, s.excl_idx, skin, s.counters)
    elif kernel == "rigid":
        status, step = K.run_rigid(
            s.x, s.v, s.w, s.r, s.m, s.inertia, s.free, s.body, s.loc, s.X, s.V, s.th, s.W, s.M, s.I,
            s.bi, s.bj, s.bk, s.b0, s.wp, s.wn, s.params, s.flags, float(dt), int(steps), integ,
            int(record_every), ox, ov, ow, int(check_every), e0, e_scale, ENERGY_GROWTH, s.counters)
    else:
        status, step = K.run(
            s.x, s.v, s.w, s.r, s.m, s.inertia, s.free, s.body, s.loc, s.X, s.V, s.th, s.W, s.M, s.I,
            s.bi, s.bj, s.bk, s.b0, s.bc, s.wp, s.wn, s.params, s.flags, s.excl_ptr, s.excl_idx,
            s.whist, s.shist_j, s.shist_xi, s.f, s.tq, s.FB, s.TB,
            float(dt), int(steps), integ, int(record_every), ox, ov, ow, int(check_every), e0,
            e_scale, ENERGY_GROWTH, s.counters, skin)
    loop_s = time.perf_counter() - t_loop
    if status != K.STATUS_OK:
        reason = "non-finite state" if status == K.STATUS_NONFINITE else (
            f"energy grew by more than {ENERGY_GROWTH:g} times its scale")
        stable = limit if dt > limit else 0.5 * dt
        raise InstabilityError(float(dt), 0.9 * stable if dt > limit else stable, int(step), reason)
    if record_every > 0:
        t = np.arange(n_rec) * record_every * dt
    else:
        t = np.array([0.0, steps * dt])
    return RunResult(
        engine=NAME, engine_version=version(), integrator=integrator, dt=float(dt), steps=int(steps),
        t=t, x=out_x, v=out_v, w=out_w, wall_s=time.perf_counter() - t_start, loop_s=loop_s,
        counters={"contact_searches": int(s.counters[0]), "contact_evaluations": int(s.counters[1]),
                  "neighbor_builds": int(s.counters[2]), "kernel": kernel,
                  "contacts_enabled": bool(s.flags[0]), "gravity_enabled": bool(s.flags[1]),
                  "rigid_bodies": len(scene.rigid_fibers)},
    )
