"""Friction (Eq. 8): Coulomb's law against exact references, its edge cases, and every engine.

Native tier (no marker): the incline against :func:`fiberdem.analytic.incline_acceleration` (sliding:
g (sin a - mu cos a); sticking: 0; rolling: 5/7 g sin a), the stick-slip threshold, the creep of the
one-degree-of-freedom spring-block (:func:`fiberdem.analytic.stick_slip_creep`), the sliding impact
against impulse-momentum with Coulomb friction, the per-step Coulomb law read back from the recorded
velocities (symplectic Euler: F_k = m (v_{k+1} - v_k) / dt exactly), the two Coulomb limits under the
tail, the history slots and the refusal of friction without a tangential spring.

Engine tier (markers ``liggghts``, ``yade``, ``lammps``; they run in CI, never skip): each engine
against native on the same scenes, and where its tangential model differs from Eq. 5/8 against the
exact reference of its own model (the lever arm of a wall contact: LIGGGHTS r - delta/2,
``surface_model_default.h``; YADE r - delta, the contact point on the wall,
``Ig2_Wall_Sphere_ScGeom``; LAMMPS r, as Eq. 5).

Every bound is a measured figure (written beside it) with a margin of at most about 50 times.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fiberdem import analytic, physics
from fiberdem.benchmarks import get_benchmark, run_case
from fiberdem.engines import get_engine, native
from fiberdem.errors import EngineError, SceneError
from fiberdem.scene import ContactLaw, Scene

MU = 0.5  # the incline's default friction: atan(mu) = 26.565 deg
THRESHOLD = math.degrees(math.atan(MU))


# -- the law as a pure function -----------------------------------------------------------------------
def test_the_two_coulomb_limits():
    assert physics.friction_limit(-2.0, 0.5) == 1.0  # Eq. 8 as written: mu |F_n|
    assert physics.friction_limit(-2.0, 0.5, compressive=True) == 0.0  # a pull presses nothing
    assert physics.friction_limit(2.0, 0.5, compressive=True) == physics.friction_limit(2.0, 0.5) == 1.0
    f, xi = physics.tangential_force(1e-4, 0.1, 1e-3, normal=-2.0, stiffness=1e4, friction=0.5)
    assert (f, xi) == (1.0, 1e-4)  # slides at mu |F_n|; the extension reset to f / k_s
    f, xi = physics.tangential_force(1e-4, 0.1, 1e-3, normal=-2.0, stiffness=1e4, friction=0.5, compressive=True)
    assert (f, xi) == (0.0, 0.0)


def test_friction_without_a_tangential_spring_is_refused():
    scene = Scene(contact=ContactLaw(stiffness=1e4, friction=0.3))
    scene.add_sphere((0.0, 0.02), 0.01, 0.01)
    scene.add_wall((0.0, 0.0), (0.0, 1.0))
    with pytest.raises(SceneError) as info:
        scene.validate()
    line = str(info.value)
    assert "contact.friction" in line and "contact.tangential_stiffness" in line and "\n" not in line
    scene.contact.friction_limit = "tensile"
    scene.contact.tangential_stiffness = 1e4
    with pytest.raises(SceneError, match="contact.friction_limit"):
        scene.validate()


def test_a_full_history_stops_the_run_naming_the_sphere():
    # sphere 0 (r = 0.03 m) with N small spheres (r = 0.01 m) around it, each overlapping it by 1e-4 m
    # and not each other: N frictional contacts kept on sphere 0 (the lower index)
    def ring(n):
        s = Scene(contact=ContactLaw(stiffness=1e3, tangential_stiffness=1e3, friction=0.3))
        s.add_sphere((0.0, 0.0), 0.03, 0.1)
        for k in range(n):
            a = 2 * math.pi * k / n
            s.add_sphere((0.0399 * math.cos(a), 0.0399 * math.sin(a)), 0.01, 0.01, velocity=(0.0, 0.1))
        return s

    assert native.HISTORY_SLOTS == 8
    native.run(ring(8), dt=1e-4, steps=3)  # as many contacts as slots: runs
    with pytest.raises(EngineError) as info:
        native.run(ring(9), dt=1e-4, steps=3)
    line = str(info.value)
    assert "sphere 0 touched 9 higher-numbered spheres at step 1" in line and "HISTORY_SLOTS" in line
    assert "\n" not in line


# -- incline -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("case, bound", [
    # measured relative errors of the acceleration (native, symplectic Euler, dt = T_min/10, 830 steps)
    (dict(body="fiber", angle_deg=30), 1e-12),    # sliding: 2.2e-14 of g (sin a - mu cos a)
    (dict(body="sphere", angle_deg=65), 1e-12),   # sliding sphere: 3.2e-14
    (dict(body="fiber", angle_deg=20), 1e-8),     # sticking: 2.8e-10 of g sin a
    (dict(body="sphere", angle_deg=30), 1e-4),    # rolling: 1.75e-5 of 5/7 g sin a (the spring rings)
])
def test_incline_acceleration_is_coulombs(case, bound):
    c = run_case("incline", **case)
    assert abs(c["rel_error"]["acceleration"]) < bound, c["rel_error"]


def test_incline_stick_slip_threshold_within_a_tenth_of_a_degree_of_atan_mu():
    # 0.1 deg below atan(mu) the fiber creeps 2.8 mm over about 0.5 s and then sticks (measured
    # acceleration 1.7e-19 of g sin a over the second half of 3 s); 0.1 deg above it slides at
    # g (sin a - mu cos a) = 0.0191 m/s^2 (measured 3.6e-16 relative)
    below = run_case("incline", angle_deg=THRESHOLD - 0.1, run_time=3.0)
    above = run_case("incline", angle_deg=THRESHOLD + 0.1)
    assert below["reference"]["acceleration"] == 0.0
    assert abs(below["rel_error"]["acceleration"]) < 1e-12
    assert above["measured"]["acceleration"] > 0.019
    assert abs(above["rel_error"]["acceleration"]) < 1e-13
    # the creep of the spring-block: 2.81 mm measured, 2.72 mm predicted
    assert below["rel_error"]["slip"] == pytest.approx(0.033, abs=0.02)


@pytest.mark.parametrize("case, measured, fine", [
    # the overshoot slips, L/K + L (2F - L)/(2K (L - F)): -5.8 % at T_min/10, -6.7 % at T_min/100 (the
    # fiber is not one degree of freedom: the friction below its axis tilts it)
    (dict(body="fiber", angle_deg=20), -0.058, -0.067),
    # rolling, 2F < L: 2F/K with F = 2/7 m g sin a (exactly one degree of freedom): +2.7 % at T_min/10,
    # the discrete oscillator's overshoot, which falls with dt
    (dict(body="sphere", angle_deg=30), 0.027, None),
])
def test_incline_creep_is_the_spring_blocks(case, measured, fine):
    c = run_case("incline", **case)
    assert c["rel_error"]["slip"] == pytest.approx(measured, abs=0.01)
    f = run_case("incline", dt_fraction=0.01, **case)
    if fine is None:
        assert abs(f["rel_error"]["slip"]) < abs(measured) / 5
    else:
        assert f["rel_error"]["slip"] == pytest.approx(fine, abs=0.01)


def test_incline_rolling_to_sliding_at_tan_a_7_mu_over_2():
    # the sphere's threshold atan(7 mu / 2) = 60.26 deg: at +-0.5 deg the two laws (5/7 g sin a, and
    # g (sin a - mu cos a)) differ by 3.4e-2 relative, the measured errors are below 2e-5
    t = math.degrees(math.atan(3.5 * MU))
    roll = run_case("incline", body="sphere", angle_deg=t - 0.5)
    slide = run_case("incline", body="sphere", angle_deg=t + 0.5)
    assert roll["reference"]["acceleration"] == pytest.approx(5 / 7 * 9.81 * math.sin(math.radians(t - 0.5)))
    assert abs(roll["rel_error"]["acceleration"]) < 1e-4
    assert abs(slide["rel_error"]["acceleration"]) < 1e-12


# -- sliding impact --------------------------------------------------------------------------------------
def _forces(c, scene, k0=0):
    """Per-step normal and tangential force (N) on the sphere and its overlap, from the recorded
    velocities of a symplectic-Euler run (v_{k+1} = v_k + dt F_k / m)."""
    r = c
    m = scene.spheres.mass[0]
    dv = np.diff(r.v[:, 0, :], axis=0) * m / r.dt
    overlap = scene.spheres.radius[0] - r.x[:-1, 0, 1]
    return dv[:, 1], dv[:, 0], overlap


def _impact(**kw):
    bench = get_benchmark("sliding-impact")
    p = bench.resolve(kw, engine="native")
    scene = bench.build(p)
    plan = bench.plan(scene, p)
    result = native.run(scene, dt=plan["dt"], steps=plan["steps"], record_every=1)
    return bench, p, scene, result


@pytest.mark.parametrize("tensile, limit", [("cutoff", "absolute"), ("tail", "compressive")])
@pytest.mark.parametrize("dt_fraction", [0.01, 0.001])
def test_sliding_impact_friction_impulse_is_mu_times_the_compressive_normal_impulse(tensile, limit, dt_fraction):
    # the gross-sliding impact of the friction edge cases: v_n = -1.5, v_t = 3.0 m/s, mu = 0.2, e = 0.8,
    # 1 % overlap. Every step in contact either slides (|F_t| = mu max(F_n, 0)) or, at the onset only,
    # sticks while the spring builds up (|F_t| < mu F_n). Slide steps: measured 1e-12 relative (the
    # rounding of the velocity differences)
    bench, p, scene, r = _impact(tensile=tensile, friction_limit=limit, dt_fraction=dt_fraction)
    fn, ft, overlap = _forces(r, scene)
    contact = overlap > 0
    mu = p["friction"]
    # (the forces read back from velocity differences carry rounding of up to 2e-10 relative)
    stick = contact & (np.abs(ft) < mu * np.maximum(fn, 0.0) * (1 - 1e-6))
    slide = contact & ~stick
    first = np.argmax(contact)
    assert not stick[first + int(stick[first:].argmin()):].any()  # stick steps only at the onset
    np.testing.assert_allclose(np.abs(ft[slide]).sum(), mu * np.maximum(fn[slide], 0).sum(), rtol=1e-10)
    # with the onset accounted for: the impulse missing in the stick steps is the first-order deficit
    # of SlidingImpact.onset_deficit (dt = T_min/100: it saturates in the first step, no stick step;
    # T_min/1000: 4 stick steps, missing 4.7e-4 of mu J_n, predicted within 25 %)
    jn = np.maximum(fn[contact], 0).sum() * r.dt
    missing = (mu * np.maximum(fn[stick], 0) - np.abs(ft[stick])).sum() * r.dt
    if dt_fraction == 0.01:
        assert stick.sum() == 0
    else:
        assert missing / (mu * jn) == pytest.approx(bench.onset_deficit(p) / (mu * jn), rel=0.25)
    tangential = np.abs(ft[contact]).sum() * r.dt
    np.testing.assert_allclose(tangential + missing, mu * jn, rtol=1e-6)
    # the spin follows the tangential impulse at the lever r (Eq. 5): omega = 5 dv_t / (2 r), measured 2e-15
    m = bench.measure(r, scene, p)
    dvt = m["tangential_velocity_after"] - p["tangential_velocity"]
    assert m["angular_velocity_after"] == pytest.approx(2.5 * dvt / (p["diameter"] / 2), rel=1e-13)


def test_sliding_impact_tail_with_eq8_as_written_adds_the_tensile_friction():
    # tail + absolute: friction also acts on the pulling dashpot at the end of the contact. Continuous
    # time: friction impulse (1 + 2 e_cut - e) / (1 + e) = 1.0090 times mu J_n (1 + e); measured at
    # T_min/1000: +0.90 % over mu times the compressive normal impulse... the cutoff's e_cut = 0.80816
    _, p, scene, r = _impact(tensile="tail", dt_fraction=0.001)
    fn, ft, overlap = _forces(r, scene)
    contact = overlap > 0
    ratio = np.abs(ft[contact]).sum() / (p["friction"] * np.abs(fn[contact]).sum())
    assert ratio == pytest.approx(1.0, abs=1e-3)  # |F_t| = mu |F_n| (Eq. 8 as written), up to the onset
    excess = np.abs(ft[contact]).sum() / (p["friction"] * fn[contact].sum()) - 1  # over mu x net normal impulse
    law = scene.contact
    predicted = analytic.friction_impulse_ratio(law.damping, law.stiffness, p["particle_mass"], "tail",
                                                "absolute") / (1 + p["restitution"]) - 1
    assert predicted == pytest.approx(0.0090, abs=1e-4)
    assert excess == pytest.approx(predicted, abs=5e-4)


@pytest.mark.parametrize("case, bound", [
    # measured errors against reference_discrete (continuous-time model: e, e_cut, the friction impulse)
    (dict(tensile="cutoff", dt_fraction=0.001), 1e-4),                          # 2.4e-5 (v_t), 6.0e-5 (omega)
    (dict(tensile="tail", friction_limit="compressive", dt_fraction=0.001), 1e-4),  # 1.5e-4 (v_n)... below
])
def test_sliding_impact_sphere_against_the_continuous_contact_law(case, bound):
    c = run_case("sliding-impact", **case)
    err = c["rel_error_discrete"]
    assert abs(err["tangential_velocity_after"]) < bound and abs(err["angular_velocity_after"]) < bound, err
    assert abs(err["velocity_after"]) < 5e-4, err  # the restitution at T_min/1000: 1.5e-4 of |v_n|


def test_sliding_impact_sphere_against_the_nominal_impulse_theory():
    # nominal e = 0.8 and J_n = m (1 + e) |v_n|: the cutoff releases at e_cut = 0.8082 (measured
    # 0.8083 at T_min/100), so V+ is off by 0.83 % of |v_n| and v_t+ by mu (e_cut - e) = 0.17 %
    c = run_case("sliding-impact", tensile="cutoff")
    err = c["rel_error"]
    assert err["velocity_after"] == pytest.approx(0.0083, abs=5e-4)
    assert err["tangential_velocity_after"] == pytest.approx(-0.0017, abs=2e-4)


@pytest.mark.parametrize("overlap, measured", [(0.01, 0.0044), (0.001, 0.00037)])
def test_sliding_impact_fiber_within_half_a_percent_falling_with_the_overlap(overlap, measured):
    # a rigid fiber at 30 deg, gross sliding, cutoff, effective damping mass (the sliding contact
    # point's normal mass): worst error against the gross-sliding impulse theory with the contact
    # law's restitution, 0.44 % at 1 % overlap, 0.037 % at 0.1 % (the fiber turns during a contact)
    c = run_case("sliding-impact", body="fiber", tensile="cutoff", damping_mass="effective", max_overlap=overlap)
    worst = max(abs(v) for v in c["rel_error_discrete"].values())
    assert worst < 0.005
    assert worst == pytest.approx(measured, rel=0.2)


def test_sliding_impact_fiber_outside_gross_sliding_is_refused():
    from fiberdem.errors import ParameterError

    with pytest.raises(ParameterError, match="tangential_velocity"):
        run_case("sliding-impact", body="fiber", tangential_velocity=0.2)


def test_a_fiber_that_would_tip_over_is_refused_and_below_it_sticks():
    # the friction acts r below the axis: the normal forces' centre lies r F_t / N downhill, within the
    # end contacts (n - 1) d / 2 = (n - 1) r... only while F_t / N <= n - 1; the sudden start lets F_t
    # overshoot to min(2 F, mu N) (the spring-block's). n = 5, mu = 10: 80 deg (tan a = 5.7) tips;
    # 60 deg (2 tan a = 3.5 < 4) sticks, measured 7e-11 of g sin a
    from fiberdem.errors import ParameterError

    with pytest.raises(ParameterError) as info:
        run_case("incline", body="fiber", angle_deg=80.0, friction=10.0)
    assert info.value.name == "angle_deg" and "tips over" in str(info.value)
    c = run_case("incline", body="fiber", angle_deg=60.0, friction=10.0)
    assert c["reference"]["acceleration"] == 0.0
    assert abs(c["measured"]["acceleration"]) < 1e-8 * 9.81 * math.sin(math.radians(60.0))


# -- the study's data: claims, the speed-accuracy sweeps and the stable dt ---------------------------------
def _run_quick(sweep, tmp_path, monkeypatch):
    from fiberdem.study import runner, tables

    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path))
    s = runner.run_sweep(sweep, engines=["native"], quick=True)
    assert s["failed"] == 0 and s["errors"] == 0
    return tables.build(sweep, quick=True) if sweep in tables.table_names() else None


@pytest.mark.parametrize("sweep", ["incline", "sliding-impact", "sliding-impact-fiber"])
def test_the_friction_claims_hold_on_the_quick_native_study(sweep, tmp_path, monkeypatch):
    # the acceptance figures as claims (Incline.claims, SlidingImpact.claims), every one decided on the
    # QUICK=1 subset: incline at 20 and 70 deg (the fiber sticks, then slides; the sphere rolls, then
    # slides), the sphere's impact at v_t = 3 m/s (gross sliding), the fiber's at 1 % and 0.1 % overlap
    from fiberdem.study import claims, tables

    _run_quick(sweep, tmp_path, monkeypatch)
    c = claims.check(sweep, tables.read(sweep, quick=True))
    assert len(c) and c["holds"].map(lambda v: v is True).all(), c[["variant", "claim", "measured", "holds"]]


def test_the_friction_tradeoff_sweeps_run_quick(tmp_path, monkeypatch):
    from fiberdem import tradeoff
    from fiberdem.study.runner import run_sweep

    monkeypatch.setenv("FIBERDEM_RESULTS", str(tmp_path))
    for b in ("incline", "sliding-impact"):
        assert b in tradeoff.benchmarks()  # the files present are the tradeoff study (and the Makefile's)
        s = run_sweep(tradeoff.sweep_name(b), engines=["native"], quick=True)
        assert s["failed"] == 0 and s["errors"] == 0
    df = tradeoff.table(quick=True)
    assert (df["status"] == "ok").all()
    inc = df[df["benchmark"] == "incline"]
    # the sliding fiber: the acceleration is round-off, so the worst error is the slip against the exact
    # motion 1/2 g (sin a - mu cos a) t^2 (measured 4.2e-4 at T_min/100, 1.9e-3 at T_min/10, N = 5)
    assert set(inc["worst_quantity"]) == {"slip"}
    assert (inc["error"].astype(float) < 3e-3).all()
    imp = df[(df["benchmark"] == "sliding-impact") & (df["variant"] == "native")]
    err = imp.groupby("max_overlap")["error"].max().astype(float)
    # the elastic fiber: the impulse-momentum solution is exact for the law (e = 1: no dashpot, no
    # tensile force), the error is the fiber turning during a contact whose duration is proportional to
    # the overlap (k_n ~ 1/overlap^2, Eq. 7): measured 0.41 % at 1 %, 0.042 % at 0.1 %
    assert err[0.01] == pytest.approx(4.1e-3, rel=0.1)
    assert err[0.01] / err[0.001] == pytest.approx(10.0, rel=0.15)
    for path in tradeoff.figures(quick=True):
        assert path.stat().st_size > 10_000


def _damped_limit(e):
    """omega dt at the stability limit of a linear oscillator with a dashpot of restitution e under
    symplectic Euler (velocity update with the explicit dashpot, then position): the Jury condition
    on z^2 - (2 - h^2 - 2 zeta h) z + (1 - 2 zeta h) gives h < 2 (sqrt(1 + zeta^2) - zeta), with Eq. 6's
    damping ratio zeta = -ln e / sqrt(pi^2 + ln^2 e)."""
    z = -math.log(e) / math.sqrt(math.pi**2 + math.log(e) ** 2)
    return 2.0 * (math.sqrt(1.0 + z * z) - z)


def _spectral_radius(minv, stiffness, damping, dt):
    """The largest |eigenvalue| of one symplectic Euler step, v' = v - dt M^-1 (K x + C v),
    x' = x + dt v', of the linear system (M^-1 ``minv``, K, C): written out here as the reference of
    the scene's contact limit."""
    n = len(minv)
    a = np.diag(minv) @ np.asarray(stiffness, float)
    c = np.diag(minv) @ np.asarray(damping, float)
    step = np.block([[np.eye(n) - dt * dt * a, dt * (np.eye(n) - dt * c)], [-dt * a, np.eye(n) - dt * c]])
    return float(np.abs(np.linalg.eigvals(step)).max())


@pytest.mark.parametrize("e", [0.1, 0.5, 0.999])
def test_the_damped_limit_is_where_the_step_leaves_the_unit_circle(e):
    # a sphere on a wall, k_s = 0.1 k_n: the normal mode with its dashpot sets the limit
    bench = get_benchmark("incline")
    p = bench.resolve({"body": "sphere", "tangential_ratio": 0.1, "restitution": e})
    scene = bench.build(p)
    law, m = scene.contact, p["particle_mass"]
    dt = scene.stable_dt()
    assert math.sqrt(law.stiffness / m) * dt == pytest.approx(_damped_limit(e), rel=1e-9)
    one = ([1 / m], [[law.stiffness]], [[law.damping]])
    assert _spectral_radius(*one, dt * (1 - 1e-6)) <= 1 + 1e-9
    assert _spectral_radius(*one, dt * (1 + 1e-4)) > 1 + 1e-9


def test_a_rigid_fibers_contact_limit_is_its_whole_bodys():
    # the fiber of 5 lying on the plane: (X, Y, theta), a contact point r below the axis at x_i moves
    # by (X + r theta, Y + x_i theta); with e = 0.1 the tilt's dashpot couples to the undamped
    # tangential mode through the rotation (the modal estimate was 6 % above this limit)
    bench = get_benchmark("incline")
    p = bench.resolve({"body": "fiber", "tangential_ratio": 3.0, "restitution": 0.1})
    scene = bench.build(p)
    n, m, d = p["n_particles"], p["particle_mass"], p["diameter"]
    r = d / 2
    x = (np.arange(n) - (n - 1) / 2) * d
    inertia = n * 0.4 * m * r * r + m * (x**2).sum()  # Eq. 11 corrected: the members' own plus parallel axis
    kn, ks, cn = scene.contact.stiffness, scene.contact.tangential_stiffness, scene.contact.damping
    stiff = np.array([[n * ks, 0.0, n * ks * r], [0.0, n * kn, kn * x.sum()],
                      [n * ks * r, kn * x.sum(), n * ks * r * r + kn * (x**2).sum()]])
    damp = np.array([[0.0, 0.0, 0.0], [0.0, n * cn, cn * x.sum()], [0.0, cn * x.sum(), cn * (x**2).sum()]])
    minv = [1 / (n * m), 1 / (n * m), 1 / inertia]
    dt = scene.stable_dt()
    assert _spectral_radius(minv, stiff, damp, dt * (1 - 1e-6)) <= 1 + 1e-9
    assert _spectral_radius(minv, stiff, damp, dt * (1 + 1e-4)) > 1 + 1e-9


#: the stability bisection's bracket and trials for the laws below (resolution 1.5 / 2^13 = 1.8e-4)
BISECT = {"lo": 0.5, "hi": 2.0, "iterations": 12, "steps": 5000}


@pytest.mark.parametrize("variant", ["native", "native-vv"])
@pytest.mark.parametrize("law", [
    {"body": "sphere", "tangential_ratio": 0.1, "restitution": 0.1},    # the damped normal mode
    {"body": "sphere", "tangential_ratio": 1.0, "restitution": 0.6},    # the tangential spring and the rotation
    {"body": "fiber", "tangential_ratio": 10.0, "restitution": 0.6},    # a rigid body's own mass and inertia
    {"body": "fiber", "tangential_ratio": 3.0, "restitution": 0.1},     # its dashpot coupling the modes
    {"body": "flexible", "tangential_ratio": 0.1, "restitution": 0.1},  # bonds and contacts together
], ids=lambda law: "-".join(str(v) for v in law.values()))
def test_the_measured_stable_dt_is_within_1_and_1_5_of_the_prediction(law, variant):
    # the acceptance: 1 (less the bisection's resolution) <= measured / predicted <= 1.5, the whole
    # sweep of fiberdem/sweeps/stability/incline.toml tabled in docs/speed.md (120 bisections:
    # 0.948-1.340, the few below 1 the rigid fiber at e = 0.999 lifting off near the limit); these
    # laws measured 1.074 / 1.326, 1.000, 1.000, 1.000, 1.340 (symplectic Euler / velocity Verlet)
    from fiberdem import stability

    params = {**stability.load("incline")["stable"]["params"], **law}
    r = stability.stable_fraction("incline", params, variant, **BISECT)
    assert r["lo_stable"] and r["hi_unstable"], r
    assert 1.0 - r["resolution"] <= r["fraction"] <= 1.5, r


# -- engines ---------------------------------------------------------------------------------------------
def _same(a, b, keys, rtol):
    for k in keys:
        assert a["measured"][k] == pytest.approx(b["measured"][k], rel=rtol, abs=rtol * 1e-6), k


def _lever_rolling(c, lever):
    """5/7-law with a lever arm ``lever`` (m) instead of r: a = g sin a / (1 + I / (m lever^2))."""
    p = c["params"]
    r = p["diameter"] / 2
    return p["gravity"] * math.sin(math.radians(p["angle_deg"])) / (1 + 0.4 * r * r / lever**2)


def _static_overlap(p):
    r = p["diameter"] / 2
    return p["max_overlap"] * r * math.cos(math.radians(p["angle_deg"]))


@pytest.mark.lammps
def test_lammps_friction_is_native_velocity_verlet():
    # tangential linear_history k_s 0 mu (no dashpot), the lever r: measured 1e-15 relative on the
    # sphere (incline: rolling, sliding; impact: tail, cutoff) and 1e-9 on the fiber (fix rigid's quaternion)
    for bench, kw, rtol in [("incline", dict(body="sphere", angle_deg=30), 1e-13),
                            ("incline", dict(body="fiber", angle_deg=20), 1e-7),
                            ("sliding-impact", dict(tensile="tail"), 1e-13),
                            ("sliding-impact", dict(body="fiber", tensile="cutoff", damping_mass="effective"), 1e-8)]:
        a = run_case(bench, engine="lammps", **kw)
        b = run_case(bench, engine="native", integrator="velocity-verlet", **kw)
        _same(a, b, a["measured"], rtol)


@pytest.mark.lammps
def test_lammps_refuses_the_compressive_limit_under_the_tail():
    with pytest.raises(Exception, match="friction_limit"):
        run_case("sliding-impact", engine="lammps", tensile="tail", friction_limit="compressive")


@pytest.mark.liggghts
def test_liggghts_friction_is_native_but_for_its_lever_arm():
    # the sliding impact, tail with Eq. 8 as written: v_n+ and v_t+ bit for bit those of native velocity
    # Verlet (the force mu |F_n| does not depend on the lever); the spin 0.39 % lower, LIGGGHTS' wall
    # lever r - delta/2 (surface_model_default.h)
    a = run_case("sliding-impact", engine="liggghts", tensile="tail")
    b = run_case("sliding-impact", engine="native", integrator="velocity-verlet", tensile="tail")
    _same(a, b, ("velocity_after", "tangential_velocity_after"), 1e-15)
    ratio = a["measured"]["angular_velocity_after"] / b["measured"]["angular_velocity_after"]
    assert ratio == pytest.approx(1 - 0.0039, abs=3e-4)
    # the rolling sphere at 30 deg: a = g sin a / (1 + I/(m (r - delta/2)^2)) with the static overlap
    # delta, 0.25 % below 5/7 g sin a (measured 4.1e-5 from that lever's law; native is 1.75e-5 from
    # its own, the ringing spring in the fit)
    c = run_case("incline", engine="liggghts", body="sphere", angle_deg=30)
    lever = c["params"]["diameter"] / 2 - 0.5 * _static_overlap(c["params"])
    assert c["measured"]["acceleration"] == pytest.approx(_lever_rolling(c, lever), rel=2e-4)
    assert c["rel_error"]["acceleration"] == pytest.approx(-0.0025, abs=2e-4)
    # sliding (the lever does not enter): native to 1e-15
    a = run_case("incline", engine="liggghts", body="fiber", angle_deg=30)
    b = run_case("incline", engine="native", integrator="velocity-verlet", body="fiber", angle_deg=30)
    _same(a, b, ("acceleration",), 1e-13)


@pytest.mark.liggghts
def test_liggghts_refuses_the_compressive_limit_under_the_tail():
    line = get_engine("liggghts").unsupported(get_benchmark("sliding-impact").build(
        get_benchmark("sliding-impact").resolve({"tensile": "tail", "friction_limit": "compressive"})))
    assert line is not None and "contact.friction_limit" in line and "fabs(Fn)" in line


@pytest.mark.yade
def test_yade_friction_maps_ks_and_the_friction_angle():
    # ViscElMat ks = 2 k_s, frictionAngle = atan(mu), cs = 0, the cutoff: the sliding impact's v_n+, v_t+
    # those of native symplectic Euler to 1e-15; the spin 0.78 % lower (the lever r - delta: YADE's
    # contact point on the wall); the sliding fiber on the incline to 1e-15
    a = run_case("sliding-impact", engine="yade")
    b = run_case("sliding-impact", engine="native", tensile="cutoff")
    _same(a, b, ("velocity_after", "tangential_velocity_after"), 1e-14)
    ratio = a["measured"]["angular_velocity_after"] / b["measured"]["angular_velocity_after"]
    assert ratio == pytest.approx(1 - 0.0078, abs=5e-4)
    a = run_case("incline", engine="yade", body="fiber", angle_deg=30)
    b = run_case("incline", engine="native", tensile="cutoff", body="fiber", angle_deg=30)
    _same(a, b, ("acceleration",), 1e-13)
    # rolling: a = g sin a / (1 + I/(m (r - delta)^2)), 0.50 % below 5/7 g sin a (measured 6.5e-5 from
    # that lever's law)
    c = run_case("incline", engine="yade", body="sphere", angle_deg=30)
    lever = c["params"]["diameter"] / 2 - _static_overlap(c["params"])
    assert c["measured"]["acceleration"] == pytest.approx(_lever_rolling(c, lever), rel=2e-4)
    assert c["rel_error"]["acceleration"] == pytest.approx(-0.0050, abs=3e-4)
