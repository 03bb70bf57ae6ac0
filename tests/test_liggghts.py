"""The LIGGGHTS adapter against the native engine, its conventions, its errors, its reference inputs.

Every test needs the LIGGGHTS executable and carries the ``liggghts`` marker; none skips: without
LIGGGHTS they fail (install with ``apt-get install -y liggghts``).

Measured agreement (LIGGGHTS-PUBLIC 3.8.0 vs the native engine, velocity-verlet, same dt; see the
"LIGGGHTS engine" section of docs/engines.md for the sweep): the taut-string and hanging-chain periods and
trajectories agree to the last printed digit (relative period difference 0 to 1e-15: both engines
run the same velocity-Verlet on the same springs); the rigid-impact post-impact velocity agrees to
about 6e-8 |V-| (0 at beta = 0), the residue of LAMMPS' Richardson-iterated quaternion update versus
the native exact rotation by W dt, except where the fiber starts at exactly zero overlap (beta = 70
and 85 deg: 4.1e-3 |V-|; see test_contact_at_exactly_zero_overlap_is_the_only_rigid_impact_difference).
The bounds held below are the adapter's acceptance bounds (1e-4 relative period, 1e-3 |V-|), far above
those figures.
"""

from __future__ import annotations

import math
import shutil
import subprocess

import numpy as np
import pytest

from fiberdem.benchmarks import get_benchmark, reference_cases, run_case
from fiberdem.engines import liggghts
from fiberdem.errors import ParameterError
from fiberdem.paths import REFERENCE_INPUTS
from fiberdem.scene import ContactLaw, Scene

pytestmark = pytest.mark.liggghts


#: reference_inputs/liggghts/: folder -> (folder, benchmark, overrides) of the cases LIGGGHTS can represent
_CASES = {case[0]: case for case in reference_cases("liggghts")}


def _representable():
    """The reference-input folders: each benchmark's default case where LIGGGHTS can represent it (the
    others have no reference inputs)."""
    return list(_CASES)

#: Acceptance bounds of the LIGGGHTS adapter (measured differences are far below, see the module docstring).
PERIOD_RTOL = 1e-4
VELOCITY_ATOL = 1e-3  # times |V-|


@pytest.fixture(autouse=True)
def _results_in_tmp(tmp_path, monkeypatch):
    """Kept run folders go to a temporary results tree, not to the checkout."""
    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path / "results"))


def test_liggghts_is_installed():
    assert liggghts.available(), f"LIGGGHTS is missing: install it with `{liggghts.INSTALL_COMMAND}`"
    assert liggghts.version().startswith("LIGGGHTS-PUBLIC 3.8")


# -- (a) agreement with the native engine ---------------------------------------------------------
def _both(benchmark, **params):
    out = {}
    for engine in ("native", "liggghts"):
        out[engine] = run_case(benchmark, engine=engine, integrator="velocity-verlet", **params)
    return out["native"], out["liggghts"]


@pytest.mark.parametrize("benchmark, params", [
    ("taut-string", dict(n_particles=13, amplitude=0.01, cycles=6)),
    ("taut-string", dict(n_particles=13, amplitude=0.1, cycles=6)),
    ("hanging-chain", dict(n_particles=13, mode=1, cycles=4)),
    ("hanging-chain", dict(n_particles=13, mode=3, cycles=4)),
])
def test_periods_agree_with_native(benchmark, params):
    nat, lig = _both(benchmark, **params)
    assert lig["engine_version"].startswith("LIGGGHTS-PUBLIC")
    assert lig["dt"] == nat["dt"] and lig["steps"] == nat["steps"]
    np.testing.assert_allclose(lig["measured"]["period"], nat["measured"]["period"], rtol=PERIOD_RTOL)


# 70 and 85 deg: where a start exactly in touch used to tie (see the next test); measured 6.4e-8 |V-|
@pytest.mark.parametrize("angle", [0.0, 40.0, 70.0, 80.0, 85.0])
def test_post_impact_velocity_agrees_with_native(angle):
    nat, lig = _both("rigid-impact", angle_deg=angle)
    v_minus = abs(nat["params"]["velocity"])
    assert abs(lig["measured"]["velocity_after"] - nat["measured"]["velocity_after"]) <= VELOCITY_ATOL * v_minus, (
        lig["measured"], nat["measured"])
    # omega+ relative to the scale |V-| / (L/2) used by the benchmark at beta = 0
    half = 0.5 * (nat["params"]["n_particles"] - 1) * nat["params"]["diameter"]
    assert abs(lig["measured"]["angular_velocity_after"] - nat["measured"]["angular_velocity_after"]) <= (
        VELOCITY_ATOL * v_minus / half), (lig["measured"], nat["measured"])


def test_contact_at_exactly_zero_overlap_is_the_only_rigid_impact_difference():
    """The one convention that differs (measured, LIGGGHTS 3.8.0): a primitive wall acts on a sphere
    at *exactly* zero overlap (distance == r), the native law (Eq. 2, ``physics.normal_force``)
    only at overlap > 0. A sphere starting exactly in touch with approach speed |v| therefore gets
    the dashpot's half kick cn |v| dt / (2 m) at step 0 in LIGGGHTS only. In rigid-impact this tie
    happened, when the fiber started touching the plate, where the lowest sphere's rounded height was
    exactly r (beta = 70 and 85 deg; at 0..40 the
    rounding gives +8.7e-19 m of overlap, at 43 and 50 deg -8.7e-19 m) and is worth 4.1e-3 |V-| in
    V+; break the tie by 1e-15 m either way and beta = 70 agrees to 4e-8 |V-| again."""
    from fiberdem.engines import native

    kn, cn, m, r, v, dt = 1e5, 2.0, 0.01, 0.01, 1.0, 1e-5
    for y, touching in ((r, True), (math.nextafter(r, 1.0), False)):
        scene = Scene(contact=ContactLaw(stiffness=kn, damping=cn, sphere_sphere=False))
        scene.add_sphere((0.0, y), r, m, velocity=(0.0, -v))
        scene.add_wall((0.0, 0.0), (0.0, 1.0))
        rn = native.run(scene, dt=dt, steps=1, integrator="velocity-verlet")
        rl = liggghts.run(scene, dt=dt, steps=1)
        # the half kick e0, less what it takes off the second half kick (the slower sphere sees a
        # smaller dashpot force, -cn dt/2m e0, and a smaller overlap, -kn dt^2/2m e0)
        e0 = cn * v * dt / (2 * m)
        extra = e0 * (1 - cn * dt / (2 * m) - kn * dt**2 / (2 * m)) if touching else 0.0
        np.testing.assert_allclose(rl.v[-1, 0, 1] - rn.v[-1, 0, 1], extra, rtol=1e-4, atol=1e-12)

    b = get_benchmark("rigid-impact")
    p = b.resolve({"angle_deg": 70.0})
    for shift in (-1e-15, 1e-15):  # a definite overlap (or gap) of 1e-15 m: no tie
        scene = b.build(p)
        scene.spheres.position[:, 1] += shift
        plan = b.plan(scene, p)
        vn = b.measure(native.run(scene, dt=plan["dt"], steps=plan["steps"], integrator="velocity-verlet"),
                       scene, p)["velocity_after"]
        vl = b.measure(liggghts.run(scene, dt=plan["dt"], steps=plan["steps"]), scene, p)["velocity_after"]
        assert abs(vl - vn) <= VELOCITY_ATOL * abs(p["velocity"]), (shift, vn, vl)


def test_trajectories_and_result_shape_match_native():
    """Same RunResult layout (all spheres, scene order, recorded steps) and the same states:
    the taut string is the same arithmetic in both engines (measured: identical to 1e-15 m)."""
    from fiberdem.engines import native

    b = get_benchmark("taut-string")
    p = b.resolve({"n_particles": 7, "amplitude": 0.05})
    scene = b.build(p)
    dt = scene.resolve_dt(dt_fraction=0.1)
    for every in (7, 0):
        rn = native.run(scene, dt=dt, steps=300, integrator="velocity-verlet", record_every=every)
        rl = liggghts.run(scene, dt=dt, steps=300, record_every=every)
        assert rl.x.shape == rn.x.shape and rl.v.shape == rn.v.shape and rl.w.shape == rn.w.shape
        np.testing.assert_allclose(rl.t, rn.t, rtol=1e-15)
        np.testing.assert_allclose(rl.x, rn.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(rl.v, rn.v, rtol=0, atol=1e-9)
        assert rl.loop_s > 0 and rl.wall_s >= rl.loop_s
        assert rl.run_dir is None  # deleted after a successful read (bounded disk)


def test_rigid_fiber_inertia_and_angular_velocity():
    """The rigid body's inertia is the scene's (disk members too, through fix rigid's infile), and
    the recorded omegaz of the members is the body's angular velocity."""
    from fiberdem.engines import native

    b = get_benchmark("rigid-impact")
    for member in ("sphere", "disk"):
        p = b.resolve({"angle_deg": 30.0, "member": member})
        scene = b.build(p)
        plan = b.plan(scene, p)
        rn = native.run(scene, dt=plan["dt"], steps=plan["steps"], integrator="velocity-verlet")
        rl = liggghts.run(scene, dt=plan["dt"], steps=plan["steps"])
        w_end = rn.w[-1, 0]
        assert abs(w_end) > 50.0
        np.testing.assert_allclose(rl.w[-1], rn.w[-1], rtol=1e-6)  # measured 5e-8
        rows = liggghts.rigid_bodies(scene)
        assert rows[0][7] == scene.rigid_fibers[0].inertia(scene.spheres)


# -- (b) the K = k/2 convention -------------------------------------------------------------------
def _three_particle_chain(k=400.0, m=0.01, a=0.1):
    """Fixed - free - fixed on the x axis, the middle sphere displaced axially by 1 mm: it
    oscillates with omega^2 = 2 k / m."""
    scene = Scene()
    pos = np.array([[0.0, 0.0], [a + 1e-3, 0.0], [2 * a, 0.0]])
    scene.add_flexible_fiber(pos, radius=a / 4, mass=m, stiffness=k, rest_length=a,
                             fixed=np.array([True, False, True]))
    return scene, math.sqrt(2 * k / m)


def _period(result):
    from fiberdem.benchmarks._signal import period_from_zero_crossings

    return period_from_zero_crossings(result.t, result.x[:, 1, 0] - 0.1)


def test_harmonic_bond_K_is_half_the_spring_constant(monkeypatch):
    scene, omega = _three_particle_chain()
    dt = 0.02 * 2 * math.pi / omega
    # velocity Verlet's exact discrete period for a harmonic oscillator: sin(Omega dt/2) = omega dt/2
    exact = 2 * math.pi / (2 / dt * math.asin(omega * dt / 2))
    result = liggghts.run(scene, dt=dt, steps=2000, record_every=1, keep_run=True)
    data = open(f"{result.run_dir}/{liggghts.DATA}").read()
    assert "Bond Coeffs\n\n1 200.0 0.1\n" in data  # type K r0: K = k/2 = 200 for k = 400 N/m
    # zero-crossing interpolation error at 50 samples per period: measured 1e-4 relative
    np.testing.assert_allclose(_period(result), exact, rtol=1e-3)

    # the same chain written with K = k (the wrong factor) runs sqrt(2) faster and fails the check
    real = liggghts.data_text

    def wrong_factor(sc):
        return real(sc).replace("\n1 200.0 0.1\n", "\n1 400.0 0.1\n")

    monkeypatch.setattr(liggghts.Liggghts, "data_text", staticmethod(wrong_factor))
    wrong = liggghts.run(scene, dt=dt, steps=2000, record_every=1)
    ratio = exact / _period(wrong)
    assert abs(ratio - math.sqrt(2)) < 2e-3, ratio
    assert not math.isclose(_period(wrong), exact, rel_tol=1e-3)


# -- (c) errors -----------------------------------------------------------------------------------
def _small_scene():
    return _three_particle_chain()[0]


def test_scene_features_it_cannot_represent():
    scene = Scene()
    scene.add_flexible_fiber([[0, 0], [0.1, 0], [0.2, 0]], radius=0.02, mass=0.01, stiffness=100.0,
                             rest_length=0.1, damping=0.5, fixed=[True, False, True])
    with pytest.raises(ParameterError, match="harmonic has no dashpot"):
        liggghts.build_deck(scene, 1e-4, 10, 1)
    tilted = Scene(contact=ContactLaw(stiffness=1e5, damping=1.0))
    tilted.add_sphere((0.0, 0.1), 0.01, 0.01)
    tilted.add_wall((0.0, 0.0), (1.0, 1.0))
    with pytest.raises(ParameterError, match="xplane/yplane"):
        liggghts.build_deck(tilted, 1e-5, 10, 1)


def _commands(scene, **kw):
    """The deck's commands as text, without its comments."""
    return liggghts.deck_text([c for c in liggghts.build_deck(scene, 1e-5, 10, 1) if c[0] != "#"])


def test_deck_holds_only_what_the_scene_needs():
    b = get_benchmark("taut-string")
    p = b.resolve({})
    cmds = liggghts.build_deck(b.build(p), 1e-4, 10, 1)
    text = liggghts.deck_text([c for c in cmds if c[0] != "#"])
    assert ("pair_style", "none") in cmds
    for absent in ("pair_style gran", "wall/gran", "property/global", "gravity", "rigid"):
        assert absent not in text, absent
    b = get_benchmark("rigid-impact")
    text = _commands(b.build(b.resolve({})))
    assert "pair_style none" in text and "bond_style" not in text and "gravity" not in text
    assert "absolute_damping on limitForce off" in text and "nve/sphere" not in text
    text = _commands(b.build(b.resolve({"tensile": "cutoff"})))
    assert "limitForce on" in text


# -- (d) reference inputs -------------------------------------------------------------------------
@pytest.mark.parametrize("name", _representable())
def test_reference_inputs_run_by_hand(name, tmp_path):
    folder = tmp_path / name
    shutil.copytree(REFERENCE_INPUTS / "liggghts" / name, folder)
    proc = subprocess.run([liggghts.executable(), "-in", liggghts.DECK], cwd=folder, capture_output=True,
                          text=True, stdin=subprocess.DEVNULL, timeout=120)
    log = (folder / "log.liggghts").read_text()
    assert proc.returncode == 0 and "ERROR" not in log, log[-2000:]
    assert "Loop time" in log
    _, bench, overrides = _CASES[name]
    b = get_benchmark(bench)
    p = b.resolve(overrides, engine="liggghts")  # the engine's own choices (conventions, the drum's polygon)
    plan = b.plan(b.build(p), p)
    steps, _ = liggghts.read_dump(folder / liggghts.DUMP, b.build(p).n_spheres)
    assert steps[-1] == plan["steps"] - plan["steps"] % plan["record_every"]


@pytest.mark.parametrize("tensile", ["tail", "cutoff"])
def test_sphere_sphere_contact_and_limit_force_agree_with_native(tensile):
    """pair_style gran hooke/stiffness (absolute damping) between two free spheres in an oblique,
    frictionless collision; ``cutoff`` is ``limitForce on``. Measured: identical to 1e-15 m/s, and
    tail and cutoff differ by 1e-2 m/s here, so the test tells them apart."""
    from fiberdem.engines import native

    scene = Scene(contact=ContactLaw(stiffness=1e5, damping=3.0, tensile=tensile))
    scene.add_sphere((0.0, 0.0), 0.01, 0.01, velocity=(1.0, 0.0))
    scene.add_sphere((0.0200001, 0.003), 0.01, 0.02, velocity=(-0.5, 0.0))
    rn = native.run(scene, dt=2e-5, steps=400, integrator="velocity-verlet")
    rl = liggghts.run(scene, dt=2e-5, steps=400, keep_run=True)
    assert "limitForce " + ("on" if tensile == "cutoff" else "off") in (
        open(f"{rl.run_dir}/{liggghts.DECK}").read())
    np.testing.assert_allclose(rl.v, rn.v, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rl.x, rn.x, rtol=0, atol=1e-15)
    v_after = {"tail": -0.78485075, "cutoff": -0.79410632}[tensile]  # measured, both engines
    np.testing.assert_allclose(rl.v[-1, 0, 0], v_after, atol=1e-8)


def test_a_thousand_sphere_string_runs():
    """Without pair interactions the neighbor skin and the box's z extent scale with the scene: with
    skin = r and a z extent of 2 r, LIGGGHTS refused a 1000-sphere string ("Cannot use neighbor bins
    - box size << cutoff", found by the stability study). Same trajectory as native (measured: to 1e-15 m)."""
    from fiberdem.engines import native

    b = get_benchmark("taut-string")
    p = b.resolve({"n_particles": 1000, "amplitude": 0.01})
    scene = b.build(p)
    dt = scene.resolve_dt(dt_fraction=0.1)
    rl = liggghts.run(scene, dt=dt, steps=200, record_every=100)
    rn = native.run(scene, dt=dt, steps=200, record_every=100, integrator="velocity-verlet")
    np.testing.assert_allclose(rl.x, rn.x, rtol=0, atol=1e-12)
