"""The native engine: integrators, rigid bodies, contacts, gravity, instability detection."""

import math

import numpy as np
import pytest

from fiberdem import physics
from fiberdem.benchmarks import get_benchmark
from fiberdem.engines import native
from fiberdem.errors import InstabilityError
from fiberdem.scene import ContactLaw, Scene


def string_scene(**over):
    b = get_benchmark("taut-string")
    p = b.resolve({"n_particles": 13, "amplitude": 0.03, **over})
    return b.build(p)


def string_energy(scene, r):
    """Kinetic + bond energy (J) of every record of an undamped string run."""
    m, free = scene.spheres.mass, ~scene.spheres.fixed
    ke = 0.5 * (m[None, free, None] * r.v[:, free, :] ** 2).sum((1, 2))
    b = scene.bonds
    length = np.linalg.norm(r.x[:, b.j, :] - r.x[:, b.i, :], axis=2)
    return ke + 0.5 * (b.stiffness * (length - b.rest_length) ** 2).sum(1)


@pytest.mark.slow
@pytest.mark.parametrize("integrator, bound", [
    # measured here (N = 13, A = 0.03 L, dt = T_min/10, 1e6 steps): secular drift -2.3e-7
    # (symplectic Euler; its bounded oscillation is 1.6e-3) and -1.6e-10 (velocity Verlet; 7e-6);
    # the bound 1e-6: the acceptance bound on the secular drift (docs/benchmarks.md, Energy)
    ("symplectic-euler", 1e-6),
    ("velocity-verlet", 1e-6),
])
def test_energy_has_no_secular_drift_over_1e6_steps(integrator, bound):
    s = string_scene()
    dt = s.resolve_dt(dt_fraction=0.1)
    r = native.run(s, dt=dt, steps=10**6, integrator=integrator, record_every=101)
    e = string_energy(s, r)
    trend = np.polyfit(r.t, e, 1)[0] * r.t[-1] / e[0]  # the secular part, not the oscillation
    assert abs(trend) < bound


def test_run_beyond_the_stability_limit_stops_with_a_stable_dt():
    s = string_scene()
    limit = s.stable_dt()
    with pytest.raises(InstabilityError) as info:
        native.run(s, dt=1.05 * limit, steps=20000, check_stability=False)
    err = info.value
    assert err.dt == pytest.approx(1.05 * limit) and err.dt_stable <= limit
    assert "dt <=" in str(err) and "unstable" in str(err)


def test_stable_just_below_the_limit():
    # omega_max dt = 2 is the exact limit of both integrators for the linearised chain
    s = string_scene(amplitude=1e-4)
    for integ in ("symplectic-euler", "velocity-verlet"):
        r = native.run(s, dt=0.98 * s.stable_dt(), steps=20000, integrator=integ, record_every=0)
        assert np.all(np.isfinite(r.x))


def test_no_contact_search_without_contacts_and_same_trajectory_with_search():
    s = string_scene()
    dt = s.resolve_dt(dt_fraction=0.1)
    a = native.run(s, dt=dt, steps=500)
    assert a.counters["contact_searches"] == 0 and not a.counters["contacts_enabled"]
    s.contact = ContactLaw(stiffness=1e3)  # nothing touches: bonded neighbours are excluded
    b = native.run(s, dt=dt, steps=500)
    assert b.counters["contact_searches"] == 500 and b.counters["contact_evaluations"] == 0
    np.testing.assert_array_equal(a.x, b.x)


def test_rigid_fiber_moves_as_one_body():
    # exact: free flight, no forces: CM moves uniformly, the body turns at constant omega
    s = Scene()
    s.add_rigid_fiber((0.0, 0.0), 0.2, 5, 0.01, 0.1, velocity=(1.0, -0.5), angular_velocity=3.0)
    r = native.run(s, dt=1e-3, steps=1000, record_every=100)
    x = r.x[-1]
    np.testing.assert_allclose(x.mean(0), [1.0, -0.5], atol=1e-12)
    d = x[-1] - x[0]
    assert math.atan2(d[0], d[1]) == pytest.approx(0.2 - 3.0, abs=1e-12)  # angle from +y, clockwise
    np.testing.assert_allclose(np.linalg.norm(np.diff(x, axis=0), axis=1), 0.01, rtol=1e-12)
    np.testing.assert_allclose(r.w[-1], 3.0)


def test_free_fall_velocity_verlet_is_exact():
    # exact for a constant force: x = x0 + v0 t - g t^2 / 2
    s = Scene(gravity=(0.0, -9.81))
    s.add_sphere((0.0, 0.0), 0.01, 0.1, velocity=(0.5, 2.0))
    r = native.run(s, dt=1e-3, steps=1000, integrator="velocity-verlet", record_every=1000)
    np.testing.assert_allclose(r.x[-1, 0], [0.5, 2.0 - 9.81 / 2], rtol=1e-12)
    # symplectic Euler: x_n = x0 + v0 t - g dt^2 n (n + 1) / 2
    r = native.run(s, dt=1e-3, steps=1000, record_every=1000)
    assert r.x[-1, 0, 1] == pytest.approx(2.0 - 9.81 * 1e-6 * 1000 * 1001 / 2, rel=1e-12)


def test_head_on_collision_of_two_spheres_restitution():
    # Eq. 6 with the two-body mass m' = m/2 gives the restitution of the pair (tail convention)
    m, r, k, e = 0.05, 0.01, 1e5, 0.5
    c = physics.damping_coefficient(k, e, m / 2)
    s = Scene(contact=ContactLaw(stiffness=k, damping=c))
    s.add_sphere((0.0, 0.0), r, m, velocity=(1.0, 0.0))
    s.add_sphere((2 * r, 0.0), r, m, velocity=(-1.0, 0.0))
    dt = s.resolve_dt(dt_fraction=0.001)
    res = native.run(s, dt=dt, steps=int(3 * math.pi * math.sqrt(m / 2 / k) / dt), record_every=0)
    v = res.v[-1, :, 0]
    # measured +1.4e-3 at dt = T/1000: the first-order time resolution of symplectic Euler
    assert (v[1] - v[0]) / 2.0 == pytest.approx(e, rel=2e-3)
    assert v.sum() == pytest.approx(0.0, abs=1e-12)  # momentum


def test_sliding_sphere_starts_rolling_at_5_7_of_its_speed():
    # exact: angular momentum about the contact point is conserved, v_roll = 5/7 v0 (solid sphere)
    m, r, g, mu = 0.01, 0.005, 9.81, 0.3
    kn = 1e4
    s = Scene(gravity=(0.0, -g), contact=ContactLaw(stiffness=kn, damping=physics.damping_coefficient(kn, 0.1, m),
                                                   tangential_stiffness=kn, friction=mu, sphere_sphere=False))
    s.add_sphere((0.0, r - m * g / kn), r, m, velocity=(1.0, 0.0))
    s.add_wall((0.0, 0.0), (0.0, 1.0))
    dt = s.resolve_dt(dt_fraction=0.02)
    t_slip = 2.0 / (7 * mu * g)  # v0 * 2 / (7 mu g)
    res = native.run(s, dt=dt, steps=int(3 * t_slip / dt), record_every=1)
    # once it sticks, the undamped tangential spring keeps oscillating: average over the last third
    late = res.t > 2 * t_slip
    vx, w = res.v[late, 0, 0].mean(), res.w[late, 0].mean()
    # measured here: -4e-6 and 1.4e-5 relative (dt = T_min/50)
    assert vx == pytest.approx(5 / 7, rel=1e-4)
    assert -w * r == pytest.approx(vx, rel=1e-4)  # rolling without slip


# -- the on-disk cache of the compiled kernels ------------------------------------------------------
def test_the_cache_folder_follows_the_compiled_sources(tmp_path):
    # a changed force law (physics.py) must not reuse kernels compiled with the old one: numba's own
    # check looks at the caller's file only
    import shutil
    from pathlib import Path

    from fiberdem import __version__
    from fiberdem.engines import _numba_cache

    package = Path(_numba_cache.__file__).resolve().parent.parent
    copy = tmp_path / "fiberdem"
    for name in _numba_cache.SOURCES:
        (copy / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(package / name, copy / name)
    key = _numba_cache.source_key(copy)
    assert key == _numba_cache.source_key()
    with open(copy / "physics.py", "a") as fh:
        fh.write("\n# changed\n")
    assert _numba_cache.source_key(copy) != key
    assert _numba_cache.cache_dir().name == f"fiberdem-{__version__}-{key}"


def _python(code, env):
    import subprocess
    import sys

    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)


def test_importing_the_engine_changes_no_environment_variable():
    import os

    code = ("import os, numba; env = dict(os.environ); cache = numba.config.CACHE_DIR\n"
            "import fiberdem.cli, fiberdem.engines.native, fiberdem.warmup\n"
            "assert dict(os.environ) == env, set(os.environ.items()) ^ set(env.items())\n"
            "assert numba.config.CACHE_DIR == cache, numba.config.CACHE_DIR\n")
    p = _python(code, dict(os.environ))
    out, err = p.communicate(timeout=120)
    assert p.returncode == 0, err


def test_a_cold_cache_is_announced_before_compiling_then_used(tmp_path):
    # NUMBA_CACHE_DIR: an empty cache folder; the rigid path is the quickest to compile (about 8 s)
    import os
    import time

    code = ("from fiberdem.engines import native\nfrom fiberdem.scene import ContactLaw, Scene\n"
            "s = Scene(contact=ContactLaw(stiffness=1e4))\n"
            "s.add_rigid_fiber((0.0, 0.05), 0.3, 5, 0.01, 0.01, velocity=(0.0, -1.0))\n"
            "s.add_wall((0.0, 0.0), (0.0, 1.0))\n"
            "print(native.run(s, dt=1e-4, steps=5).counters['kernel'])\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    t0 = time.monotonic()
    p = _python(code, env)
    line = p.stderr.readline()
    said = time.monotonic() - t0
    out, err = p.communicate(timeout=300)
    took = time.monotonic() - t0
    assert p.returncode == 0, err
    assert out.strip() == "rigid"
    assert line.startswith("fiberdem: compiling the rigid kernels of the native engine (first run only")
    assert said < took - 2.0, (said, took)  # before the compilation, not after it
    assert list(tmp_path.glob("fiberdem-*/*/*.nbi"))  # the kernels went to the folder
    p = _python(code, env)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0 and out.strip() == "rigid"
    assert "compiling" not in err  # warm: loaded, nothing announced


def test_each_warmup_scene_takes_its_path():
    from fiberdem import warmup

    for path, scene in warmup.scenes():  # "bending (beam)": the bending path with beam bonds
        assert native.run(scene, dt=scene.resolve_dt(dt_fraction=0.1), steps=2).counters["kernel"] == path.split()[0]
