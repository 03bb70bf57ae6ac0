"""Bending-stiff fibers: the force law, the exact references, the scene's stability limit, the
native engine's bending path, and the engines that refuse bending.

References and where they come from:
- the angle spring's forces: central differences of its energy 1/2 k_b (theta - theta0)^2, with
  theta = atan2(u x w, u . w) written out here;
- the stiff string: Fletcher (1964), f_n = n c / (2L) sqrt(1 + B n^2); its discrete model: the
  sine modes of the pinned chain (fiberdem.analytic.stiff_beaded_string_period);
- the cantilever: beta_n L = 1.87510, 4.69409, 7.85476 (the tabulated roots of cos x cosh x = -1);
  its discrete model: the eigenproblem of fiberdem.analytic.cantilever_chain_modes;
- the stability limit: the exact top frequencies of the discrete pinned chain (transverse: the
  stiff beaded string's mode N-2; axial: 2 sqrt(k/m) sin((N-2) pi / (2 (N-1)))).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fiberdem import analytic, physics
from fiberdem.benchmarks import get_benchmark, run_case
from fiberdem.engines import get_engine
from fiberdem.engines.base import UnsupportedSceneError
from fiberdem.scene import Scene


def _theta(x):
    u, w = x[1] - x[0], x[2] - x[1]
    return math.atan2(u[0] * w[1] - u[1] * w[0], u @ w)


# -- the force law ----------------------------------------------------------------------------------
def test_angle_forces_are_minus_the_gradient_of_the_energy_and_balance():
    rng = np.random.default_rng(3)
    for _ in range(20):
        x = np.cumsum(rng.normal(size=(3, 2)), axis=0)
        kb, th0 = rng.uniform(0.1, 10), rng.uniform(-1, 1)
        u, w = x[1] - x[0], x[2] - x[1]
        fix, fiy, fkx, fky = physics.angle_forces(*u, *w, kb, th0)
        f = np.array([[fix, fiy], [-fix - fkx, -fiy - fky], [fkx, fky]])
        h = 1e-6
        grad = np.zeros((3, 2))
        for s in range(3):
            for d in range(2):
                xp, xm = x.copy(), x.copy()
                xp[s, d] += h
                xm[s, d] -= h
                ep = 0.5 * kb * (_theta(xp) - th0) ** 2
                em = 0.5 * kb * (_theta(xm) - th0) ** 2
                grad[s, d] = (ep - em) / (2 * h)
        np.testing.assert_allclose(f, -grad, rtol=1e-6, atol=1e-8 * np.abs(f).max())
        # the moment about the middle sphere is k_b (theta - theta0), the net force zero
        r = x - x[1]
        torque = (r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]).sum()
        assert abs(torque) < 1e-12 * kb
        np.testing.assert_allclose(f.sum(0), 0.0, atol=1e-12 * np.abs(f).max())


def test_angle_stiffness_is_ei_over_a():
    assert physics.angle_stiffness(2.0, 0.5) == 4.0


# -- exact references -------------------------------------------------------------------------------
def test_cantilever_roots_are_the_tabulated_ones():
    np.testing.assert_allclose(analytic.cantilever_roots(3), [1.87510, 4.69409, 7.85476], atol=5e-6)
    x = analytic.cantilever_roots(4)
    np.testing.assert_allclose(np.cos(x) * np.cosh(x), -1.0, atol=1e-9)


def test_stiff_string_limits():
    # B = 0: the ideal string 2L/(n c); the discrete model tends to the continuum at second order with
    # the coefficient of its docstring
    L, rho, T0 = 1.0, 0.01, 10.0
    assert analytic.stiff_string_period(L, rho, T0, 0.0, 2) == pytest.approx(L / math.sqrt(T0 / rho))
    for ei, mode in ((1e-4, 1), (0.01, 3), (1.0, 5)):
        b = math.pi**2 * ei / (T0 * L**2)
        for n in (49, 97, 193):
            err = analytic.stiff_string_period(L, rho, T0, ei, mode) / analytic.stiff_beaded_string_period(
                n, L, rho, T0, ei, mode) - 1
            lead = -(mode * math.pi / (n - 1)) ** 2 * (1 + 2 * b * mode**2) / (24 * (1 + b * mode**2))
            assert err == pytest.approx(lead, rel=0.02)


def test_cantilever_chain_is_second_order_with_its_length():
    """Measured: angle, N = 49: frequency error +2.30e-4 (mode 1), +2.10e-4 (mode 2), -5.31e-4 (mode 3)
    with L = (N - 1) a; about 4 times smaller at N = 97; first order (-2 %) with L = (N - 3/2) a."""
    rho, ei = 0.01, 1e-3
    errs = {}
    for n in (49, 97):
        L = analytic.cantilever_length(n, 1.0 / (n - 1), "angle")
        assert L == pytest.approx(1.0)
        periods, shapes = analytic.cantilever_chain_modes(n, 1.0 / (n - 1), rho, ei, 3)
        errs[n] = np.array([analytic.cantilever_period(1.0, rho, ei, m) / periods[m - 1] - 1 for m in (1, 2, 3)])
        assert shapes.shape == (3, n) and np.all(shapes[:, :2] == 0) and np.all(shapes[:, -1] == 1)
    np.testing.assert_allclose(errs[49], [2.30e-4, 2.10e-4, -5.31e-4], rtol=0.01)
    np.testing.assert_allclose(errs[49] / errs[97], 4.0, rtol=0.03)
    span = analytic.cantilever_chain_modes(49, 1.0 / 47.5, rho, ei, 1)[0][0]
    assert analytic.cantilever_period(1.0, rho, ei, 1) / span - 1 < -0.02


# -- the scene ----------------------------------------------------------------------------------------
def _straight_string(n=13, ei=0.05, ea=1.0, t0=1.0):
    b = get_benchmark("stiff-string")
    p = b.resolve({"n_particles": n, "bending_stiffness": ei, "axial_stiffness": ea, "tension": t0,
                   "amplitude": 1e-12})
    return b.build(p), p


@pytest.mark.parametrize("ei, ea", [(0.05, 1.0), (1e-6, 200.0)])
def test_stability_limit_is_the_exact_top_frequency_with_bending(ei, ea):
    """omega_max of a straight pinned stiff string: the larger of its top transverse mode (bending
    dominated at EI = 0.05, EA = 1) and its top axial mode (EI = 1e-6, EA = 200)."""
    n = 13
    scene, p = _straight_string(n, ei, ea)
    L, rho, T0 = p["length"], p["linear_density"], p["tension"]
    a = L / (n - 1)
    transverse = 2 * math.pi / analytic.stiff_beaded_string_period(n, L, rho, T0, ei, n - 2)
    k = (ea + T0) / a
    axial = 2 * math.sqrt(k / (rho * a)) * math.sin((n - 2) * math.pi / (2 * (n - 1)))
    assert scene.max_frequency() == pytest.approx(max(transverse, axial), rel=1e-9)
    if ei > 1e-3:  # bending sets the limit: 1.8 times the frequency without it
        assert scene.max_frequency() > 1.5 * _without_bending(scene).max_frequency()


def _without_bending(scene):
    from fiberdem.scene import Bending

    other = Scene.from_dict(scene.to_dict())
    other.bending = Bending()
    return other


def test_scene_energy_counts_the_bending_springs():
    scene, _ = _straight_string()
    x = scene.spheres.position.copy()
    x[6, 1] += 1e-3
    kb = scene.bending.angles.stiffness[0]
    th = [_theta(x[[j - 1, j, j + 1]]) for j in range(1, 12)]
    e_bend = 0.5 * kb * np.sum(np.square(th))
    e0 = scene.energy(scene.spheres.position[None], scene.spheres.velocity[None])[0]
    e1 = scene.energy(x[None], scene.spheres.velocity[None])[0]
    e_bonds = 0.5 * np.sum(scene.bonds.stiffness * (np.linalg.norm(np.diff(x, axis=0), axis=1)
                                                   - scene.bonds.rest_length) ** 2)
    e_bonds0 = 0.5 * np.sum(scene.bonds.stiffness * (np.linalg.norm(np.diff(scene.spheres.position, axis=0), axis=1)
                                                    - scene.bonds.rest_length) ** 2)
    assert e1 - e0 == pytest.approx(e_bend + e_bonds - e_bonds0, rel=1e-9)


# -- the native engine --------------------------------------------------------------------------------
def test_native_bending_forces_are_the_force_law():
    """One symplectic Euler step from rest: v_1 = dt F / m with F the bonds' and the angle springs'
    forces of fiberdem.physics (summed here in numpy)."""
    scene, _ = _straight_string(7, 0.05, 5.0)
    rng = np.random.default_rng(1)
    scene.spheres.position[1:-1] += rng.normal(scale=0.01, size=(5, 2))
    x = scene.spheres.position
    f = np.zeros_like(x)
    b = scene.bonds
    for q in range(b.n):
        d = x[b.j[q]] - x[b.i[q]]
        t = physics.bond_force(np.linalg.norm(d), b.rest_length[q], 0.0, b.stiffness[q], 0.0)
        f[b.i[q]] += t * d / np.linalg.norm(d)
        f[b.j[q]] -= t * d / np.linalg.norm(d)
    an = scene.bending.angles
    for q in range(an.n):
        i, j, k = an.i[q], an.j[q], an.k[q]
        fix, fiy, fkx, fky = physics.angle_forces(*(x[j] - x[i]), *(x[k] - x[j]), an.stiffness[q], an.rest_angle[q])
        f[i] += (fix, fiy)
        f[k] += (fkx, fky)
        f[j] -= (fix + fkx, fiy + fky)
    dt = 1e-6
    res = get_engine("native").run(scene, dt=dt, steps=1, record_every=1)
    assert res.counters["kernel"] == "bending"
    free = ~scene.spheres.fixed
    np.testing.assert_allclose(res.v[1][free], dt * f[free] / scene.spheres.mass[free, None], rtol=1e-9,
                               atol=1e-12 * np.abs(dt * f / scene.spheres.mass[:, None]).max())


def test_scenes_without_bending_keep_their_paths():
    for name, kernel in (("taut-string", "chain"), ("hanging-chain", "chain")):
        b = get_benchmark(name)
        p = b.resolve({"n_particles": 5})
        res = get_engine("native").run(b.build(p), dt=1e-5, steps=2)
        assert res.counters["kernel"] == kernel


# Measured (native, symplectic Euler; period error against the discrete reference / the continuum):
#   stiff string N = 13, A = 1e-4 L, dt = T_min/50: mode 1 B = 9.9e-3: -7.3e-7 / +2.9e-3;
#   mode 3 B = 0.99: -1.6e-5 (the time step's -(omega dt)^2/24; -9.8e-7 at T_min/200) / +5.0e-2;
#   N = 49 mode 2: -8.6e-7 / +7.4e-4.
#   cantilever N = 13, A = 1e-4 L, dt = T_min/10: mode 1 -1.9e-7, mode 2 -1.3e-6, mode 3 -8.2e-6
#   (at T_min/50: +2.3e-6); against the continuum -3.7e-3, -3.1e-3, +9.9e-3 (the discretisation).
@pytest.mark.parametrize("overrides, discrete", [
    ({"n_particles": 13, "dt_fraction": 0.02}, 2e-6),
    ({"n_particles": 13, "mode": 3, "bending_stiffness": 1.0, "dt_fraction": 0.005}, 3e-6),
    ({"n_particles": 49, "mode": 2, "dt_fraction": 0.02, "cycles": 10}, 2e-6),
])
def test_native_stiff_string_period_is_the_discrete_models(overrides, discrete):
    case = run_case("stiff-string", **overrides)
    assert abs(case["rel_error_discrete"]["period"]) < discrete
    # the continuum error is the discrete model's own (the references' ratio), to the same bound
    p = case["params"]
    args = (p["length"], p["linear_density"], p["tension"], p["bending_stiffness"], p["mode"])
    dispersion = analytic.stiff_beaded_string_period(p["n_particles"], *args[:4], p["mode"]) / \
        analytic.stiff_string_period(*args) - 1
    assert case["rel_error"]["period"] == pytest.approx(dispersion, abs=2 * discrete)


@pytest.mark.parametrize("mode, dt_fraction, discrete", [(1, 0.1, 1e-6), (2, 0.1, 4e-6), (3, 0.02, 5e-6)])
def test_native_cantilever_period_is_the_discrete_models(mode, dt_fraction, discrete):
    case = run_case("cantilever-modes", n_particles=13, mode=mode, dt_fraction=dt_fraction)
    assert abs(case["rel_error_discrete"]["period"]) < discrete
    assert case["params"]["integrator"] == "symplectic-euler"


def test_native_cantilever_velocity_verlet_and_energy():
    """Velocity Verlet gives the same period; the energy (Scene.energy, bending counted) of the
    undamped run stays within its bounded oscillation (measured 2e-6 of E0 here)."""
    b = get_benchmark("cantilever-modes")
    p = b.resolve({"n_particles": 13, "integrator": "velocity-verlet"})
    scene = b.build(p)
    plan = b.plan(scene, p)
    res = get_engine("native").run(scene, dt=plan["dt"], steps=plan["steps"], integrator="velocity-verlet",
                                   record_every=plan["record_every"])
    period = b.measure(res, scene, p)["period"]
    assert period / b.references(p)[1]["period"] - 1 == pytest.approx(0.0, abs=1e-6)
    e = scene.energy(res.x, res.v)
    assert np.ptp(e) / e[0] < 2e-5


# -- engines without bending ----------------------------------------------------------------------------
def test_liggghts_refuses_bending_in_one_line_naming_it():
    b = get_benchmark("cantilever-modes")
    scene = b.build(b.resolve({}))
    line = get_engine("liggghts").unsupported(scene)
    assert line and "bending" in line and "\n" not in line
    with pytest.raises(UnsupportedSceneError, match="bending"):
        get_engine("liggghts").refuse_unsupported(scene)


# -- the elastica and cantilever-static ---------------------------------------------------------------
def test_elastica_is_bisshopp_and_drucker():
    """Bisshopp & Drucker (1945), Table 1, P L^2/EI = 1: vertical tip deflection 0.30172 L, horizontal
    shortening 0.05643 L; small loads: P L^3/(3 EI) and P L^2/(2 EI) (the linear cantilever)."""
    d, sh, _ = analytic.elastica_tip(1.0)
    assert d == pytest.approx(0.30172, abs=5e-6) and sh == pytest.approx(0.05643, abs=5e-6)
    d, sh, ang = analytic.elastica_tip(1e-3)
    assert d == pytest.approx(1e-3 / 3, rel=1e-6) and ang == pytest.approx(1e-3 / 2, rel=1e-6)
    # the load deflects the tip monotonically towards the direction of the load (1 L at most)
    ds = [analytic.elastica_tip(a)[0] for a in (2.0, 5.0, 10.0)]
    assert 0.30172 < ds[0] < ds[1] < ds[2] < 1.0


def test_discrete_elastica_tends_to_the_elastica_at_second_order():
    """Measured (EA = 1e9 EI/L^2: inextensible), deflection at P L^2/EI = 1: -4.9e-4 (N = 25),
    -1.2e-4 (49), -3.0e-5 (97); at 10: -8.8e-4, -2.2e-4, -5.3e-5."""
    for alpha in (1.0, 10.0):
        ref = analytic.elastica_tip(alpha)[0]
        errs = [analytic.discrete_elastica_angle(n, 1 / (n - 1.5), 1.0, 1e9, alpha)[0] / ref - 1 for n in (25, 49, 97)]
        assert all(e < 0 for e in errs) and abs(errs[1]) < 3e-4
        np.testing.assert_allclose(errs[0] / errs[1], 4.0, rtol=0.05)
        np.testing.assert_allclose(errs[1] / errs[2], 4.0, rtol=0.05)


@pytest.mark.parametrize("n, load, continuum, discrete", [
    # measured: -5.6e-5 / 1.8e-11 (P L^2/EI = 1), +7.7e-4 / 6.1e-12 (10: the bonds' P/EA = 1e-3)
    (49, 1e-3, 1e-4, 1e-9),
    (49, 1e-2, 1e-3, 1e-9),
    # measured: -1.89e-3 (the discretisation, -(N-1) a^3/(4 L^3) = -1.97e-3) / 3.4e-10 (the settling)
    (13, 1e-5, 2e-3, 1e-9),
])
def test_native_cantilever_static_settles_on_the_elastica(n, load, continuum, discrete):
    case = run_case("cantilever-static", n_particles=n, tip_load=load)
    for key in ("tip_deflection", "tip_angle"):
        assert abs(case["rel_error"][key]) < continuum, key
        assert abs(case["rel_error_discrete"][key]) < discrete, key


def test_point_loads_and_drag_are_refused_where_missing():
    b = get_benchmark("cantilever-static")
    scene = b.build(b.resolve({}))
    scene.bending = type(scene.bending)()  # without bending: the loads and the drag still need saying
    line = get_engine("liggghts").unsupported(scene)
    assert "point_loads" in line and "\n" not in line
    scene.point_loads = type(scene.point_loads)()
    assert "drag" in get_engine("liggghts").unsupported(scene)
    assert get_engine("native").unsupported(b.build(b.resolve({}))) is None


# -- LAMMPS: the angle formulation as angle_style cosine ------------------------------------------------
@pytest.mark.lammps
@pytest.mark.parametrize("name, overrides", [
    ("cantilever-modes", {"n_particles": 13}),
    ("cantilever-modes", {"n_particles": 13, "mode": 2, "amplitude": 3e-5}),
    ("stiff-string", {"n_particles": 13}),
])
def test_lammps_angle_periods_are_native_ones(name, overrides):
    """Velocity Verlet in both; measured relative period differences 3.5e-11 (cantilever mode 1) and
    3.0e-12 (stiff string) at A = 1e-4 L: cosine's K (1 - cos theta) differs from the scene's
    1/2 k_b theta^2 by k_b theta^4/24, a period difference quadratic in A (1.4e-6 at 1e-3 L, mode 3)."""
    native = run_case(name, engine="native", integrator="velocity-verlet", **overrides)
    lmp = run_case(name, engine="lammps", **overrides)
    assert lmp["integrator"] == "velocity-verlet"
    assert lmp["measured"]["period"] == pytest.approx(native["measured"]["period"], rel=1e-9)


@pytest.mark.lammps
def test_lammps_angle_difference_is_cosines_quartic_term():
    """Cantilever mode 2 (N = 13): the LAMMPS - native period difference grows as A^2 (measured
    1.4e-9 at A = 1e-4 L, 5.6e-9 at 2e-4 L): the theta^4/24 of angle_style cosine, nothing else."""
    diff = []
    for amp in (1e-4, 2e-4):
        native = run_case("cantilever-modes", engine="native", integrator="velocity-verlet", n_particles=13,
                          mode=2, amplitude=amp)
        lmp = run_case("cantilever-modes", engine="lammps", n_particles=13, mode=2, amplitude=amp)
        diff.append(lmp["measured"]["period"] / native["measured"]["period"] - 1)
    assert 5e-10 < diff[0] < 3e-9
    assert diff[1] / diff[0] == pytest.approx(4.0, rel=0.1)


@pytest.mark.lammps
def test_lammps_deck_maps_angles_and_refuses_the_rest():
    from fiberdem.engines import lammps

    b = get_benchmark("cantilever-modes")
    scene = b.build(b.resolve({"n_particles": 6}))
    deck = dict((c, a) for c, a in lammps.build_deck(scene, 1e-4, 10, 1) if c != "#")
    assert deck["angle_style"] == "cosine" and deck["atom_style"] == "hybrid sphere angle"
    text = lammps.data_text(scene)
    kb = scene.bending.angles.stiffness[0]
    assert f"Angle Coeffs\n\n1 {float(kb)!r}\n" in text and "\n4 angles\n" in text and "\n1 1 1 2 3\n" in text
    scene.bending.angles.rest_angle[0] = 0.1
    with pytest.raises(Exception, match="rest_angle"):
        lammps.data_text(scene)
    static = get_benchmark("cantilever-static")
    assert get_engine("lammps").unsupported(static.build(static.resolve({}))) is None  # fix addforce, viscous


@pytest.mark.parametrize("ei, ea", [(0.05, 1.0), (1e-3, 200.0)])
def test_native_stability_limit_with_bending_is_omega_max_dt_2(ei, ea):
    """The exact omega_max of the scene (bending included) is the native engine's limit: bounded at
    0.99 of 2/omega_max, unbounded at 1.05 (a bracket of 5 %, for a bending-limited and an
    axially-limited stiff string)."""
    from fiberdem.errors import InstabilityError

    scene, _ = _straight_string(13, ei, ea)
    scene.spheres.position[1:-1, 1] += 1e-6 * np.sin(np.arange(1, 12))
    limit = scene.stable_dt()
    native = get_engine("native")
    ok = native.run(scene, dt=0.99 * limit, steps=20000, record_every=0)
    assert np.abs(ok.x[-1, :, 1]).max() < 1e-3
    with pytest.raises(InstabilityError):
        native.run(scene, dt=1.05 * limit, steps=20000, record_every=0, check_stability=False)
