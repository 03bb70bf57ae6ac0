"""Scene validation and stability limits."""

import math

import numpy as np
import pytest

from fiberdem import physics
from fiberdem.errors import SceneError
from fiberdem.scene import ContactLaw, Scene


def straight_chain(n=13, k=1e4, m=1e-3, a=0.05):
    s = Scene()
    pos = np.stack([np.arange(n) * a, np.zeros(n)], 1)
    fixed = np.zeros(n, bool)
    fixed[[0, -1]] = True
    s.add_flexible_fiber(pos, a / 2, m, k, a, fixed=fixed)
    return s


def test_stability_limit_of_a_chain_is_exact():
    # exact: axial modes of N-2 free masses between fixed ends, omega_j = 2 sqrt(k/m) sin(j pi/(2(N-1)))
    n, k, m = 13, 1e4, 1e-3
    s = straight_chain(n, k, m)
    omega_max = 2 * math.sqrt(k / m) * math.sin((n - 2) * math.pi / (2 * (n - 1)))
    assert s.max_frequency() == pytest.approx(omega_max, rel=1e-10)
    assert s.stable_dt() == pytest.approx(2 / omega_max, rel=1e-10)
    assert s.smallest_period() == pytest.approx(2 * math.pi / omega_max, rel=1e-10)
    # the Gershgorin bound used for very large scenes is an upper bound
    assert math.sqrt(s._bond_omega2(exact=False)) >= omega_max


def test_resolve_dt_fraction_and_refusals():
    s = straight_chain()
    assert s.resolve_dt(dt_fraction=0.1) == pytest.approx(0.1 * s.smallest_period())
    with pytest.raises(SceneError, match=r"`dt_fraction` = 0.5 .*1/pi"):
        s.resolve_dt(dt_fraction=0.5)
    with pytest.raises(SceneError, match=r"`dt` = .*stability limit.*use dt <="):
        s.resolve_dt(dt=2 * s.stable_dt())
    with pytest.raises(SceneError, match="`dt`"):
        s.resolve_dt(dt=-1.0)
    assert s.resolve_dt(dt=2 * s.stable_dt(), check=False) == pytest.approx(2 * s.stable_dt())


def test_contact_period_uses_the_particle_mass():
    # NOTES.md: the rigid-impact contact period is T = 2 pi sqrt(m / k_n) with the particle mass
    s = Scene(contact=ContactLaw(stiffness=1e6, sphere_sphere=False))
    s.add_rigid_fiber((0, 1), 0.3, 5, 0.0106, 0.0886)
    s.add_wall((0, 0), (0, 1))
    assert s.smallest_period() == pytest.approx(2 * math.pi * math.sqrt(0.0886 / 1e6))


def test_rigid_fiber_inertia_is_eq11_corrected():
    s = Scene()
    fib = s.add_rigid_fiber((0, 0), 0.7, 5, 0.0106, 0.0886)
    assert fib.inertia(s.spheres) == pytest.approx(10.5 * 0.0886 * 0.0106**2)  # NOTES.md
    assert fib.mass(s.spheres) == pytest.approx(5 * 0.0886)  # Eq. 10


@pytest.mark.parametrize("mutate, name", [
    (lambda s: s.spheres.mass.__setitem__(1, -1.0), "spheres.mass"),
    (lambda s: s.spheres.radius.__setitem__(0, 0.0), "spheres.radius"),
    (lambda s: s.bonds.stiffness.__setitem__(0, 0.0), "bonds.stiffness"),
    (lambda s: s.bonds.rest_length.__setitem__(0, -1.0), "bonds.rest_length"),
    (lambda s: setattr(s, "contact", ContactLaw(stiffness=-1.0)), "contact.stiffness"),
    (lambda s: setattr(s, "contact", ContactLaw(stiffness=1.0, tensile="glue")), "contact.tensile"),
    (lambda s: setattr(s, "gravity", (0.0, float("nan"))), "gravity"),
])
def test_validation_names_the_bad_field(mutate, name):
    s = straight_chain()
    mutate(s)
    with pytest.raises(SceneError, match=f"`{name}`"):
        s.validate()


def test_needs_contacts():
    s = straight_chain()
    assert not s.needs_contacts
    s.contact = ContactLaw(stiffness=1e3)
    assert s.needs_contacts
    s.contact = ContactLaw(stiffness=1e3, sphere_sphere=False)
    assert not s.needs_contacts  # nothing to touch: no wall, no sphere-sphere contacts
    k, l0 = physics.bond_for_tension(200.0, 0.05, 10.0)
    assert k * (0.05 - l0) == pytest.approx(10.0)
