"""The ``beam`` bending formulation in the scene and the native engine.

References and where they come from:
- the beam bond's forces: central differences of its energy 1/2 k_r (phi_j - phi_i)^2
  + 1/2 k_s l0^2 ((alpha_i + alpha_j)/2)^2, written out here;
- its linearisation: the two-node Euler-Bernoulli (cubic Hermite) beam element of the textbooks,
  (EI/a^3) [[12, 6a, -12, 6a], [6a, 4a^2, -6a, 2a^2], [-12, -6a, 12, -6a], [6a, 2a^2, -6a, 4a^2]];
- the cantilever: beta_1 L = 1.87510 (the first root of cos x cosh x = -1); the tip load's
  P L^3/(3 EI) and P L^2/(2 EI); Bisshopp & Drucker (1945) at P L^2/EI = 1: 0.30172 L;
- the stiff string: Fletcher (1964), f_n = n c/(2L) sqrt(1 + B n^2);
- the exact discrete models: fiberdem.analytic's eigenproblems and the discrete elastica, which are
  solved with scipy from the energy above, not with the engine.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fiberdem import analytic, physics
from fiberdem.benchmarks import get_benchmark, run_case
from fiberdem.engines import get_engine
from fiberdem.errors import FiberdemError
from fiberdem.scene import Scene


def _energy(d, phi_i, phi_j, kr, ks, l0, psi0):
    psi = math.atan2(d[1], d[0])
    wrap = lambda t: math.atan2(math.sin(t), math.cos(t))  # noqa: E731
    sbar = 0.5 * (wrap(phi_i - (psi - psi0)) + wrap(phi_j - (psi - psi0)))
    return 0.5 * kr * (phi_j - phi_i) ** 2 + 0.5 * ks * l0**2 * sbar**2


def test_beam_forces_are_minus_the_gradient_of_the_energy_and_balance():
    rng = np.random.default_rng(7)
    for _ in range(20):
        d = rng.normal(size=2)
        phi_i, phi_j, psi0 = rng.uniform(-1, 1, 3)
        kr, ks, l0 = rng.uniform(0.1, 10, 3)
        fx, fy, ti, tj = physics.beam_forces(*d, phi_i, phi_j, kr, ks, l0, psi0)
        h = 1e-6
        e = lambda dd, a, b, k=(kr, ks, l0, psi0): _energy(dd, a, b, *k)  # noqa: E731
        grad = [(e(d + [h, 0], phi_i, phi_j) - e(d - [h, 0], phi_i, phi_j)) / (2 * h),
                (e(d + [0, h], phi_i, phi_j) - e(d - [0, h], phi_i, phi_j)) / (2 * h),
                (e(d, phi_i + h, phi_j) - e(d, phi_i - h, phi_j)) / (2 * h),
                (e(d, phi_i, phi_j + h) - e(d, phi_i, phi_j - h)) / (2 * h)]
        np.testing.assert_allclose([fx, fy, ti, tj], -np.array(grad), rtol=1e-6, atol=1e-8 * max(abs(fx), abs(ti)))
        # angular momentum: the torques balance the couple of the opposite forces (d x F_j)
        assert ti + tj + d[0] * fy - d[1] * fx == pytest.approx(0.0, abs=1e-12 * (abs(ti) + abs(tj)))
        assert physics.beam_energy(*d, phi_i, phi_j, kr, ks, l0, psi0) == pytest.approx(e(d, phi_i, phi_j), rel=1e-13)


def test_linearised_beam_bond_is_the_hermite_element():
    """The Hessian of the beam bond's energy about a straight bond, by central differences on
    (w_i, phi_i, w_j, phi_j), is the cubic Hermite element for k_r = EI/a, k_s = 12 EI/a^3."""
    ei, a = 0.3, 0.25
    kr, ks = physics.beam_stiffness(ei, a)
    assert (kr, ks) == (pytest.approx(ei / a), pytest.approx(12 * ei / a**3))

    def e(q):
        wi, pi, wj, pj = q
        return physics.beam_energy(a, wj - wi, pi, pj, kr, ks, a, 0.0)

    h = 1e-5
    hess = np.zeros((4, 4))
    for r in range(4):
        for c in range(4):
            qpp, qpm, qmp, qmm = (np.zeros(4) for _ in range(4))
            qpp[r] += h
            qpp[c] += h
            qpm[r] += h
            qpm[c] -= h
            qmp[r] -= h
            qmp[c] += h
            qmm[r] -= h
            qmm[c] -= h
            hess[r, c] = (e(qpp) - e(qpm) - e(qmp) + e(qmm)) / (4 * h * h)
    hermite = (ei / a**3) * np.array([[12, 6 * a, -12, 6 * a], [6 * a, 4 * a * a, -6 * a, 2 * a * a],
                                      [-12, -6 * a, 12, -6 * a], [6 * a, 2 * a * a, -6 * a, 4 * a * a]])
    np.testing.assert_allclose(hess, hermite, rtol=1e-5, atol=1e-5 * np.abs(hermite).max())


def _cantilever(n, ei=1e-3, rho=0.01, ea=10.0, length=1.0):
    a = length / analytic.cantilever_length(n, 1.0, "beam", "modes")
    scene = Scene()
    fixed = np.zeros(n, bool)
    fixed[0] = True
    scene.add_flexible_fiber(np.stack([a * np.arange(n), np.zeros(n)], 1), radius=a / 2, mass=rho * a,
                             stiffness=ea / a, rest_length=a, fixed=fixed, bending_stiffness=ei,
                             bending_model="beam", spacing=a)
    return scene, a


def test_beam_scene_round_trips_and_refuses_bad_pins():
    scene, _ = _cantilever(6)
    scene.spheres.angle[3] = 0.25
    back = Scene.from_dict(scene.to_dict())
    for name in ("i", "j", "bending", "shear", "length", "rest_direction"):
        np.testing.assert_array_equal(getattr(back.bending.beams, name), getattr(scene.bending.beams, name))
    np.testing.assert_array_equal(back.spheres.angle, scene.spheres.angle)
    assert back.bending.models == ("beam",)
    with pytest.raises(FiberdemError, match="pinned"):
        Scene().add_flexible_fiber(np.array([[0.0, 0], [1, 0], [2, 0]]), 0.5, 1.0, 1.0, 1.0, fixed=[True, False, False],
                                   pinned=[False, True, False], bending_stiffness=1.0, bending_model="beam")
    with pytest.raises(FiberdemError, match="pinned"):
        Scene().add_flexible_fiber(np.array([[0.0, 0], [1, 0], [2, 0]]), 0.5, 1.0, 1.0, 1.0, fixed=True,
                                   pinned=True, bending_stiffness=1.0, bending_model="angle")


def test_beam_stability_limit_is_omega_max_dt_2():
    """The exact omega_max (rotations included, with the spheres' inertia) is the native limit:
    bounded at 0.97 of 2/omega_max, unbounded at 1.05 (measured: stable at 0.98, and the energy
    check trips at 0.99 from the near-limit mode's energy oscillation; unstable at 1.01)."""
    scene, _ = _cantilever(13)
    rng = np.random.default_rng(0)
    scene.spheres.velocity[1:] = rng.normal(size=(12, 2)) * 1e-3
    scene.spheres.angular_velocity[1:] = rng.normal(size=12) * 1e-2
    limit = scene.stable_dt()
    native = get_engine("native")
    res = native.run(scene, dt=0.97 * limit, steps=20000, record_every=0)
    assert np.abs(res.v[-1]).max() < 0.1
    with pytest.raises(FiberdemError, match="unstable"):
        native.run(scene, dt=1.05 * limit, steps=20000, record_every=0, check_stability=False)


@pytest.mark.parametrize("mode, discrete", [(1, 1e-6), (3, 3e-6)])
def test_native_beam_cantilever_period_is_the_discrete_models(mode, discrete):
    """Measured (N = 13, A = 1e-4 L, dt = T_min/50) against the discrete reference: mode 1 3e-7,
    mode 3 2.2e-6, the amplitude's (2.3e-6 at A = 1e-4 L and 5e-9 at 3e-5 L with dt = T_min/200;
    the angle model's is 2.6e-6); the continuum error is the discrete model's own (the references' ratio)."""
    case = run_case("cantilever-modes", n_particles=13, mode=mode, bending_model="beam", dt_fraction=0.02)
    assert abs(case["rel_error_discrete"]["period"]) < discrete
    p = case["params"]
    a = p["length"] / analytic.cantilever_length(13, 1.0, "beam")
    own = analytic.cantilever_chain_modes(13, a, p["linear_density"], p["bending_stiffness"], mode, "beam")[0][-1]
    own = own / analytic.cantilever_period(p["length"], p["linear_density"], p["bending_stiffness"], mode) - 1
    assert case["rel_error"]["period"] == pytest.approx(own, abs=2 * discrete)


def test_beam_cantilever_is_the_euler_bernoulli_one_at_n49():
    """beta_1 L = 1.87510: the beam chain of N = 49 stands for the continuous cantilever to
    1.3e-6 in mode 1 (L = (N - 1/2) a); mode 3 is 1.1e-3 off (the spheres' rotary inertia)."""
    a = 1.0 / analytic.cantilever_length(49, 1.0, "beam")
    periods, _ = analytic.cantilever_chain_modes(49, a, 0.01, 1e-3, 3, "beam")
    omega1 = 1.87510**2 * math.sqrt(1e-3 / 0.01)
    assert 2 * math.pi / periods[0] / omega1 - 1 == pytest.approx(0.0, abs=5e-6)
    assert abs(periods[2] / analytic.cantilever_period(1.0, 0.01, 1e-3, 3) - 1) < 1.5e-3


@pytest.mark.parametrize("overrides, discrete", [
    ({"n_particles": 13, "dt_fraction": 0.02}, 2e-6),
    ({"n_particles": 25, "mode": 3, "bending_stiffness": 1.0, "dt_fraction": 0.005}, 3e-6),
])
def test_native_beam_stiff_string_period_is_the_discrete_models(overrides, discrete):
    case = run_case("stiff-string", bending_model="beam", **overrides)
    assert abs(case["rel_error_discrete"]["period"]) < discrete
    # against Fletcher's stiff string: second order (N = 25, B = 0.99, mode 3: the beam chain's
    # -5.9e-3 in the period, the angle chain's -1.2e-2)
    assert abs(case["rel_error"]["period"]) < 0.04


def test_native_beam_cantilever_static_is_the_elastica():
    """P L^2/EI = 1, N = 25: the settled tip within 1e-9 of the discrete equilibrium, which is
    Bisshopp & Drucker's 0.30172 L to 2e-4 (extensibility P/EA = 1e-4 and discretisation)."""
    case = run_case("cantilever-static", n_particles=25, bending_model="beam")
    assert abs(case["rel_error_discrete"]["tip_deflection"]) < 1e-9
    assert case["measured"]["tip_deflection"] == pytest.approx(0.30172, rel=2e-4)


def test_discrete_beam_elastica_is_exact_in_the_linear_limit():
    """The Hermite element is exact for a tip load: P L^3/(3 EI) and P L^2/(2 EI) at
    P L^2/EI = 0.01 (measured 1.3e-9 with EA = 1e6 N, L = (N - 1) a)."""
    n, ei = 25, 1e-3
    d, _, _, rot = analytic.discrete_elastica_beam(n, 1.0 / (n - 1), ei, 1e6, 0.01 * ei)
    assert d == pytest.approx(0.01 / 3, rel=2e-4)   # the elastica's own 0.01^2 nonlinearity: 1e-4
    assert rot == pytest.approx(0.005, rel=2e-4)
    assert d == pytest.approx(analytic.elastica_tip(0.01)[0], rel=1e-7)


def test_beam_scene_is_refused_where_there_is_no_beam():
    b = get_benchmark("cantilever-modes")
    scene = b.build(b.resolve({"bending_model": "beam", "n_particles": 6}))
    line = get_engine("liggghts").unsupported(scene)
    assert line and "bending" in line and "\n" not in line


def test_native_beam_energy_is_conserved_and_recorded_orientations_are_the_spins_integral():
    """Velocity Verlet on an undamped beam cantilever: Scene.energy (beam bonds counted, from the
    recorded orientations) stays within its bounded oscillation (measured 2.0e-7 of E0 over 10
    periods at dt = T_min/10, A = 1e-3 L), and the orientations follow the spins: their
    record-to-record change is dt w_(n+1/2), the trapezoidal integral of the spin to O(dt^2)
    (measured 2.0e-7 of the largest step)."""
    b = get_benchmark("cantilever-modes")
    p = b.resolve({"n_particles": 13, "bending_model": "beam", "integrator": "velocity-verlet", "amplitude": 1e-3})
    scene = b.build(p)
    plan = b.plan(scene, p)
    res = get_engine("native").run(scene, dt=plan["dt"], steps=plan["steps"], integrator="velocity-verlet",
                                   record_every=1)
    assert res.angle.shape == res.w.shape
    e = scene.energy(res.x, res.v, res.w, res.angle)
    assert np.ptp(e) / e[0] < 1e-6
    trapezoid = 0.5 * (res.w[1:] + res.w[:-1]) * plan["dt"]
    np.testing.assert_allclose(np.diff(res.angle, axis=0), trapezoid, atol=1e-6 * np.abs(trapezoid).max())
