"""fiberdem.observables on hand-built states whose answers are counted or computed by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fiberdem import observables as ob
from fiberdem.engines.base import RunResult
from fiberdem.scene import ContactLaw, Scene


def recorded(scene, x, v=None, w=None):
    """A RunResult of one record per entry of ``x`` (n_rec, n, 2)."""
    x = np.asarray(x, float)
    v = np.zeros_like(x) if v is None else np.asarray(v, float)
    w = np.zeros(x.shape[:2]) if w is None else np.asarray(w, float)
    return RunResult("hand", "-", "symplectic-euler", 1e-3, len(x), np.arange(len(x)) * 1e-3, x, v, w)


def pile() -> Scene:
    """Spheres of radius 1: a flexible fiber 0-1-2 (bonds 0-1, 1-2) along x, 1.5 apart (bonded
    neighbours overlap); a rigid fiber 3-4 (touching members); a lone sphere 5; a floor at y = 0."""
    s = Scene()
    s.add_flexible_fiber([[0.0, 5.0], [1.5, 5.0], [3.0, 5.0]], 1.0, 1.0, 1e3, 1.5)
    s.add_rigid_fiber([20.0, 5.0], 0.5 * math.pi, 2, 2.0, 1.0)  # members at x = 19 and 21, y = 5
    s.add_sphere([40.0, 5.0], 1.0, 1.0)
    s.add_wall([0.0, 0.0], [0.0, 1.0])
    s.contact = ContactLaw(stiffness=1e3)
    return s


def test_contacts_per_sphere_counts_overlaps_less_bonded_and_rigid_pairs():
    s = pile()
    start = s.spheres.position.copy()
    a = start.copy()  # nothing touches but bonded neighbours and the rigid members: 0
    b = start.copy()  # the fiber folded: its ends 0 and 2 overlap (a non-neighbour pair, counted)
    b[2] = [0.5, 6.0]
    c = start.copy()  # the lone sphere overlaps both rigid members (2 pairs) and rests in the floor
    c[5] = [20.0, 6.5]
    c[[0, 1, 2], 1] = 0.9  # the fiber sinks 0.1 into the floor: 3 wall contacts, sphere 5 none
    res = recorded(s, [a, b, c])
    n = 6
    np.testing.assert_array_equal(ob.contacts_per_sphere(s, res), np.array([0, 2, 4]) / n)
    np.testing.assert_array_equal(ob.contacts_per_sphere(s, res, walls=True), np.array([0, 2, 4 + 3]) / n)
    np.testing.assert_array_equal(ob.contact_pairs(s, c), [[3, 5], [4, 5]])


def test_contact_is_strict_overlap():
    # two lone spheres exactly touching (distance r1 + r2) do not overlap; 1e-12 closer they do
    s = Scene()
    s.add_sphere([0.0, 0.0], 1.0, 1.0)
    s.add_sphere([2.0, 0.0], 1.0, 1.0)
    x = np.array([[[0.0, 0.0], [2.0, 0.0]], [[0.0, 0.0], [2.0 - 1e-12, 0.0]]])
    np.testing.assert_array_equal(ob.contacts_per_sphere(s, recorded(s, x)), [0.0, 1.0])


def test_kinetic_energy_translation_rotation_and_fixed_spheres():
    s = Scene()
    s.add_sphere([0.0, 0.0], 0.5, 2.0)               # I = 0.4 * 2 * 0.25 = 0.2
    s.add_sphere([5.0, 0.0], 0.5, 3.0, fixed=True)   # fixed: carries no kinetic energy
    v = [[[3.0, 4.0], [7.0, 7.0]]]
    w = [[2.0, 9.0]]
    # 2 * 25 / 2 + 0.2 * 4 / 2 = 25.4
    np.testing.assert_allclose(ob.kinetic_energy(s, recorded(s, [s.spheres.position], v, w)), [25.4], rtol=1e-15)


def test_kinetic_energy_of_a_turning_rigid_fiber_is_half_its_inertia_times_omega_squared():
    # Eq. 10-11: a rigid fiber of 5 spheres turning at omega about its centre has E = I_fiber omega^2 / 2,
    # I_fiber = sum m (k d)^2 (k = -2 .. 2) + 5 (2/5) m (d/2)^2 = 10 m d^2 + 0.5 m d^2 = 10.5 m d^2
    s = Scene()
    m, d, omega = 0.3, 0.02, 4.0
    s.add_rigid_fiber([0.0, 0.0], 0.3, 5, d, m, angular_velocity=omega)
    sp = s.spheres
    res = recorded(s, [sp.position], [sp.velocity], [np.full(5, omega)])
    np.testing.assert_allclose(ob.kinetic_energy(s, res), [0.5 * 10.5 * m * d * d * omega ** 2], rtol=1e-13)


def test_center_of_mass_height_along_gravity():
    s = Scene()
    s.add_sphere([1.0, 2.0], 0.1, 1.0)
    s.add_sphere([3.0, 5.0], 0.1, 3.0)
    s.add_sphere([100.0, 100.0], 0.1, 50.0, fixed=True)  # fixed: not part of the moving mass
    res = recorded(s, [s.spheres.position])
    np.testing.assert_allclose(ob.center_of_mass_height(s, res), [(2.0 + 15.0) / 4.0], rtol=1e-15)
    s.gravity = np.array([0.0, -9.81])
    np.testing.assert_allclose(ob.center_of_mass_height(s, res), [(2.0 + 15.0) / 4.0], rtol=1e-15)
    s.gravity = np.array([9.81, 0.0])  # gravity along +x: height is -x
    np.testing.assert_allclose(ob.center_of_mass_height(s, res), [-(1.0 + 9.0) / 4.0], rtol=1e-15)


def test_end_to_end_of_rigid_then_flexible_fibers():
    s = pile()
    x = s.spheres.position.copy()
    x[2] = [1.5, 5.0 + 1.5]  # the flexible fiber bent at a right angle: |x2 - x0| = 1.5 sqrt(2)
    e = ob.end_to_end(s, recorded(s, [s.spheres.position, x]))
    np.testing.assert_allclose(e, [[2.0, 3.0], [2.0, 1.5 * math.sqrt(2.0)]], rtol=1e-15)
    sr = ob.series(s, recorded(s, [x]))
    assert list(sr) == list(ob.SERIES)
    np.testing.assert_allclose(sr["end_to_end"], [(2.0 + 1.5 * math.sqrt(2.0)) / 2], rtol=1e-15)


def test_series_of_a_scene_without_contacts_or_fibers():
    s = Scene()
    s.add_sphere([0.0, 1.0], 0.1, 1.0)
    assert list(ob.series(s, recorded(s, [s.spheres.position]))) == ["kinetic_energy", "center_of_mass_height"]


@pytest.mark.parametrize("n", [50, 400])
def test_contact_pairs_match_all_pairs(n):
    # the tree's pairs against every pair counted directly, on random overlapping disks with bonds
    rng = np.random.default_rng(n)
    s = Scene()
    x = rng.uniform(0, 1, (n, 2))
    for k in range(0, n - 2, 3):  # chains of three
        s.add_flexible_fiber(x[k:k + 3], rng.uniform(0.02, 0.06), 1.0, 1.0, 0.05)
    for k in range(len(s.spheres.radius), n):
        s.add_sphere(x[k], 0.03, 1.0)
    r = s.spheres.radius
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    i, j = np.nonzero(np.triu(d < r[:, None] + r[None, :], 1))
    bonded = {(a, b) for a, b in zip(s.bonds.i.tolist(), s.bonds.j.tolist())}
    expect = sorted((a, b) for a, b in zip(i.tolist(), j.tolist()) if (a, b) not in bonded)
    got = sorted(map(tuple, ob.contact_pairs(s, x).tolist()))
    assert got == expect
