"""The compiled kernels against a plain numpy stepper: speed must never change results.

:func:`reference_run` is an independent, uncompiled implementation of the integrators documented in
:func:`fiberdem.engines._kernels.run_general` (symplectic Euler; velocity Verlet with the half-step velocity
in velocity-dependent forces; rigid fibers as one body each, members following it), written with
the pure force laws of :mod:`fiberdem.physics` and whole-array numpy. It supports what the three
benchmarks hold: bonds (with dashpots), gravity, frictionless sphere-wall contacts, rigid fibers.

Tolerance: both sides are IEEE double without fast-math, but they add forces in a different order,
so they differ by rounding (about 1e-16 per operation); over a few hundred steps of these stable
scenes that stays below rtol 1e-12 of the scale of each quantity (for velocities the scale the
largest force term sets, see :func:`_force_scale`).
Single chains with at least ``_kernels.SMALL_CHAIN`` (32) spheres go through the vectorised loops
of the chain path, smaller ones through its fused scalar loop, the rigid fiber through the rigid
path; the general path (neighbour list) is checked against the chain path in tests/test_native.py
and against a sort and sweep at every step below. Every path's trajectories of a set of exact
scenes are bitwise those the kernels gave before their state became named tuples (saved hashes).
"""

import math

import numpy as np
import pytest

from fiberdem import physics
from fiberdem.benchmarks import get_benchmark
from fiberdem.engines import native

RTOL = 1e-12


def _forces(scene, x, v, free_contacts=True):
    """(f (n,2) N, tq (n,) N m) at state (x, v) by the pure force laws of fiberdem.physics."""
    sp, b = scene.spheres, scene.bonds
    n = sp.n
    f = np.zeros((n, 2))
    tq = np.zeros(n)
    if scene.gravity is not None:
        f += sp.mass[:, None] * np.asarray(scene.gravity, float)[None, :]
    if b.n:
        d = x[b.j] - x[b.i]
        length = np.sqrt((d**2).sum(1))
        e = d / length[:, None]
        rate = ((v[b.j] - v[b.i]) * e).sum(1)
        t = physics.bond_force(length, b.rest_length, rate, b.stiffness, b.damping)
        np.add.at(f, b.i, t[:, None] * e)
        np.add.at(f, b.j, -t[:, None] * e)
    c = scene.contact
    if c is not None and scene.walls:
        assert c.frictionless and not (c.sphere_sphere and n > 1 and not scene.rigid_fibers), \
            "the reference supports frictionless sphere-wall contacts only"
        for wall in scene.walls:
            for i in range(n):
                overlap = sp.radius[i] - (x[i] - wall.point) @ wall.normal
                # n points from i to the wall (-normal); the wall is at rest; w x (r n) is normal
                # to n, so dv_c . n = v_i . normal
                vn = v[i] @ wall.normal
                fn = physics.normal_force(overlap, vn, c.stiffness, c.damping, c.tensile == "cutoff")
                f[i] += fn * wall.normal
    return f, tq


def reference_run(scene, dt, steps, integrator, record_every):
    """Records (x, v, w) every ``record_every`` steps, record 0 the initial state."""
    sp = scene.spheres
    x = sp.position.astype(float).copy()
    v = sp.velocity.astype(float).copy()
    w = sp.angular_velocity.astype(float).copy()
    body = scene.body_of()
    free = (~sp.fixed) & (body < 0)
    fibers = scene.rigid_fibers
    X = np.array([fb.center(sp) for fb in fibers]).reshape(-1, 2)
    V = np.array([fb.velocity for fb in fibers], float).reshape(-1, 2)
    W = np.array([fb.angular_velocity for fb in fibers], float)
    th = np.zeros(len(fibers))
    M = np.array([fb.mass(sp) for fb in fibers])
    I = np.array([fb.inertia(sp) for fb in fibers])
    loc = [x[fb.members] - X[b] for b, fb in enumerate(fibers)]

    def loads(f, tq):
        FB = np.array([f[fb.members].sum(0) for fb in fibers]).reshape(-1, 2)
        TB = np.array([(tq[fb.members] + (x[fb.members, 0] - X[b, 0]) * f[fb.members, 1]
                        - (x[fb.members, 1] - X[b, 1]) * f[fb.members, 0]).sum()
                       for b, fb in enumerate(fibers)])
        return FB, TB

    def kick(f, tq, FB, TB, h):
        v[free] += h * f[free] / sp.mass[free, None]
        w[free] += h * tq[free] / sp.inertia[free]
        V[:] += h * FB / M[:, None] if len(fibers) else 0.0
        W[:] += h * TB / I if len(fibers) else 0.0

    def drift(h):
        x[free] += h * v[free]
        X[:] += h * V
        th[:] += h * W

    def sync():
        for b, fb in enumerate(fibers):
            c, s = math.cos(th[b]), math.sin(th[b])
            rel = np.stack([c * loc[b][:, 0] - s * loc[b][:, 1], s * loc[b][:, 0] + c * loc[b][:, 1]], 1)
            x[fb.members] = X[b] + rel
            v[fb.members] = V[b] + W[b] * np.stack([-rel[:, 1], rel[:, 0]], 1)
            w[fb.members] = W[b]

    out = [(x.copy(), v.copy(), w.copy())]
    if integrator == "velocity-verlet":
        f, tq = _forces(scene, x, v)
        FB, TB = loads(f, tq)
    for step in range(1, steps + 1):
        if integrator == "symplectic-euler":
            f, tq = _forces(scene, x, v)
            FB, TB = loads(f, tq)
            kick(f, tq, FB, TB, dt)
            drift(dt)
            sync()
        else:
            kick(f, tq, FB, TB, 0.5 * dt)
            drift(dt)
            sync()
            f, tq = _forces(scene, x, v)
            FB, TB = loads(f, tq)
            kick(f, tq, FB, TB, 0.5 * dt)
            sync()
        if step % record_every == 0:
            out.append((x.copy(), v.copy(), w.copy()))
    return [np.array(a) for a in zip(*out)]


def _scene(name, **over):
    b = get_benchmark(name)
    p = b.resolve(over, engine="native")
    scene = b.build(p)
    return scene, b.plan(scene, p)["dt"]


def _force_scale(scene):
    """The largest single force term (N): a bond tension or a weight. A net force is a sum of such
    terms, so its rounding error is about 1e-16 of this, not of the (possibly much smaller) net
    force: in the hanging chain the tension near the top is N m g while the net force is tiny."""
    sp, b = scene.spheres, scene.bonds
    terms = [0.0]
    if b.n:
        length = np.linalg.norm(sp.position[b.j] - sp.position[b.i], axis=1)
        terms.append(float(np.abs(b.stiffness * (length - b.rest_length)).max()))
    if scene.gravity is not None:
        terms.append(float(sp.mass.max() * np.linalg.norm(scene.gravity)))
    return max(terms)


def _compare(scene, dt, steps, integrator, record_every=10):
    r = native.run(scene, dt=dt, steps=steps, integrator=integrator, record_every=record_every)
    xr, vr, wr = reference_run(scene, dt, steps, integrator, record_every)
    # velocity scale: the larger of the velocities and the velocity the largest force term gives
    # the lightest sphere over the run (the scale of the rounding of the forces, see _force_scale)
    v_round = steps * dt * _force_scale(scene) / scene.spheres.mass.min()
    for got, want, what, floor in ((r.x, xr, "x", 0.0), (r.v, vr, "v", v_round), (r.w, wr, "w", 0.0)):
        scale = max(float(np.abs(want).max()), floor, 1e-300)
        np.testing.assert_allclose(got, want, rtol=RTOL, atol=RTOL * scale, err_msg=what)
    return r, xr


INTEGRATORS = ("symplectic-euler", "velocity-verlet")


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("n", [13, 49])  # scalar loop (< 32 spheres) and vectorised fast path
def test_string_matches_the_reference(integrator, n):
    scene, dt = _scene("taut-string", n_particles=n, amplitude=0.05)
    r, xr = _compare(scene, dt, 400, integrator)
    assert np.ptp(xr[:, :, 1]) > 0  # the string moved


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("n", [13, 40])  # fused scalar loop and vectorised loops
def test_damped_string_matches_the_reference(integrator, n):
    # dashpots in the bonds: the velocity-dependent path (half-step velocity in velocity Verlet)
    scene, dt = _scene("taut-string", n_particles=n, amplitude=0.05)
    scene.bonds.damping[:] = 0.02 * math.sqrt(scene.bonds.stiffness[0] * scene.spheres.mass[1])
    _compare(scene, dt, 400, integrator)


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("n", [13, 49])
def test_hanging_chain_matches_the_reference(integrator, n):
    scene, dt = _scene("hanging-chain", n_particles=n, amplitude=0.01)
    _compare(scene, dt, 400, integrator)


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("angle", [0.0, 30.0])
@pytest.mark.parametrize("tensile", ["tail", "cutoff"])
def test_rigid_impact_matches_the_reference(integrator, angle, tensile):
    scene, dt = _scene("rigid-impact", angle_deg=angle, tensile=tensile)
    r, xr = _compare(scene, dt, 300, integrator, record_every=5)
    # the run spans the contact: the fiber came back up
    assert r.v[-1, :, 1].mean() > 0


# -- kernel dispatch and the neighbour list ---------------------------------------------------------
def test_each_benchmark_scene_takes_its_fast_path():
    from fiberdem.scene import ContactLaw

    for name, kernel in (("taut-string", "chain"), ("hanging-chain", "chain"), ("rigid-impact", "rigid")):
        scene, dt = _scene(name)
        assert native.run(scene, dt=dt, steps=5).counters["kernel"] == kernel
    scene, dt = _scene("taut-string", n_particles=13)
    scene.contact = ContactLaw(stiffness=1e3)
    assert native.run(scene, dt=dt, steps=5).counters["kernel"] == "chain"
    scene.contact = ContactLaw(stiffness=1e3, tangential_stiffness=1e3, friction=0.3)
    assert native.run(scene, dt=dt, steps=5).counters["kernel"] == "general"


def _colliding_fibers(friction):
    """Two flexible fibers of 6 spheres flying into each other, crossed (so that several pairs
    touch, at different times), plus a free sphere; frictionless or with friction."""
    from fiberdem.scene import ContactLaw, Scene

    r, m, k = 0.01, 0.01, 1e4
    s = Scene(contact=ContactLaw(stiffness=k, damping=0.5, tangential_stiffness=k if friction else 0.0,
                                 friction=friction, sphere_sphere=True))
    a = np.stack([np.arange(6) * 2 * r, np.zeros(6)], 1)
    s.add_flexible_fiber(a, r, m, k, 2 * r, velocities=(0.0, 0.5))
    ang = 0.7
    b = np.stack([0.03 + np.arange(6) * 2 * r * math.cos(ang), 0.15 + np.arange(6) * 2 * r * math.sin(ang)], 1)
    s.add_flexible_fiber(b, r, m, k, 2 * r, velocities=(0.0, -0.5))
    s.add_sphere((0.2, 0.01), r, m, velocity=(-0.4, 0.1))
    return s


@pytest.mark.parametrize("friction", [0.0, 0.3])  # chain path and general path
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_neighbour_list_equals_sort_and_sweep_every_step(monkeypatch, friction, integrator):
    scene = _colliding_fibers(friction)
    dt = scene.resolve_dt(dt_fraction=0.05)
    steps = int(0.4 / dt)
    a = native.run(scene, dt=dt, steps=steps, integrator=integrator, record_every=50)
    monkeypatch.setattr(native, "NEIGHBOR_SKIN", 0.0)  # rebuilt whenever anything moved
    b = native.run(scene, dt=dt, steps=steps, integrator=integrator, record_every=50)
    assert a.counters["kernel"] == ("chain" if friction == 0.0 else "general")
    assert a.counters["contact_evaluations"] > 100  # they did touch, many pairs over many steps
    assert 1 < a.counters["neighbor_builds"] < steps / 10 < b.counters["neighbor_builds"]
    assert a.counters["contact_evaluations"] == b.counters["contact_evaluations"]
    # the rows of the list are sorted by (i, j) and a listed pair that does not touch adds nothing:
    # the touching pairs are summed in one order whatever the skin, so the bits are equal
    for got, want in ((a.x, b.x), (a.v, b.v), (a.w, b.w)):
        np.testing.assert_array_equal(got, want)


def _pairs_set(pairs):
    return {(int(i), int(j)) for i, j in pairs}


@pytest.mark.parametrize("layout", ["pile", "spread"])
def test_binned_pairs_are_those_of_sort_and_sweep(layout):
    # exact: both list every pair closer than r_i + r_j + skin that is not bonded (the definition of
    # the list); binning in sorted rows i < j, the sweep in its own order. "spread": a sphere far
    # away makes the cells larger than the contact distance (CELLS_PER_SPHERE), radii differ
    from fiberdem.bench import pile
    from fiberdem.scene import ContactLaw, Scene

    if layout == "pile":
        scene, _ = pile(1000)
    else:
        rng = np.random.default_rng(7)
        scene = Scene(contact=ContactLaw(stiffness=1e3))
        for p, r in zip(rng.uniform(0.0, 0.3, (300, 2)), rng.uniform(0.004, 0.012, 300)):
            scene.add_sphere(p, r, 1e-3)
        scene.add_sphere((1e3, -5e2), 0.01, 1e-3)
    s = native._State(scene)
    got = native.K.build_pairs(s.model.spheres, s.contacts)
    want = native.K.build_pairs_sweep(s.model.spheres, s.contacts)
    assert len(got) == len(want) > (1900 if layout == "pile" else 50)
    assert _pairs_set(got) == {(min(i, j), max(i, j)) for i, j in _pairs_set(want)}
    assert np.all(got[:, 0] < got[:, 1])
    key = got[:, 0] * len(scene.spheres.radius) + got[:, 1]
    assert np.all(np.diff(key) > 0)  # sorted by (i, j)


def test_chain_path_with_contacts_equals_the_general_path(monkeypatch):
    # frictionless contacts between chains: the chain path adds the contact forces before the
    # bonds, the general path after; the same to rounding
    scene = _colliding_fibers(0.0)
    dt = scene.resolve_dt(dt_fraction=0.05)
    steps = int(0.4 / dt)
    a = native.run(scene, dt=dt, steps=steps, record_every=50)
    monkeypatch.setattr(native._State, "kernel", lambda self, scene: ("general", None))
    b = native.run(scene, dt=dt, steps=steps, record_every=50)
    assert (a.counters["kernel"], b.counters["kernel"]) == ("chain", "general")
    assert a.counters["contact_evaluations"] == b.counters["contact_evaluations"] > 100
    # velocity scale as in _compare: what the rounding of the largest force term (a contact force,
    # below k r) gives the lightest sphere over the run; measured differences: 2e-12 m/s
    c, sp = scene.contact, scene.spheres
    v_round = steps * dt * c.stiffness * sp.radius.max() / sp.mass.min()
    np.testing.assert_allclose(a.x, b.x, rtol=RTOL, atol=RTOL * np.abs(b.x).max())
    np.testing.assert_allclose(a.v, b.v, rtol=RTOL, atol=RTOL * max(np.abs(b.v).max(), v_round))


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_long_string_blocked_path_equals_the_general_path(monkeypatch, integrator):
    # at least _kernels.LARGE_CHAIN spheres: the chain path steps the string block by block; the
    # general path (one loop over the bonds, (n, 2) arrays) must give the same bits. (Not against
    # reference_run: this long string amplifies rounding, a 1-ulp change of the start positions
    # changes the velocities by 1e-9 m/s within 30 steps of the reference itself.)
    from fiberdem.engines import _kernels

    n = _kernels.LARGE_CHAIN + 1500  # not a multiple of the block
    scene, dt = _scene("taut-string", n_particles=n, amplitude=0.05)
    a = native.run(scene, dt=dt, steps=30, integrator=integrator, record_every=10)
    monkeypatch.setattr(native._State, "kernel", lambda self, scene: ("general", None))
    b = native.run(scene, dt=dt, steps=30, integrator=integrator, record_every=10)
    assert (a.counters["kernel"], b.counters["kernel"]) == ("chain", "general")
    assert np.ptp(a.v[-1]) > 0
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.v, b.v)


# -- the trajectories of the kernels as they were before their state became named tuples -------------
def _exact_scenes():
    """(name, scene, dt, steps): one scene per path and variant, built without transcendental
    functions or eigenproblems (whose last bits may depend on the platform's libm or LAPACK): the
    chain path's fused scalar loop (13 spheres), vectorised loops (40), with dashpots, with
    frictionless contacts; the rigid path; the general path with friction, and with a rigid fiber, a
    free sphere and a wall."""
    from fiberdem.scene import ContactLaw, Scene

    out = []
    for n, damping in ((13, 0.0), (40, 0.0), (40, 0.0625)):
        s = Scene(gravity=(0.0, -9.75))
        x = np.stack([np.arange(n) * 0.03125, np.where(np.arange(n) == n // 2, 0.0078125, 0.0)], 1)
        fixed = np.zeros(n, bool)
        fixed[[0, -1]] = True
        s.add_flexible_fiber(x, 0.0078125, 0.015625, 1024.0, 0.03, damping=damping, fixed=fixed)
        out.append((f"string-{n}-damping-{damping}", s, 2.0**-10, 400))
    for friction in (0.0, 0.25):
        r, m, k = 0.01, 0.01, 1e4
        s = Scene(contact=ContactLaw(stiffness=k, damping=0.5, tangential_stiffness=k if friction else 0.0,
                                     friction=friction, sphere_sphere=True))
        s.add_flexible_fiber(np.stack([np.arange(6) * 2 * r, np.zeros(6)], 1), r, m, k, 2 * r, velocities=(0.0, 0.5))
        s.add_flexible_fiber(np.stack([0.03 + np.arange(6) * 0.0153, 0.15 + np.arange(6) * 0.0129], 1), r, m, k,
                             2 * r, velocities=(0.0, -0.5))
        s.add_sphere((0.2, 0.01), r, m, velocity=(-0.4, 0.1))
        out.append((f"fibers-friction-{friction}", s, 2e-4, 1500))
    s = Scene(contact=ContactLaw(stiffness=1e4, damping=0.5, tensile="cutoff"))
    s.add_rigid_fiber((0.0, 0.03), 0.0, 5, 0.01, 0.01, velocity=(0.0, -1.0), angular_velocity=2.0)
    s.add_wall((0.0, 0.0), (0.0, 1.0))
    out.append(("rigid-fiber", s, 1e-4, 600))
    s = Scene(gravity=(0.0, -9.75), contact=ContactLaw(stiffness=1e4, damping=0.5, tangential_stiffness=1e4,
                                                       friction=0.25))
    s.add_rigid_fiber((0.0, 0.03), 0.0, 5, 0.01, 0.01, velocity=(0.0, -1.0), angular_velocity=2.0)
    s.add_sphere((0.03, 0.05), 0.005, 0.005, velocity=(0.0, -1.5))
    s.add_wall((0.0, 0.0), (0.0, 1.0))
    out.append(("rigid-fiber-sphere-wall", s, 1e-4, 600))
    return out


def trajectory_hashes() -> dict:
    """{"scene/integrator": (kernel, first 16 hex digits of the SHA-256 of t, x, v, w and the
    counters)} of every :func:`_exact_scenes` run, recorded every 10 steps."""
    import hashlib
    import json

    out = {}
    for name, scene, dt, steps in _exact_scenes():
        for integrator in INTEGRATORS:
            r = native.run(scene, dt=dt, steps=steps, integrator=integrator, record_every=10)
            h = hashlib.sha256()
            for a in (r.t, r.x, r.v, r.w):
                h.update(np.ascontiguousarray(a).tobytes())
            # the counters fadcc89 had (the thread count came later)
            h.update(json.dumps({k: v for k, v in r.counters.items() if k != "threads"}, sort_keys=True).encode())
            out[f"{name}/{integrator}"] = (r.counters["kernel"], h.hexdigest()[:16])
    return out


#: :func:`trajectory_hashes` with the kernels of commit fadcc89 (before state and parameters became
#: named tuples: 35-45 positional arguments per kernel), on the development machine (x86-64, numba
#: 0.68.1), by `PYTHONPATH=<checkout of fadcc89> python -c "import test_kernels as t;
#: print(t.trajectory_hashes())"` run in tests/. Only + - * / and sqrt act on the chain and general
#: paths' state, so their bits do not depend on the platform; the rigid fibers' cos/sin of the angle
#: come from the C library.
TRAJECTORIES_AT_FADCC89 = {
    "string-13-damping-0.0/symplectic-euler": ("chain", "965cb22b1576417b"),
    "string-13-damping-0.0/velocity-verlet": ("chain", "95fe1091f0688358"),
    "string-40-damping-0.0/symplectic-euler": ("chain", "e6c97feec028050c"),
    "string-40-damping-0.0/velocity-verlet": ("chain", "6404c35a49e6cb35"),
    "string-40-damping-0.0625/symplectic-euler": ("chain", "0d1054bf73b5bbe1"),
    "string-40-damping-0.0625/velocity-verlet": ("chain", "ed0030b749afc37d"),
    "fibers-friction-0.0/symplectic-euler": ("chain", "9b433e58af29fa8a"),
    "fibers-friction-0.0/velocity-verlet": ("chain", "e959f16d10817aec"),
    "fibers-friction-0.25/symplectic-euler": ("general", "a6a44c609f7f6345"),
    "fibers-friction-0.25/velocity-verlet": ("general", "9e6326e27bcbeb62"),
    "rigid-fiber/symplectic-euler": ("rigid", "f0d6c61390f67d5b"),
    "rigid-fiber/velocity-verlet": ("rigid", "1bff9ba225e3808f"),
    "rigid-fiber-sphere-wall/symplectic-euler": ("general", "d927d041688090ee"),
    "rigid-fiber-sphere-wall/velocity-verlet": ("general", "ae310e874a6ca362"),
}


#: The frictional fibers since the binned neighbour list (:func:`~fiberdem.engines._kernels.build_pairs`:
#: rows i < j sorted by (i, j), where the sort and sweep listed a pair in sweep order, either sphere
#: first): the same contacts, their forces computed from the lower index and summed in another order.
#: Measured against the sort-and-sweep kernels (commit 70ada2d) on the development machine, after
#: 1500 steps: positions bitwise equal, velocities within 1.1e-16 m/s (of 0.81 m/s), spins within
#: 7.1e-15 rad/s (of 51 rad/s), in both integrators. The other scenes' bits did not change.
TRAJECTORIES_BINNED = {
    "fibers-friction-0.25/symplectic-euler": ("general", "30b1dd073b76cdc7"),
    "fibers-friction-0.25/velocity-verlet": ("general", "b7b080f6730ced1d"),
}


def test_trajectories_are_bitwise_those_of_the_positional_argument_kernels():
    got = trajectory_hashes()
    assert got == {**TRAJECTORIES_AT_FADCC89, **TRAJECTORIES_BINNED}


@pytest.mark.skipif(native.MAX_THREADS < 2, reason="NUMBA_NUM_THREADS = 1 in this process: one thread only")
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_threads_give_the_bits_of_one_thread(integrator):
    # exact: the threads' pair loop keeps each pair's force in its own row and adds the rows in the
    # list's order, as one thread does; the tangential histories are split by the lower index
    from fiberdem.bench import pile
    from fiberdem.engines import get_engine

    scene, dt = pile(1000)
    eng = get_engine("native")
    a = eng.run(scene, dt=dt, steps=300, integrator=integrator, record_every=100, threads=1)
    b = eng.run(scene, dt=dt, steps=300, integrator=integrator, record_every=100, threads=2)
    assert (a.counters["threads"], b.counters["threads"]) == (1, 2)
    assert a.counters["contact_evaluations"] == b.counters["contact_evaluations"] > 300 * 1000
    for got, want in ((b.x, a.x), (b.v, a.v), (b.w, a.w)):
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("value", ["0", "-1", "1.5", "two", str(native.MAX_THREADS + 1)])
def test_threads_out_of_range_is_one_line_naming_it(value):
    from fiberdem.engines import get_engine
    from fiberdem.errors import ParameterError

    with pytest.raises(ParameterError) as err:
        get_engine("native").check_options({"threads": value})
    msg = str(err.value)
    assert "threads" in msg and value in msg and f"1 to {native.MAX_THREADS}" in msg and "\n" not in msg
